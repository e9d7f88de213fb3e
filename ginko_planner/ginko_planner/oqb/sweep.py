"""Swept OQBs (ours): the subgoal's extension swept back until the first obstruction.

For a behaviour that changes one sensor, the OQB of a subgoal with respect to the action's
regions of that behaviour (the paper's concept class: "several disjoint characteristic regions
associated with a particular qualitative behaviour") is the extension of the subgoal swept back
until the first region of the same action with another behaviour (an obstruction); where an
obstruction covers only part of the subgoal's cross-section the sweep splits and goes on past it
in the rest (``backproject_sweep``). Under the model, travel from such an OQB stays in regions
of that behaviour until the subgoal is entered. Obstructions are met by their interiors: the
regions of a partition share their faces, and a robot moving along the face of a blocked region
is not blocked by it.

For a behaviour that changes several sensors at once (the paper's "down and to the left"), the
sweep is the paper's extension of the subgoal less the *shadows* of the obstructions
(``_sweep_diagonal``): the points from which the way to the subgoal, the box between the point
and the subgoal's nearest point (along every changing sensor from the point to the subgoal's
near face, the other sensors as they are), meets an obstruction's interior. With one changing
sensor that is the one-sensor sweep's reading. A path that changes one sensor faster than aimed
at can leave that box, and the OQB, early: the paper's ambiguity ("a diagonal move aimed at a
goal can leave its OQB early"), which the monitors patch. (The box to the subgoal's far faces
would be sound for every monotone path, but a goal given in some sensors only has infinite far
faces in the others, and every obstruction of the action would shadow it.) Every shadow is an
open box, so the rest is cut into boxes as the one-sensor sweep cuts its cross-section.
"""
from __future__ import annotations

import math
from typing import Sequence

from ginko_learner.box import Box
from ginko_learner.errors import InvalidParameterError
from ginko_learner.regions import Behaviour, Model

_Obstruction = tuple[tuple[float, ...], tuple[float, ...]]
_Record = tuple[float, float, float, float, tuple[float, ...], tuple[float, ...]]


def _sweep_records(obstructions: Sequence[_Obstruction], axis: int, sign: int
                   ) -> tuple[_Record, ...]:
    """Obstructions (nearest first) prepared for ``_sweep_pieces``, once per behaviour class.

    Each record is (way, reach, lower and upper bound along the other sensor of a 2-D model,
    lower, upper): the obstruction is on the way of a sweep entering the subgoal at ``entry``
    when ``way`` < the signed entry (``entry`` for an increasing sensor, ``-entry`` for a
    decreasing one), and a sweep it stops ends at ``reach``. The scan of a sweep is the
    planner's inner loop (``bench/plan_latency.py``); this keeps it to a few comparisons per
    obstruction. (Indexing the records by their faces, to skip those behind the entry, measured
    slower: the plain scan rejects one in about 30 ns.)
    """
    other = 1 - axis if obstructions and len(obstructions[0][0]) == 2 else axis
    out = []
    for q_lo, q_hi in obstructions:
        if sign > 0:
            way, reach = q_lo[axis], q_hi[axis]
        else:
            way, reach = -q_hi[axis], q_lo[axis]
        out.append((way, reach, q_lo[other], q_hi[other], q_lo, q_hi))
    return tuple(out)


