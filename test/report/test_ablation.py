"""`scripts/ginko ablation` on real graphs, in miniature: two cells, one seed, tiny wanders."""
from __future__ import annotations

import csv
import importlib.util
import json

import pytest

GRAPH = ('ginko_monitor.monitor_node', 'ginko_monitor.explorer_node', 'ginko_planner.planner_node')


def graph_missing() -> list[str]:
    return [m for m in GRAPH if importlib.util.find_spec(m) is None]


def _learned_here(cell_dir, steps: int) -> tuple[list[bool], int]:
    """The cell's wander misclassifications and final regions, learning its journal in a
    memory made from its recorded learner parameters (not through ginko_lab.replay)."""
    from ginko_lab.runs import load_run
    from ginko_learner.journal import read_journal
    from ginko_learner.replay import apply_relearn, memory_from_parameters
    memory = memory_from_parameters(load_run(cell_dir).parameters)
    flags = []
    for entry in read_journal(cell_dir / 'memory' / 'experiences.jsonl'):
        if isinstance(entry, dict):  # a relearn the navigator asked for
            apply_relearn(memory, entry['relearn'])
        else:
            flags.append(memory.observe(entry.before, entry.action, entry.after).misclassified)
    return flags[:steps], memory.n_regions()


@pytest.mark.ros
@pytest.mark.slow
def test_ablation_runs_cells_in_parallel_on_their_own_domains_and_writes_one_table(
        ginko, ros_domain, tmp_path):
    assert not graph_missing(), 'the node graph is not installed'
    out = tmp_path / 'ablation'
    # two job slots: this test's domain and the next one of its band
    cells = 'conservative-incremental-active,liberal-complete-passive'
    result = ginko('ablation', '--steps', '300', '--seeds', '1', '--jobs', '2', '--worlds',
                   'default', '--cells', cells, '--tasks', '1', '--domain-base', str(ros_domain),
                   '--out', str(out), timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    md = (out / 'ablation.md').read_text()
    assert '| default | conservative | incremental | active |' in md
    assert '| default | liberal | complete | passive |' in md
    assert 'expected_steps' in md
    with open(out / 'ablation.csv', newline='') as f:
        rows = list(csv.DictReader(f))
    assert {r['strategy'] for r in rows} == {'conservative-incremental-active',
                                             'liberal-complete-passive'}
    for row in rows:
        assert row['ok'] == '1'
        # the cell's journal learned here, step by step, gives the table's figures exactly
        cell_dir = out / 'default' / row['strategy'] / 'seed0'
        flags, regions = _learned_here(cell_dir, 300)
        assert float(row['misclassification_final']) == pytest.approx(
            sum(flags[-75:]) / 75, abs=5e-5)  # the last quarter of a short wander
        assert float(row['regions_final']) == regions > 4
        cell = json.loads((cell_dir / 'cell.json').read_text())
        assert 0 < float(row['learn_seconds']) == pytest.approx(cell['learn_seconds'], abs=5e-3)
    with open(out / 'cost.csv', newline='') as f:
        costs = {r['cost'] for r in csv.DictReader(f)}
    assert costs == {'steps', 'expected_steps'}
    cell = json.loads((out / 'default' / 'conservative-incremental-active' / 'seed0' /
                       'cell.json').read_text())
    assert cell['ok'] and cell['wander_experiences'] == 300
    if cell['learner_experiences'] == cell['experiences']:
        # the journal learned again reproduces what the live learner had
        assert cell['learner_regions'] == cell['regions_final']
    assert len(cell['tasks']) == 1


def test_ablation_rejects_a_cell_pattern_that_matches_nothing(ginko, tmp_path):
    result = ginko('ablation', '--cells', 'bold-*', '--out', str(tmp_path / 'a'))
    assert result.returncode == 2
    assert 'matches none of the eight cells' in result.stderr
