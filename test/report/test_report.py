"""`scripts/ginko report` on small runs made without ROS: files, keys and figures."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

KEYS = ('seeds', 'misclassification_first_1000', 'misclassification_last_5000', 'decay_rate',
        'decay_rate_ci95', 'decay_p_value', 'regions_final', 'nav_success_learned',
        'nav_success_initial')
FIGURES = ('partitions_move_right.png', 'partitions_final.png', 'misclassification.png',
           'repartition.png', 'regions.png', 'planning.png')


def live_tasks(n_ok: int, n_failed: int) -> list[dict]:
    """summary.json tasks as `scripts/ginko run` writes them."""
    task = {'goal_lower': [8.0, 8.0], 'goal_upper': [9.5, 9.5], 'message': 'x',
            'steps_taken': 120, 'patch_plans': 1, 'replans': 0, 'explore_steps': 0}
    return [{**task, 'success': True}] * n_ok + [{**task, 'success': False}] * n_failed


def add_live_tasks(run: Path, tasks: list[dict]) -> None:
    path = run / 'summary.json'
    summary = json.loads(path.read_text())
    summary['tasks'] = tasks
    path.write_text(json.dumps(summary))


def assert_png_is_a_picture(path: Path) -> None:
    import matplotlib.image as mpimg
    assert path.stat().st_size > 20_000, f'{path.name} is suspiciously small'
    image = mpimg.imread(path)
    assert image.shape[0] >= 300 and image.shape[1] >= 400
    rgb = image[..., :3]
    assert rgb.std() > 0.05, f'{path.name} is nearly uniform'
    # more than a few colours: regions, obstacles, lines and text were drawn
    assert len(np.unique((rgb[::4, ::4] * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 20


@pytest.mark.slow
def test_report_of_one_offline_run_writes_markdown_json_and_legible_figures(
        make_run, ginko, load_json, tmp_path):
    run = make_run('seed0', seed=0, steps=2000)
    add_live_tasks(run, live_tasks(5, 1))
    result = ginko('report', str(run))
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(run / 'report.json')
    for key in KEYS:
        assert key in data, key
    assert data['seeds'] == [0]
    assert data['steps_analysed'] == 2000
    assert (data['first_window_steps'], data['last_window_steps']) == (500, 500)
    assert 0 < data['misclassification_first_1000'] < 1
    assert 0 <= data['misclassification_last_5000'] < data['misclassification_first_1000']
    assert data['regions_final'] > data['regions_initial'] == 4
    assert data['nav_success_learned'] == pytest.approx(5 / 6)  # the live tasks
    assert data['nav_success_learned_live'] == pytest.approx(5 / 6)
    assert 0 <= data['nav_success_learned_offline'] <= 1
    assert 0 <= data['nav_success_initial'] < 0.5  # the initial model fails most detours
    assert len(data['decay_rate_ci95']) == 2
    assert data['misclassification']['windows'][0] == {
        'start': 0, 'end': 25, 'events': data['misclassification']['windows'][0]['events'],
        'steps': 25, 'rate': data['misclassification']['windows'][0]['rate']}
    assert sum(w['events'] for w in data['misclassification']['windows']) == \
        data['misclassification']['events']
    md = (run / 'report.md').read_text()
    assert '## Acceptance' in md and 'Not the acceptance setting' in md
    for name in FIGURES:
        assert f'({name})' in md
        assert_png_is_a_picture(run / name)


@pytest.mark.slow
def test_report_of_two_runs_pools_their_seeds_into_one_folder(make_run, ginko, load_json,
                                                               tmp_path):
    runs = [make_run(f'seed{s}', seed=s, steps=1500) for s in (3, 4)]
    out = tmp_path / 'pooled'
    result = ginko('report', *map(str, runs), '--out', str(out), '--no-plans')
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(out / 'report.json')
    assert data['seeds'] == [3, 4]
    assert data['misclassification']['windows'][-1]['steps'] == 2 * (1500 - 800)
    assert data['nav_success_learned'] is None and data['nav_success_initial'] is None
    per_run = data['misclassification']['per_run']
    pooled = data['misclassification_first_1000']
    assert pooled == pytest.approx(np.mean([r['first_rate'] for r in per_run]))
    assert not (out / 'planning.png').exists()
    for name in FIGURES[:5]:
        assert_png_is_a_picture(out / name)


def test_report_of_a_missing_run_is_a_one_line_error_with_exit_code_2(ginko, tmp_path):
    result = ginko('report', str(tmp_path / 'nothing'))
    assert result.returncode == 2
    assert 'no such run folder or bag' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_report_of_a_folder_without_experiences_is_a_clear_error(ginko, tmp_path):
    (tmp_path / 'empty').mkdir()
    result = ginko('report', str(tmp_path / 'empty'))
    assert result.returncode == 2
    assert 'no journal' in result.stderr


def test_replayed_journal_learns_the_same_counts_as_learning_it_directly(
        make_run, ginko, load_json, tmp_path):
    from ginko_learner.initial_model import load_initial_model
    from ginko_learner.journal import read_journal
    from ginko_learner.memory import RegionMemory
    run = make_run('seed1', seed=1, steps=800)
    repo = Path(__file__).resolve().parents[2]
    model = load_initial_model(repo / 'ginko_learner' / 'config' / 'initial_model.yaml')
    memory = RegionMemory(model.sensors, model)
    flags = [memory.observe(e.before, e.action, e.after).misclassified
             for e in read_journal(run / 'memory' / 'experiences.jsonl')]
    result = ginko('report', str(run), '--no-plans')
    assert result.returncode == 0, result.stderr
    data = load_json(run / 'report.json')
    assert data['misclassification']['events'] == sum(flags)
    assert data['regions_final'] == memory.n_regions()
    assert data['parameters_source'] == ['session']
    assert math.isclose(data['misclassification_first_1000'], np.mean(flags[:200]))


def _bench(name: str):
    import importlib.util
    path = Path(__file__).resolve().parents[2] / 'bench' / f'{name}.py'
    spec = importlib.util.spec_from_file_location(f'ginko_bench_{name}', path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_report_of_a_bag_pairs_its_messages_and_uses_its_latched_parameters(
        ginko, load_json, tmp_path):
    from ginko_learner.initial_model import initial_model_from_dict
    from ginko_learner.memory import RegionMemory
    try:
        relearn_bench = _bench('relearn_rate')
        write_bag = relearn_bench.write_bag
    except (ImportError, AttributeError, FileNotFoundError) as err:
        pytest.skip(f'no bag writer to make a test bag with: {err}')
    run = tmp_path / 'run'
    run.mkdir()
    _, experiences = write_bag(run / 'bag', 600, 5)
    params = relearn_bench.learner_parameters()
    model = initial_model_from_dict(params['initial_model'])
    memory = RegionMemory(model.sensors, model)
    flags = [memory.observe(b, a, q).misclassified for b, a, q in experiences]
    result = ginko('report', str(run / 'bag'), '--no-plans')
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_json(run / 'report.json')  # a bag named bag: its run folder gets the report
    assert data['source'] == ['bag'] and data['parameters_source'] == ['bag']
    assert data['experiences'] == [600]
    assert data['misclassification']['events'] == sum(flags)
    assert data['regions_final'] == memory.n_regions()