def _sweep_pieces(lower: Sequence[float], upper: Sequence[float], axis: int, sign: int,
                  records: Sequence[_Record],
                  clearance: float = 0.0) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Swept OQBs of the box [lower, upper] for motion along ``axis`` in direction ``sign``.

    The subgoal's extension against the motion is cut at the nearest obstruction whose
    cross-section meets it (interiors: a face touching the cross-section does not cut); where
    that obstruction covers only part of the cross-section, the rest is swept again past it,
    keeping ``clearance`` from the obstruction's sides (see ``PlanningModel``). Every
    obstruction is passed at most once per piece, so this ends. ``records`` are the
    obstructions nearest first for this sign (``_sort_obstructions``, then ``_sweep_records``):
    the first one on the way that meets a piece is then the nearest. Pieces come out in a
    fixed order.
    """
    dim = len(lower)
    others = [j for j in range(dim) if j != axis]
    other = others[0] if dim == 2 else -1
    out: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    stack = [(list(lower), list(upper))]
    entry = lower[axis] if sign > 0 else upper[axis]
    signed_entry = entry if sign > 0 else -entry
    while stack:
        lo, hi = stack.pop()
        nearest = None
        if dim == 2:  # the common case, without the loop over the other sensors
            b_lo, b_hi = lo[other], hi[other]
            for record in records:
                if record[0] < signed_entry and record[2] < b_hi and record[3] > b_lo:
                    nearest = record
                    break
        else:
            for record in records:
                if record[0] >= signed_entry:
                    continue  # not on the way to the subgoal
                q_lo, q_hi = record[4], record[5]
                for j in others:
                    if not (q_lo[j] < hi[j] and q_hi[j] > lo[j]):
                        break
                else:
                    nearest = record
                    break
        if nearest is None:
            reach = -math.inf if sign > 0 else math.inf
        else:
            reach = nearest[1]
        if sign > 0 and reach < entry:
            lo_out = lo.copy()
            lo_out[axis] = reach
            out.append((tuple(lo_out), tuple(hi)))
        elif sign < 0 and reach > entry:
            hi_out = hi.copy()
            hi_out[axis] = reach
            out.append((tuple(lo), tuple(hi_out)))
        if nearest is None:
            continue
        q_lo, q_hi = nearest[4], nearest[5]
        rest_lo, rest_hi = lo.copy(), hi.copy()
        for j in others:  # the cross-section minus the obstruction's, as disjoint boxes
            if q_lo[j] > rest_lo[j]:
                piece_hi = rest_hi.copy()
                piece_hi[j] = q_lo[j] - clearance
                if piece_hi[j] >= rest_lo[j]:
                    stack.append((rest_lo.copy(), piece_hi))
                rest_lo[j] = q_lo[j]
            if q_hi[j] < rest_hi[j]:
                piece_lo = rest_lo.copy()
                piece_lo[j] = q_hi[j] + clearance
                if piece_lo[j] <= rest_hi[j]:
                    stack.append((piece_lo, rest_hi.copy()))
                rest_hi[j] = q_hi[j]
    return out


def _sweep_signed_2d(signed: Sequence[float], axis: int, sign: int,
                     records: Sequence[_Record], clearance: float) -> list[list[float]]:
    """``_sweep_pieces`` of a 2-D subgoal given and returned as signed bounds (lower, -upper).

    The same pieces in the same order, for the planner's common case: in two dimensions every
    piece keeps the subgoal's far bound along ``axis`` and differs only in its cross-section
    (one interval along the other sensor) and its reach, so the sweep is a stack of intervals
    and a scan of the records' first four fields (offline replay of ``bench/plan_latency.py``:
    the sweeps were ~40 % of a plan's time).
    """
    other = 1 - axis
    if sign > 0:
        entry = signed[axis]
        signed_entry = entry
    else:
        entry = -signed[2 + axis]
        signed_entry = -entry
    out: list[list[float]] = []
    stack = [(signed[other], -signed[2 + other])]
    while stack:
        b_lo, b_hi = stack.pop()
        for record in records:
            if record[0] < signed_entry and record[2] < b_hi and record[3] > b_lo:
                reach = record[1]
                break
        else:
            record = None
            reach = -math.inf if sign > 0 else math.inf
        if (reach < entry) if sign > 0 else (reach > entry):
            row = list(signed)
            row[other], row[2 + other] = b_lo, -b_hi
            if sign > 0:
                row[axis] = reach
            else:
                row[2 + axis] = -reach
            out.append(row)
        if record is None:
            continue
        q_lo, q_hi = record[2], record[3]
        if q_lo > b_lo:
            piece_hi = q_lo - clearance
            if piece_hi >= b_lo:
                stack.append((b_lo, piece_hi))
        if q_hi < b_hi:
            piece_lo = q_hi + clearance
            if piece_lo <= b_hi:
                stack.append((piece_lo, b_hi))
    return out


_MOST_DIAGONAL_PIECES = 64
"""Most swept OQBs of one subgoal and one diagonal behaviour: the cut of a box by many shadows
can multiply pieces; the first ones found are kept (each is a sound OQB, so fewer lose plans,
never soundness)."""


def _shadow(q_lo: Sequence[float], q_hi: Sequence[float], lower: Sequence[float],
            upper: Sequence[float], behaviour: Sequence[int]
            ) -> tuple[list[float], list[float]] | None:
    """The open box of points whose way to the subgoal meets the obstruction, or None.

    The way of a point p is the box from p to the subgoal's nearest point: along an increasing
    sensor [p, max(p, lower)], a decreasing one [min(p, upper), p], the others at p.
    """
    lo, hi = [], []
    for b, ql, qh, gl, gh in zip(behaviour, q_lo, q_hi, lower, upper):
        if b > 0:  # p < qh and max(p, gl) > ql
            lo.append(-math.inf if ql < gl else ql)
            hi.append(qh)
        elif b < 0:  # p > ql and min(p, gh) < qh
            lo.append(ql)
            hi.append(math.inf if qh > gh else qh)
        else:
            lo.append(ql)
            hi.append(qh)
        if not lo[-1] < hi[-1]:
            return None
    return lo, hi


def _sweep_diagonal(lower: Sequence[float], upper: Sequence[float], behaviour: Sequence[int],
                    obstructions: Sequence[_Obstruction], clearance: float = 0.0
                    ) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Swept OQBs of the box [lower, upper] for a behaviour changing one or more sensors.

    The paper's extension of the subgoal less the obstructions' shadows (``_shadow``), cut into
    boxes: a piece meeting a shadow is replaced by its parts beside it, sensor by sensor in
    order (the part beyond a shadow's far face along a changing sensor is the sweep's reach and
    keeps no clearance; the other parts keep ``clearance`` from the shadow). Pieces inside the
    subgoal are left out; at most ``_MOST_DIAGONAL_PIECES``, in a fixed order.
    """
    dim = len(lower)
    ext_lo = [lo if b <= 0 else -math.inf for b, lo in zip(behaviour, lower)]
    ext_hi = [hi if b >= 0 else math.inf for b, hi in zip(behaviour, upper)]
    shadows = []
    for q_lo, q_hi in obstructions:
        shade = _shadow(q_lo, q_hi, lower, upper, behaviour)
        if shade is not None and all(a < sh and b > sl for a, b, sl, sh in
                                     zip(ext_lo, ext_hi, *shade)):
            shadows.append(shade)
    out: list[tuple[tuple[float, ...], tuple[float, ...]]] = []
    stack = [(ext_lo, ext_hi, 0)]
    while stack and len(out) < _MOST_DIAGONAL_PIECES:
        lo, hi, first = stack.pop()
        hit = None
        for k in range(first, len(shadows)):
            s_lo, s_hi = shadows[k]
            if all(a < sh and b > sl for a, b, sl, sh in zip(lo, hi, s_lo, s_hi)):
                hit = k
                break
        if hit is None:
            if not all(gl <= a and b <= gh for a, b, gl, gh in zip(lo, hi, lower, upper)):
                out.append((tuple(lo), tuple(hi)))
            continue
        s_lo, s_hi = shadows[hit]
        rest_lo, rest_hi = lo.copy(), hi.copy()
        parts = []
        for j in range(dim):  # the piece minus the shadow, as disjoint boxes
            b = behaviour[j]
            if s_lo[j] > rest_lo[j]:
                part_hi = rest_hi.copy()
                part_hi[j] = s_lo[j] - (0.0 if b < 0 else clearance)
                if part_hi[j] >= rest_lo[j]:
                    parts.append((rest_lo.copy(), part_hi))
                rest_lo[j] = s_lo[j]
            if s_hi[j] < rest_hi[j]:
                part_lo = rest_lo.copy()
                part_lo[j] = s_hi[j] + (0.0 if b > 0 else clearance)
                if part_lo[j] <= rest_hi[j]:
                    parts.append((part_lo, rest_hi.copy()))
                rest_hi[j] = s_hi[j]
        for part_lo, part_hi in reversed(parts):  # popped in the order made
            stack.append((part_lo, part_hi, hit + 1))
    return out


