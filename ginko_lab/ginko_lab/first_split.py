"""When the first partition goes up: the paper's Section 5 claim, measured.

The paper: "After a short while, the first obstacle is encountered, and forward progress is
halted ... At this point, a partition is erected". :func:`first_split` finds, in a run learned
again (``ginko_lab.replay``), the first experience of an action that did not move the robot
(every sensor the action's nominal behaviour changes read constant) and the first experience
after which the action has more than one region; the delay is the number of wander steps (of
any action) between them, 0 when the split came with the blocked datum itself.
``report.json`` holds each seed's (``first_split_per_seed``) and their median
(``first_split_delay_steps``).
"""
from __future__ import annotations

import statistics
from dataclasses import dataclass
from typing import Any, Optional, Sequence

__all__ = ['FirstSplit', 'first_split', 'median_delay']


@dataclass(frozen=True)
class FirstSplit:
    """The first blocked datum of an action and its first split, as 1-based step numbers."""

    action: str
    blocked_step: Optional[int]
    """The experience (1 = the first) of the first datum of ``action`` that did not move."""
    split_step: Optional[int]
    """The first experience after which ``action`` has more than one region."""

    @property
    def delay(self) -> Optional[int]:
        """Wander steps from the blocked datum to the split (None: either never happened)."""
        if self.blocked_step is None or self.split_step is None:
            return None
        return self.split_step - self.blocked_step

    def as_dict(self) -> dict[str, Any]:
        return {'action': self.action, 'blocked_step': self.blocked_step,
                'split_step': self.split_step, 'delay_steps': self.delay}


def first_split(replay_: Any, action: str = 'move_right', *,
                steps: Optional[int] = None) -> FirstSplit:
    """The first blocked datum of ``action`` and its first split in the first ``steps``
    experiences of a replay (all of them by default).

    >>> from types import SimpleNamespace as O
    >>> import numpy as np
    >>> obs = [O(action='move_right', observed=(1, 0)), O(action='move_up', observed=(0, 0)),
    ...        O(action='move_right', observed=(0, 0)), O(action='move_up', observed=(0, 1))]
    >>> counts = np.array([[1, 1], [1, 1], [1, 1], [1, 1], [2, 1]])
    >>> r = O(observations=obs, region_counts=counts, actions=('move_right', 'move_up'),
    ...       memory=O(nominal=lambda a: (1, 0)))
    >>> first_split(r).as_dict()
    {'action': 'move_right', 'blocked_step': 3, 'split_step': 4, 'delay_steps': 1}
    """
    if action not in replay_.actions:
        return FirstSplit(action, None, None)
    moving = [i for i, v in enumerate(replay_.memory.nominal(action)) if v]
    n = len(replay_.observations) if steps is None else min(steps, len(replay_.observations))
    blocked = next((k + 1 for k, obs in enumerate(replay_.observations[:n])
                    if obs.action == action and all(obs.observed[i] == 0 for i in moving)),
                   None)
    column = replay_.region_counts[1:n + 1, replay_.actions.index(action)]
    hits = (column > 1).nonzero()[0]
    split = int(hits[0]) + 1 if hits.shape[0] else None
    return FirstSplit(action, blocked, split)


def median_delay(splits: Sequence[FirstSplit]) -> Optional[float]:
    """The median delay over seeds; a seed whose split never came counts as the longest
    (None when no seed met a blocked datum)."""
    met = [s for s in splits if s.blocked_step is not None]
    if not met:
        return None
    delays = [s.delay if s.delay is not None else float('inf') for s in met]
    value = statistics.median(delays)
    return None if value == float('inf') else float(value)
