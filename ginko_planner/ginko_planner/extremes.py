"""Plans and goals beyond what the robot has seen (ours, issue #21 item 8 and #17 item 7).

The learner knows the sensor extremes of every configuration it has seen (the paper's outer
rectangle, ``Model.known_lower``/``known_upper``). A region's bounds beyond them are
extrapolated: nothing was observed there. A plan from a start outside them is still made when
the model allows, and says so; a navigation goal that no seen configuration lies in is
accepted with a message and a smaller step budget, so a goal far outside the world ends
instead of running the whole budget.

>>> outside_seen([12.0, 1.0], [0.5, 0.5], [9.5, 9.5], ['x', 'y'])
'x 12 > 9.5'
>>> outside_seen([1.0, 1.0], [0.5, 0.5], [9.5, 9.5], ['x', 'y'])
''
>>> goal_outside_seen([20, 20], [21, 21], [0.5, 0.5], [9.5, 9.5], ['x', 'y'])
'x [20, 21] > 9.5, y [20, 21] > 9.5'
"""
from __future__ import annotations

from typing import Optional, Sequence

__all__ = ['goal_outside_seen', 'goal_note', 'outside_seen', 'start_note']


def _names(names: Optional[Sequence[str]], count: int) -> list[str]:
    names = list(names or [])
    return names if len(names) == count else [f'sensor {i}' for i in range(count)]


def outside_seen(point: Sequence[float], lower: Sequence[float], upper: Sequence[float],
                 names: Optional[Sequence[str]] = None) -> str:
    """Each sensor of ``point`` beyond the extremes seen (``'x 12 > 9.5'``); '' when none is,
    or when nothing was seen yet (empty or mismatched bounds)."""
    if not lower or len(lower) != len(point) or len(upper) != len(point):
        return ''
    labels = _names(names, len(point))
    parts = []
    for name, v, lo, hi in zip(labels, point, lower, upper):
        if v < lo:
            parts.append(f'{name} {v:g} < {lo:g}')
        elif v > hi:
            parts.append(f'{name} {v:g} > {hi:g}')
    return ', '.join(parts)


def goal_outside_seen(goal_lower: Sequence[float], goal_upper: Sequence[float],
                      lower: Sequence[float], upper: Sequence[float],
                      names: Optional[Sequence[str]] = None) -> str:
    """Each sensor along which the goal region lies wholly beyond the extremes seen, so that no
    configuration seen lies in it; '' when it overlaps them (or nothing was seen yet)."""
    n = len(goal_lower)
    if not lower or len(lower) != n or len(upper) != n or len(goal_upper) != n:
        return ''
    labels = _names(names, n)
    parts = []
    for name, glo, ghi, lo, hi in zip(labels, goal_lower, goal_upper, lower, upper):
        if ghi < lo:
            parts.append(f'{name} [{glo:g}, {ghi:g}] < {lo:g}')
        elif glo > hi:
            parts.append(f'{name} [{glo:g}, {ghi:g}] > {hi:g}')
    return ', '.join(parts)


def start_note(start: Sequence[float], lower: Sequence[float], upper: Sequence[float],
               names: Optional[Sequence[str]] = None) -> str:
    """The sentence a plan's message gains when its start lies outside what was seen; ''."""
    beyond = outside_seen(start, lower, upper, names)
    if not beyond:
        return ''
    return (f'the start lies outside the sensor extremes seen so far ({beyond}): the region '
            f'bounds there are extrapolated')


def goal_note(goal_lower: Sequence[float], goal_upper: Sequence[float],
              lower: Sequence[float], upper: Sequence[float],
              names: Optional[Sequence[str]], budget: int) -> str:
    """The sentence a navigation's message gains when its goal lies outside every
    configuration seen; ''."""
    beyond = goal_outside_seen(goal_lower, goal_upper, lower, upper, names)
    if not beyond:
        return ''
    return (f'the goal lies outside every configuration seen so far ({beyond}): accepted '
            f'with a step budget of {budget}')
