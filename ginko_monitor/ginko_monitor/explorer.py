"""The explorer: the paper's robot "set to wander randomly" (section 5).

How it wanders is ours: random actions held for random durations (1..max_hold steps).

When no plan exists or plans keep failing, GINKO explores and learns from what happens (paper,
sections 1 and 5). The wanderer is seeded with a numpy Generator, so a run is reproducible:
the same seed gives the same actions. An optional novelty bias favours actions not chosen
lately, so that a short exploration tries every action.

>>> w1 = Wanderer(('move_left', 'move_right'), seed=3, max_hold=4)
>>> w2 = Wanderer(('move_left', 'move_right'), seed=3, max_hold=4)
>>> [w1.next_action() for _ in range(50)] == [w2.next_action() for _ in range(50)]
True
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ginko_monitor.errors import InvalidMonitorInputError


class Wanderer:
    """Random actions held for random durations (uniform 1..max_hold steps), seeded.

    Args:
        actions: the actions to choose from (distinct names).
        seed: an int seed or a numpy Generator (shared generators make streams interleave).
        max_hold: the longest hold, in steps.
        novelty: bias toward actions not chosen lately; 0 picks uniformly. An action's weight is
            ``1 + novelty * age / max_age``, its age counted in holds since it was last chosen
            (never chosen: oldest).
    """

    def __init__(self, actions: Sequence[str], *, seed: int | np.random.Generator = 0,
                 max_hold: int = 20, novelty: float = 0.0) -> None:
        names = tuple(actions)
        if not names:
            raise InvalidMonitorInputError('the wanderer needs at least one action')
        if len(set(names)) != len(names):
            raise InvalidMonitorInputError(f'action names must be distinct, got {names}')
        if isinstance(max_hold, bool) or not isinstance(max_hold, (int, np.integer)) \
                or max_hold < 1:
            raise InvalidMonitorInputError(f'max_hold must be an integer >= 1, got {max_hold!r}')
        if not novelty >= 0.0:
            raise InvalidMonitorInputError(f'novelty must be >= 0, got {novelty!r}')
        self.actions = names
        self.max_hold = int(max_hold)
        self.novelty = float(novelty)
        self._rng = seed if isinstance(seed, np.random.Generator) else \
            np.random.default_rng(seed)
        self._holds = 0
        self._last_chosen = np.full(len(names), -1, dtype=np.int64)
        self._current: str | None = None
        self._remaining = 0

    @property
    def current(self) -> str | None:
        """The action being held, or None before the first call."""
        return self._current

    @property
    def remaining(self) -> int:
        """Steps left in the current hold."""
        return self._remaining

    def interrupt(self) -> None:
        """End the current hold, e.g. after the action was blocked."""
        self._remaining = 0

    def next_action(self) -> str:
        """The action for the next step: the held one, or a new random choice and hold."""
        if self._remaining <= 0:
            if self.novelty > 0.0:
                age = (self._holds - self._last_chosen).astype(float)
                weights = 1.0 + self.novelty * age / age.max()
                index = int(self._rng.choice(len(self.actions), p=weights / weights.sum()))
            else:
                index = int(self._rng.integers(len(self.actions)))
            self._current = self.actions[index]
            self._remaining = int(self._rng.integers(1, self.max_hold + 1))
            self._last_chosen[index] = self._holds
            self._holds += 1
        self._remaining -= 1
        assert self._current is not None
        return self._current
