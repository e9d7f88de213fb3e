"""The default world as exact geometry, a correct model of it, and a stand-in tree learner.

Room [0, 10]^2, obstacles A = [3, 4] x [0, 6] and B = [6, 7] x [4, 10], a disc robot of radius
0.25 starting at (1, 1), actions move_left/right/up/down of 0.2. A move is blocked where the
robot's centre would enter a wall or an obstacle inflated by the radius; the robot stops in
contact (``block=False``) or stays put (``block=True``, a collision cancels the move).
``run_in_world`` executes a plan in that world with the basic monitor only.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion
from ginko_monitor.monitors import MonitorEvent, PlanLike, SimpleMonitor

RADIUS = 0.25
STEP = 0.2
ROOM = (0.0, 10.0)
OBSTACLES = (Box((3.0, 0.0), (4.0, 6.0)), Box((6.0, 4.0), (7.0, 10.0)))
MOVES = {'move_right': (0, 1), 'move_left': (0, -1), 'move_up': (1, 1), 'move_down': (1, -1)}
NOMINAL = {'move_right': (1, 0), 'move_left': (-1, 0), 'move_up': (0, 1), 'move_down': (0, -1)}
FAR = Box((8.0, 8.0), (9.5, 9.5))
HOME = Box((0.5, 0.5), (1.5, 1.5))
INF = math.inf


class ExactWorld:
    """The default world's exact step function: coordinate motion blocked by inflated boxes."""

    def __init__(self, start: tuple[float, float] = (1.0, 1.0), *, block: bool = False) -> None:
        self.config = (float(start[0]), float(start[1]))
        self.block = block
        self.free = (ROOM[0] + RADIUS, ROOM[1] - RADIUS)
        self.inflated = [Box(tuple(v - RADIUS for v in o.lower),
                             tuple(v + RADIUS for v in o.upper)) for o in OBSTACLES]

    def step(self, action: str) -> tuple[float, float]:
        """Execute one action step and return the new configuration."""
        axis, sign = MOVES[action]
        other = 1 - axis
        p = list(self.config)
        v = p[axis]
        target = v + sign * STEP
        limit = self.free[1] if sign > 0 else self.free[0]
        for o in self.inflated:
            if not o.lower[other] < p[other] < o.upper[other]:
                continue  # sliding along a face or passing beside: not blocked
            if sign > 0 and o.lower[axis] >= v:
                limit = min(limit, o.lower[axis])
            if sign < 0 and o.upper[axis] <= v:
                limit = max(limit, o.upper[axis])
        inside = target <= limit if sign > 0 else target >= limit
        if self.block:
            p[axis] = target if inside else v
        else:
            p[axis] = target if inside else limit
        self.config = (p[0], p[1])
        return self.config


class TreeLearner:
    """A stand-in learner: a greedy Gini tree per action on exact data, leaves as regions.

    Not PLS (no significance test, so one datum can split), but it generalises the same way:
    axis-aligned leaves that extend to infinity at the edge of the data, boundaries placed
    conservatively (just including the data showing the nominal behaviour). Without data an
    action has its nominal behaviour everywhere: the inadequate initial model of the paper.
    """

    def __init__(self, nominal: dict[str, tuple[int, int]] = NOMINAL) -> None:
        self.nominal = dict(nominal)
        self.data: dict[str, tuple[list, list]] = {a: ([], []) for a in nominal}
        self.version = 0
        self.observed = 0
        self._model: dict[str, list[CharacteristicRegion]] | None = None

    def observe(self, before, action, after) -> None:
        self.data[action][0].append(tuple(before))
        self.data[action][1].append(tuple(np.subtract(after, before)))
        self._model = None
        self.version += 1
        self.observed += 1

    def model(self) -> dict[str, list[CharacteristicRegion]]:
        if self._model is None:
            self._model = {a: self._fit(a) for a in self.nominal}
        return self._model

    def _fit(self, action: str) -> list[CharacteristicRegion]:
        xs, changes = self.data[action]
        if not xs:
            return [CharacteristicRegion(action, 0, Box.everything(2), self.nominal[action])]
        x = np.array(xs)
        c = np.array(changes)
        behaviour = np.where(np.abs(c) > 1e-9, np.sign(c), 0).astype(int)
        classes, y = np.unique(behaviour, axis=0, return_inverse=True)
        self._positive = np.all(behaviour == np.array(self.nominal[action]), axis=1)
        leaves: list = []
        self._grow(x, y.reshape(-1), np.arange(len(x)), [-INF, -INF], [INF, INF], leaves)
        out: list[CharacteristicRegion] = []
        for lo, hi, idx in leaves:
            counts = np.bincount(y.reshape(-1)[idx], minlength=len(classes))
            k = int(np.argmax(counts))
            out.append(CharacteristicRegion(
                action, len(out), Box(tuple(lo), tuple(hi)), tuple(int(v) for v in classes[k]),
                data_count=len(idx), support=int(counts[k]),
                change_mean=tuple(c[idx].mean(axis=0).tolist()),
                change_std=tuple(c[idx].std(axis=0).tolist())))
        return out

    def _grow(self, x, y, idx, lo, hi, leaves) -> None:
        ys = y[idx]
        if len(idx) < 2 or np.all(ys == ys[0]):
            leaves.append((lo, hi, idx))
            return
        k = int(y.max()) + 1
        n = len(idx)
        best = None
        for d in range(2):
            order = idx[np.argsort(x[idx, d], kind='stable')]
            v = x[order, d]
            left = np.cumsum(np.eye(k)[y[order]], axis=0)[:-1]
            right = left[-1] + np.eye(k)[y[order[-1]]] - left
            nl = np.arange(1, n)[:, None]
            gini = (nl[:, 0] * (1 - ((left / nl) ** 2).sum(1))
                    + (n - nl[:, 0]) * (1 - ((right / (n - nl)) ** 2).sum(1)))
            gini = np.where(v[1:] > v[:-1], gini, np.inf)
            j = int(np.argmin(gini))
            if np.isfinite(gini[j]) and (best is None or gini[j] < best[0] - 1e-12):
                # conservative placement: the boundary just includes the positive side's data
                positive = self._positive
                left_share = np.mean(positive[order[:j + 1]])
                right_share = np.mean(positive[order[j + 1:]])
                t = v[j] if left_share >= right_share else v[j + 1]
                best = (gini[j], d, t, order[:j + 1], order[j + 1:])
        if best is None:
            leaves.append((lo, hi, idx))
            return
        _, d, t, left_idx, right_idx = best
        left_hi = list(hi)
        left_hi[d] = t
        right_lo = list(lo)
        right_lo[d] = t
        self._grow(x, y, left_idx, lo, left_hi, leaves)
        self._grow(x, y, right_idx, right_lo, hi, leaves)