def _sort_obstructions(boxes: Sequence[tuple[tuple[float, ...], tuple[float, ...]]], axis: int,
                       sign: int) -> tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]:
    """Obstructions nearest first for a sweep against ``sign`` (stable, so deterministic)."""
    if sign > 0:
        return tuple(sorted(boxes, key=lambda q: -q[1][axis]))
    return tuple(sorted(boxes, key=lambda q: q[0][axis]))


def _single_axis(behaviour: Sequence[int]) -> tuple[int, int] | None:
    """(axis, sign) of a behaviour that changes exactly one sensor, else None."""
    moving = [(i, b) for i, b in enumerate(behaviour) if b]
    return moving[0] if len(moving) == 1 else None


def backproject_sweep(goal: Box, model: Model, action: str, behaviour: Behaviour, *,
                      clearance: float = 0.0) -> list[Box]:
    """Swept OQBs of ``goal`` for the regions of ``action`` that show ``behaviour``.

    For a behaviour that changes several sensors, ``_sweep_diagonal`` (module docstring). For
    one that changes one sensor: the goal's extension against the motion is cut at the
    nearest region of the same action with another behaviour (its interior) whose cross-section
    meets it, and split where such a region covers only part of the cross-section; the parts
    swept on past it keep ``clearance`` from its sides. The action's regions are taken to cover
    the whole space (PLS leaves do); space they leave uncovered does not obstruct. Pieces lying
    inside the goal are left out (they make no progress).
    """
    if not any(behaviour):
        raise InvalidParameterError(
            f'a swept OQB needs a behaviour that changes a sensor, got {behaviour}')
    regions = model.get(action)
    if regions is None:
        raise InvalidParameterError(f'unknown action {action!r}; the model has {sorted(model)}')
    axis_sign = _single_axis(behaviour)
    if axis_sign is None:
        return [Box(lo, hi) for lo, hi in _sweep_diagonal(
            goal.lower, goal.upper, behaviour,
            [(r.box.lower, r.box.upper) for r in regions
             if tuple(r.behaviour) != tuple(behaviour)], clearance)]
    axis, sign = axis_sign
    obstructions = _sort_obstructions([(r.box.lower, r.box.upper) for r in regions
                                       if tuple(r.behaviour) != tuple(behaviour)], axis, sign)
    return [Box(lo, hi) for lo, hi in
            _sweep_pieces(goal.lower, goal.upper, axis, sign,
                          _sweep_records(obstructions, axis, sign), clearance)]
