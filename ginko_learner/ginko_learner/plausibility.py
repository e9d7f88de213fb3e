"""Which experiences are real: the checks a datum passes before the learner learns it.

Ours, not the paper's (the paper's robot never lied). A live learner shares its topics with
every peer on the domain, so an experience is learned only if

* its step is new: (episode, step) is later than every experience admitted so far
  (:class:`StepLedger`). The simulator and the adapter count steps up and never repeat one, and
  a restarted simulator starts a fresh episode, so a repeat is a duplicate (dropped, counted)
  and an earlier key is a step of a past episode or a replay (refused, counted);
* its values are plausible readings (:class:`Limits`): finite, at most ``max_abs_value`` in
  magnitude, and a change per step that is finite and at most ``max_change`` per sensor. The
  simulator never publishes anything else (its room is bounded and one step is ``step_size``);
  the adapter refuses non-finite readings and scan ranges outside their message's limits.

The live learner (``learner_node``) and offline relearning (``ginko_lab.relearn``) apply the
same checks, so relearning a bag gives the live model: :func:`refusal` per experience and
:func:`refusal_codes` on whole columns return the same verdicts.

>>> limits = Limits(max_abs_value=100.0, max_change=2.0)
>>> refusal((1.0, 1.0), (1.5, 1.0), limits) is None
True
>>> refusal((1.0, 1.0), (1e308, 1.0), limits)
'value out of bounds (|value| > 100.0)'
>>> refusal((-1e308, 1.0), (1e308, 1.0), Limits())
'value out of bounds (|value| > 1000000.0)'
>>> ledger = StepLedger()
>>> ledger.admit(0, 1), ledger.admit(0, 1), ledger.admit(0, 2)
(None, 'duplicate', None)
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ginko_learner.errors import InvalidParameterError
from ginko_ros.streams import StepGaps

__all__ = ['ADMITTED', 'REASONS', 'Limits', 'StepLedger', 'refusal', 'refusal_codes']

#: Reasons an experience is refused, in the order they are checked; code i+1 in
#: :func:`refusal_codes` is ``REASONS[i]`` (0 is admitted).
REASONS = ('duplicate', 'earlier step', 'not finite', 'value out of bounds',
           'change not finite', 'change too large')
ADMITTED = 0


@dataclass(frozen=True)
class Limits:
    """Bounds of a plausible reading: any value beyond them is no robot's we drive.

    Attributes:
        max_abs_value: Largest magnitude of a sensor value (metres, radians: the shipped worlds
            are a few metres across; an outdoor robot's odometry a few kilometres).
        max_change: Largest change of one sensor in one step (the simulator's steps are
            ``step_size``, 0.5 m by default; a heading wraps by at most 2 pi).
    """

    max_abs_value: float = 1e6
    max_change: float = 1e4

    def __post_init__(self) -> None:
        for name in ('max_abs_value', 'max_change'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not value > 0 or math.isnan(value):
                raise InvalidParameterError(f'{name} must be a number > 0; got {value!r}')
            object.__setattr__(self, name, float(value))

    def describe(self, reason: str) -> str:
        """A reason with the limit it broke."""
        if reason == 'value out of bounds':
            return f'{reason} (|value| > {self.max_abs_value})'
        if reason == 'change too large':
            return f'{reason} (|change| > {self.max_change} in one step)'
        return reason


def refusal(before: Sequence[float], after: Sequence[float], limits: Limits) -> str | None:
    """Why the values of an experience are implausible, or None when they are plausible."""
    if not all(map(math.isfinite, before)) or not all(map(math.isfinite, after)):
        return limits.describe('not finite')
    bound = limits.max_abs_value
    if any(abs(v) > bound for v in before) or any(abs(v) > bound for v in after):
        return limits.describe('value out of bounds')
    change = [y - x for x, y in zip(before, after)]
    if not all(map(math.isfinite, change)):
        return limits.describe('change not finite')
    if any(abs(c) > limits.max_change for c in change):
        return limits.describe('change too large')
    return None


def refusal_codes(before: np.ndarray, after: np.ndarray, episode: np.ndarray,
                  step: np.ndarray, limits: Limits,
                  ledger: StepLedger | None = None) -> np.ndarray:
    """:func:`refusal` and a :class:`StepLedger` on whole columns, in the order formed.

    Returns one code per experience: 0 admitted, else ``REASONS.index(reason) + 1``. A refused
    experience still takes its key, as in the live learner (its step did happen). Pass a
    ``ledger`` to read its counts (``unseen``, ``gaps``) afterwards.
    """
    n = int(step.size)
    codes = np.zeros(n, dtype=np.int8)
    if ledger is None:
        ledger = StepLedger(window=max(2, n))
    for i, (e, s) in enumerate(zip(episode.tolist(), step.tolist())):
        verdict = ledger.admit(e, s)
        if verdict is not None:
            codes[i] = REASONS.index(verdict) + 1
    with np.errstate(over='ignore', invalid='ignore'):
        finite = np.isfinite(before).all(axis=1) & np.isfinite(after).all(axis=1)
        inside = (np.abs(before) <= limits.max_abs_value).all(axis=1) & \
            (np.abs(after) <= limits.max_abs_value).all(axis=1)
        change = after - before
        change_finite = np.isfinite(change).all(axis=1)
        small = (np.abs(change) <= limits.max_change).all(axis=1)
    for reason, ok in (('not finite', finite), ('value out of bounds', inside),
                       ('change not finite', change_finite), ('change too large', small)):
        codes[(codes == ADMITTED) & ~ok] = REASONS.index(reason) + 1
    return codes


class StepLedger:
    """Admits each (episode, step) once and only after every key admitted before it.

    Bounded: it keeps the newest key and the last ``window`` keys (to tell a duplicate from
    an earlier step in the count), whatever a peer sends. It also counts the steps it never
    saw: the executor's step counter runs on across episodes (a reset keeps it, a restarted
    simulator starts a fresh episode at 0), so a jump from step s to s + k misses k - 1 steps.
    """

    def __init__(self, *, window: int = 4096, last: tuple[int, int] | None = None) -> None:
        self._window = window
        self._recent: OrderedDict[tuple[int, int], None] = OrderedDict()
        self._last = last
        self.refused = {reason: 0 for reason in REASONS[:2]}
        self._gaps = StepGaps(None if last is None else last[1])

    @property
    def last(self) -> tuple[int, int] | None:
        """The newest admitted (episode, step)."""
        return self._last

    def admit(self, episode: int, step: int) -> str | None:
        """None if (episode, step) is new (it is then taken), else why it is refused."""
        key = (int(episode), int(step))
        if self._last is not None and key <= self._last:
            reason = 'duplicate' if key == self._last or key in self._recent else 'earlier step'
            self.refused[reason] += 1
            return reason
        self._gaps.see(key[1])
        self._last = key
        self._recent[key] = None
        if len(self._recent) > self._window:
            self._recent.popitem(last=False)
        return None

    @property
    def unseen(self) -> int:
        """Steps between admitted ones that were never admitted nor refused here."""
        return self._gaps.unseen

    @property
    def gaps(self) -> int:
        """Runs of such steps."""
        return self._gaps.gaps
