"""ginko_learner.plausibility: which experiences are real (issue 17 item 1)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ginko_learner.errors import InvalidDataError, InvalidParameterError
from ginko_learner.memory import RegionMemory
from ginko_learner.parameters import LearnerParameters
from ginko_learner.plausibility import REASONS, Limits, StepLedger, refusal, refusal_codes

INITIAL = {'move_right': (1, 0), 'move_up': (0, 1)}


def test_a_repeated_step_is_a_duplicate_and_an_older_one_an_earlier_step():
    ledger = StepLedger()
    assert [ledger.admit(0, s) for s in (1, 2, 2, 1, 3)] == \
        [None, None, 'duplicate', 'duplicate', None]
    assert ledger.admit(0, 0) == 'earlier step'  # never admitted, older than the newest
    assert ledger.refused == {'duplicate': 2, 'earlier step': 1}
    assert ledger.last == (0, 3)


def test_a_new_episode_goes_on_from_the_same_step_and_an_old_episode_is_refused():
    ledger = StepLedger()
    assert ledger.admit(3, 10) is None
    assert ledger.admit(4, 11) is None  # reset at step 10, then one step
    assert ledger.admit(3, 12) == 'earlier step'
    assert ledger.admit(9, 0) is None  # a restarted simulator: fresh episode, step 0
    assert ledger.unseen == 0


def test_the_ledger_counts_the_steps_it_never_saw():
    ledger = StepLedger()
    for step in (1, 2, 5, 6, 10):
        assert ledger.admit(0, step) is None
    assert (ledger.unseen, ledger.gaps) == (2 + 3, 2)


def test_the_ledger_stays_bounded_under_a_flood_of_distinct_keys():
    ledger = StepLedger(window=16)
    for step in range(10_000):
        ledger.admit(0, step)
    assert len(ledger._recent) == 16


@pytest.mark.parametrize('before, after, reason', [
    ((1.0, 1.0), (1.5, 1.0), None),
    ((1.0, math.nan), (1.5, 1.0), 'not finite'),
    ((1.0, 1.0), (math.inf, 1.0), 'not finite'),
    ((1.0, 1.0), (1e308, 1.0), 'value out of bounds'),
    ((-1e7, 1.0), (-1e7, 1.0), 'value out of bounds'),
    ((1.0, 1.0), (1.0, 20_001.0), 'change too large'),
])
def test_refusal_names_the_reason(before, after, reason):
    got = refusal(before, after, Limits())
    assert (got if got is None else got.split(' (')[0]) == reason


def test_a_change_that_overflows_is_refused_even_with_huge_limits():
    limits = Limits(max_abs_value=1e308, max_change=1e308)
    assert refusal((-1e308,), (1e308,), limits) == 'change not finite'


def test_the_column_codes_agree_with_the_ledger_and_refusal_one_by_one():
    rng = np.random.default_rng(0)
    n = 300
    before = rng.normal(size=(n, 2))
    after = before + rng.normal(scale=0.3, size=(n, 2))
    after[7] = (1e308, 0.0)
    before[9, 1] = math.nan
    after[11] = (-1e308, 0.0)
    before[11] = (1e308, 0.0)
    after[13, 0] = before[13, 0] + 3.0
    episode = np.zeros(n, dtype=np.int64)
    step = np.arange(1, n + 1, dtype=np.int64)
    step[20] = step[19]  # a duplicate
    step[30] = 0  # an earlier step (never admitted)
    limits = Limits(max_abs_value=1e6, max_change=2.5)
    codes = refusal_codes(before, after, episode, step, limits)
    ledger = StepLedger()
    expected = []
    for b, a, e, s in zip(before.tolist(), after.tolist(), episode.tolist(), step.tolist()):
        why = ledger.admit(e, s) or refusal(b, a, limits)
        expected.append(0 if why is None else REASONS.index(why.split(' (')[0]) + 1)
    assert codes.tolist() == expected
    assert {REASONS[c - 1] for c in codes.tolist() if c} == {
        'duplicate', 'earlier step', 'not finite', 'value out of bounds', 'change too large'}


def test_limits_must_be_positive_numbers():
    with pytest.raises(InvalidParameterError, match='max_change'):
        Limits(max_change=0.0)
    with pytest.raises(InvalidParameterError, match='max_abs_value'):
        LearnerParameters(max_abs_value=math.nan)


def test_the_memory_never_stores_an_infinite_change():
    memory = RegionMemory(('x', 'y'), INITIAL)
    with pytest.raises(InvalidDataError, match='not finite'):
        memory.observe((-1e308, 1.0), 'move_right', (1e308, 1.0))
    with pytest.raises(InvalidDataError, match='not finite'):
        memory.observe_many(np.array([[-1e308, 1.0]]), 'move_right', np.array([[1e308, 1.0]]))
    assert memory.experiences == 0