def _b(xlo: float, xhi: float, ylo: float, yhi: float) -> Box:
    return Box((xlo, ylo), (xhi, yhi))


# Each action's true behaviour as a partition: (box, moves?). Blocked boxes hold the face where
# the robot stops and the obstacle behind it; free boxes cover the rest (obstacle interiors
# included where no face blocks the action, as a learner would label them).
_CORRECT = {
    'move_right': [
        (_b(-INF, 2.75, -INF, INF), True), (_b(2.75, 4.25, -INF, 6.25), False),
        (_b(2.75, 4.25, 6.25, INF), True), (_b(4.25, 5.75, -INF, INF), True),
        (_b(5.75, 7.25, -INF, 3.75), True), (_b(5.75, 7.25, 3.75, INF), False),
        (_b(7.25, 9.75, -INF, INF), True), (_b(9.75, INF, -INF, INF), False)],
    'move_left': [
        (_b(-INF, 0.25, -INF, INF), False), (_b(0.25, 2.75, -INF, INF), True),
        (_b(2.75, 4.25, -INF, 6.25), False), (_b(2.75, 4.25, 6.25, INF), True),
        (_b(4.25, 5.75, -INF, INF), True), (_b(5.75, 7.25, -INF, 3.75), True),
        (_b(5.75, 7.25, 3.75, INF), False), (_b(7.25, INF, -INF, INF), True)],
    'move_up': [
        (_b(-INF, 5.75, -INF, 9.75), True), (_b(5.75, 7.25, -INF, 3.75), True),
        (_b(5.75, 7.25, 3.75, 9.75), False), (_b(7.25, INF, -INF, 9.75), True),
        (_b(-INF, INF, 9.75, INF), False)],
    'move_down': [
        (_b(-INF, INF, -INF, 0.25), False), (_b(-INF, 2.75, 0.25, INF), True),
        (_b(2.75, 4.25, 0.25, 6.25), False), (_b(2.75, 4.25, 6.25, INF), True),
        (_b(4.25, INF, 0.25, INF), True)],
}


def correct_model() -> dict[str, list[CharacteristicRegion]]:
    """A correct model of the default world, with mean changes of one step."""
    model = {}
    for action, regions in _CORRECT.items():
        out: list[CharacteristicRegion] = []
        for box, moves in regions:
            behaviour = NOMINAL[action] if moves else (0, 0)
            mean = tuple(STEP * b for b in behaviour)
            out.append(CharacteristicRegion(action, len(out), box, behaviour, data_count=10,
                                            support=10, change_mean=mean,
                                            change_std=(0.0, 0.0)))
        model[action] = out
    return model


def initial_model() -> dict[str, list[CharacteristicRegion]]:
    """The paper's inadequate initial model: one all-space region per action, nominal."""
    return {a: [CharacteristicRegion(a, i, Box.everything(2), b)]
            for i, (a, b) in enumerate(NOMINAL.items())}



def run_in_world(world: ExactWorld, p: PlanLike, goal: Box, max_steps: int = 2000) -> bool:
    """Whether a plan, executed in an exact world with the basic monitor only (no patch, no
    learning), brings the world into the goal; a blocked step or a premature exit is False."""
    monitor = SimpleMonitor()
    index = 0
    config: Sequence[float] = world.config
    for _ in range(max_steps):
        result = monitor.check(p, goal, index, config)
        if result.event is MonitorEvent.GOAL_REACHED:
            return True
        if result.event is MonitorEvent.PREMATURE_EXIT:
            return False
        if result.event is MonitorEvent.NEXT_REGION:
            index = result.index
            continue
        after = world.step(p.steps[index].action)
        if after == config:
            return False  # blocked
        config = after
    return False
