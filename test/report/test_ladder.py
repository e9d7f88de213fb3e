"""The ladder (ginko_lab.ladder): its rungs over the paper profile, its cells and its table."""
from __future__ import annotations

import csv

import pytest

from ginko_lab.errors import LabError
from ginko_lab.ladder import HYBRID_INTERVAL, RUNGS, _hybrid_learn, ladder_cells, write_ladder
from ginko_lab.profiles import load_profile
from ginko_learner.parameters import LearnerParameters
from ginko_planner.parameters import NavigationParameters


def test_each_rung_adds_one_of_our_additions_and_all_is_the_default_profile():
    paper = load_profile('paper')
    default = load_profile('default')
    learner, planner = RUNGS['all']
    as_all = (LearnerParameters.from_mapping({**paper['ginko_learner'], **learner}),
              NavigationParameters.from_mapping({**paper['ginko_planner'], **planner}))
    assert as_all == (LearnerParameters.from_mapping(default['ginko_learner']),
                      NavigationParameters.from_mapping(default['ginko_planner']))
    singles = [r for r in RUNGS if r not in ('paper', 'all', 'hybrid')]
    assert singles == ['significance', 'sweep', 'optimistic', 'clearance', 'probes']
    assert RUNGS['paper'] == RUNGS['hybrid'] == ({}, {})


def test_cells_are_every_world_rung_and_seed(tmp_path):
    cells = list(ladder_cells(tmp_path, worlds=('default', 'noisy'), seeds=(3, 4), steps=100,
                              rungs=('paper', 'sweep')))
    assert len(cells) == 8
    assert cells[0] == {'world': 'default', 'rung': 'paper', 'seed': 3, 'steps': 100,
                        'out': str(tmp_path / 'default' / 'paper' / 'seed3')}
    with pytest.raises(LabError, match="unknown rungs \\['swept'\\]"):
        list(ladder_cells(tmp_path, rungs=('swept',)))


def test_the_table_has_one_row_per_world_and_rung_in_ladder_order(tmp_path):
    def cell(rung, seed, mis, ok=True):
        return {'spec': {'world': 'default', 'rung': rung, 'seed': seed, 'out': f'x/{seed}'},
                'ok': ok, 'misclassification_last': mis, 'plan_ms': 2.0, 'regions_final': 10,
                'learn_seconds': 0.5,
                **({} if ok else {'error': 'boom'})}
    results = [cell('all', 0, 0.004), cell('paper', 0, 0.002), cell('paper', 1, 0.004),
               cell('paper', 2, None, ok=False)]
    md, table = write_ladder(results, tmp_path, steps=100)
    rows = list(csv.DictReader(table.open()))
    assert [(r['rung'], r['seeds'], r['ok']) for r in rows] == [('paper', '3', '2'),
                                                                 ('all', '1', '1')]
    assert float(rows[0]['misclassification_last']) == pytest.approx(0.003)
    text = md.read_text()
    assert '| default | paper | 3 (1 failed) | n/a | 0.0030 | 10.0 |' in text
    assert text.splitlines()[6].endswith('| 2.00 | 0.50 |')  # plan ms, learning s
    assert '- `x/2`: boom' in text


def test_the_hybrid_refits_completely_every_interval():
    from types import SimpleNamespace as Step

    from ginko_learner.memory import RegionMemory
    memory = RegionMemory(('x',), {'right': (1,)}, dead_band=1e-6)  # the paper profile's band
    entries = [Step(before=(float(k % 50),), action='right', after=(float(k % 50) + 1.0,))
               for k in range(HYBRID_INTERVAL * 2)]
    observations, counts = _hybrid_learn(memory, entries)
    assert len(observations) == 2 * HYBRID_INTERVAL and counts.shape == (2001, 1)
    assert memory.repartitions == 2  # the two complete refits: nothing was misclassified
