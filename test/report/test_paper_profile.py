"""The `paper` profile (docs/paper-profile.md): its files, and the report saying which ran and
how soon the first move_right partition went up after the first blocked datum."""
from __future__ import annotations

import json

import pytest

from ginko_lab.errors import LabError
from ginko_lab.profiles import (PROFILES, learning_overrides, load_profile, profile_file,
                                profile_name)
from ginko_learner.parameters import LearnerParameters
from ginko_planner.parameters import NavigationParameters


def test_every_profile_is_a_params_file_whose_sections_the_nodes_accept():
    for name in PROFILES:
        profile = load_profile(name)
        assert profile_name(profile_file(name)) == name
        LearnerParameters.from_mapping(profile['ginko_learner'])
        NavigationParameters.from_mapping(profile['ginko_planner'])
    assert profile_name(None) == 'default'


def test_the_paper_profile_turns_every_addition_off():
    assert learning_overrides('paper') == {
        'repartitioning': 'incremental', 'consistency': 'active', 'boundary': 'conservative',
        'passive_interval': 100, 'significance': 'fixed', 't_alpha': 1.0,
        'split_ranking': 'dissimilarity'}
    options = NavigationParameters.from_mapping(
        load_profile('paper')['ginko_planner']).navigator_options()
    assert options == {'oqb': 'paper', 'optimistic': False, 'clearance': 0.0,
                       'probe_share': 0.0, 'novelty': 0.0, 'follow_obstacles': False,
                       'max_hold': 10}
    # the default profile is today's: every default of the tables
    assert NavigationParameters.from_mapping(load_profile('default')['ginko_planner']) == \
        NavigationParameters()
    assert LearnerParameters.from_mapping(load_profile('default')['ginko_learner']) == \
        LearnerParameters()


def test_an_unknown_profile_is_one_line_naming_the_shipped_ones():
    with pytest.raises(LabError, match=r"unknown profile 'papr'; expected one of \['default', "
                                       r"'paper'\]"):
        profile_file('papr')


def _report(runs, out, **kwargs) -> dict:
    from ginko_lab.report import write_report
    write_report(runs, out, plans=False, say=lambda line: None, **kwargs)
    return json.loads((out / 'report.json').read_text())


def test_the_paper_profile_splits_at_the_first_blocked_datum_and_the_default_much_later(
        make_run, tmp_path):
    paper = [make_run(f'paper{s}', seed=s, steps=300, profile='paper') for s in (0, 1)]
    data = _report(paper, tmp_path / 'paper-report')
    assert data['profile'] == 'paper'
    assert data['learner']['split_ranking'] == 'dissimilarity'
    per_seed = {r['seed']: (r['blocked_step'], r['split_step']) for r in
                data['first_split_per_seed']}
    assert per_seed == {0: (77, 77), 1: (47, 47)}  # the wanders of seeds 0 and 1
    assert data['first_split_delay_steps'] == 0
    default = [make_run(f'default{s}', seed=s, steps=300) for s in (0, 1)]
    data = _report(default, tmp_path / 'default-report')
    assert data['profile'] == 'default'
    assert [(r['blocked_step'], r['split_step']) for r in data['first_split_per_seed']] == \
        [(77, 211), (47, 169)]
    assert data['first_split_delay_steps'] == 128.0  # the median of 134 and 122
    # a default run reported as the paper would have learned it
    data = _report(default, tmp_path / 'as-paper', profile='paper')
    assert data['profile'] == 'paper' and data['first_split_delay_steps'] == 0


def test_a_split_that_never_comes_counts_as_the_longest_delay():
    from ginko_lab.first_split import FirstSplit, median_delay
    splits = [FirstSplit('move_right', 10, 10), FirstSplit('move_right', 5, None),
              FirstSplit('move_right', 8, None)]
    assert median_delay(splits) is None  # two of three never split: the median is unbounded
    assert median_delay(splits[:2] + [FirstSplit('move_right', 3, 7)]) == 4.0
    assert median_delay([FirstSplit('move_right', None, None)]) is None
