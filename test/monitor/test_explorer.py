"""The random wander, reproducible for a seed.

The paper only says the robot was "set to wander randomly"; actions held for random durations
are ours.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from ginko_monitor.errors import InvalidMonitorInputError
from ginko_monitor.explorer import Wanderer

ACTIONS = ('move_down', 'move_left', 'move_right', 'move_up')


def holds(wanderer: Wanderer, n: int) -> list[tuple[str, int]]:
    """The first n holds as (action, length), read from the wanderer's own bookkeeping."""
    out = []
    for _ in range(n):
        action = wanderer.next_action()
        length = wanderer.remaining + 1
        for _ in range(wanderer.remaining):
            assert wanderer.next_action() == action
        out.append((action, length))
    return out


def test_same_seed_gives_the_same_actions():
    a = Wanderer(ACTIONS, seed=42)
    b = Wanderer(ACTIONS, seed=42)
    assert [a.next_action() for _ in range(500)] == [b.next_action() for _ in range(500)]


def test_different_seeds_give_different_actions():
    runs = {tuple(itertools.islice(iter(Wanderer(ACTIONS, seed=s).next_action, None), 200))
            for s in range(5)}
    assert len(runs) == 5


def test_holds_last_between_one_and_max_hold_steps_and_cover_the_range():
    lengths = [n for _, n in holds(Wanderer(ACTIONS, seed=0, max_hold=5), 400)]
    assert min(lengths) == 1 and max(lengths) == 5
    counts = np.bincount(lengths, minlength=6)[1:]
    assert counts.min() > 50  # roughly uniform over 1..5


def test_every_action_is_chosen():
    chosen = {a for a, _ in holds(Wanderer(ACTIONS, seed=3), 100)}
    assert chosen == set(ACTIONS)


def test_novelty_bias_tries_every_action_sooner():
    def first_full_cover(novelty: float, seed: int) -> int:
        w = Wanderer(ACTIONS, seed=seed, novelty=novelty)
        seen = set()
        for k, (a, _) in enumerate(holds(w, 200), start=1):
            seen.add(a)
            if len(seen) == len(ACTIONS):
                return k
        return 200
    plain = np.mean([first_full_cover(0.0, s) for s in range(40)])
    biased = np.mean([first_full_cover(20.0, s) for s in range(40)])
    assert biased < plain


def test_interrupt_ends_the_hold():
    w = Wanderer(ACTIONS, seed=0, max_hold=50)
    w.next_action()
    w.interrupt()
    assert w.remaining == 0
    w.next_action()
    assert w.current in ACTIONS


def test_a_shared_generator_is_used_as_given():
    rng = np.random.default_rng(7)
    w = Wanderer(ACTIONS, seed=rng)
    first = [w.next_action() for _ in range(50)]
    again = Wanderer(ACTIONS, seed=np.random.default_rng(7))
    assert first == [again.next_action() for _ in range(50)]


@pytest.mark.parametrize('kwargs', [
    {'actions': ()}, {'actions': ('a', 'a')}, {'max_hold': 0}, {'max_hold': 2.5},
    {'novelty': -1.0}])
def test_wanderer_rejects_bad_parameters(kwargs):
    options = {'actions': ACTIONS, **kwargs}
    with pytest.raises(InvalidMonitorInputError):
        Wanderer(options.pop('actions'), **options)
