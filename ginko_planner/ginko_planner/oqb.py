"""Orthogonal-Qualitative Backprojection (OQB) planning (paper, section 3).

The OQB of a goal region R_g with respect to a characteristic region R_c is the intersection of
R_c with the extension of R_g in the inverse direction of R_c's qualitative behaviour, read per
sensor ("orthogonally"): an increasing sensor extends the goal to (-inf, upper], a decreasing one
to [lower, +inf), a constant one keeps [lower, upper]. So the OQB stays a box, and a diagonal
behaviour may qualify the whole region, as the paper says (``backproject``).

Read literally, the OQB of a far region promises to carry the robot through whatever lies between
the region and the goal, obstacles included: on a correct model of the default world the
shortest literal plan from (1, 1) is "up, then right" straight through obstacle B. The planner
therefore offers three readings (``oqb=``):

- ``'sweep'`` (default): for a behaviour that changes one sensor, the OQB of a subgoal with
  respect to the action's regions of that behaviour (the paper's concept class: "several
  disjoint characteristic regions associated with a particular qualitative behaviour") is the
  extension of the subgoal swept back until the first region of the same action with another
  behaviour (an obstruction); where an obstruction covers only part of the subgoal's
  cross-section the sweep splits and goes on past it in the rest (``backproject_sweep``). Under
  the model, travel from such an OQB stays in regions of that behaviour until the subgoal is
  entered. Behaviours that change several sensors use ``'contact'`` OQBs.
- ``'contact'``: per region, and the region must meet the subgoal (a chain of regions becomes a
  chain of plan steps; sound, but plans grow with the number of regions crossed).
- ``'paper'``: per region, literally as written.

A model learned on the way can also believe in a wall that is not there: PLS extends a region
to the next split, to infinity at the edge of its data, so data under one obstacle may block an
action across all of space, and no task that avoids the place ever corrects it. When the model
has no plan, ``plan(..., optimistic=True)`` plans on ``optimistic_model``: each learned exception
to an action's nominal behaviour is trusted only within a margin of its data (``data_box``), and
the nominal behaviour, the paper's "liberal" default, holds in the space no datum speaks for.
Executing such a plan under the monitors tests the belief; a step the world blocks is learned
from like any other.

The plan search regresses from the goal: a subgoal region (initially the goal), the OQBs of the
subgoal for every action, and a stop when the start lies in an OQB. Breadth-first order makes the
plan with the fewest steps win (``cost='steps'``, the paper); ``'expected_steps'`` is the
quantitative extension the paper's closing section asks for. For two sensors and swept OQBs
(what /ginko/plan runs) the breadth-first regression has a compiled twin,
``ginko_planner/src/oqb_native.c``, that builds the same subgoals in the same order about 15x
faster; ``COMPILED_SEARCH`` says whether it is built, and without it this module's search runs.

>>> from ginko_learner.regions import CharacteristicRegion
>>> left = CharacteristicRegion('move_left', 0, Box((2.0, 0.0), (6.0, 4.0)), (-1, 0))
>>> backproject(Box((0.0, 1.0), (3.0, 2.0)), left)
Box(lower=(2.0, 1.0), upper=(6.0, 2.0))
>>> p = plan({'move_left': [left]}, (5.0, 1.5), Box((0.0, 1.0), (3.0, 2.0)))
>>> [(s.action, s.oqb) for s in p.steps]
[('move_left', Box(lower=(0.0, 1.0), upper=(inf, 2.0)))]
"""
from __future__ import annotations

import dataclasses
import math
import operator
import warnings
from dataclasses import dataclass
from typing import Literal, Mapping, Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidBoxError, InvalidParameterError
from ginko_learner.regions import Behaviour, CharacteristicRegion, Model
from ginko_planner.errors import (
    EmptyModelError, InvalidGoalError, InvalidModelError, InvalidStartError, NoPlanError)

try:  # the compiled regression (src/oqb_native.c), built by setup.py where a C compiler is
    from ginko_planner import _oqb_native
except ImportError:  # pragma: no cover - built without one: the same search in Python
    _oqb_native = None
COMPILED_SEARCH: bool = _oqb_native is not None
"""Whether the compiled twin of the breadth-first search is built (``_native_search``): plans
are the same either way, about 15 times faster with it (bench/plan_latency.py)."""

Cost = Literal['steps', 'expected_steps']
COSTS: tuple[str, ...] = ('steps', 'expected_steps')
OqbMode = Literal['sweep', 'contact', 'paper']
OQB_MODES: tuple[str, ...] = ('sweep', 'contact', 'paper')

DEFAULT_MAX_DEPTH = 24
DEFAULT_MAX_NODES = 20_000
ROBUST_CLEARANCE_STEPS = 3
"""``plan(clearance=None)``: clearance in action steps. Measured in the default world after three
learning trips: with 0 the plan from (1, 1) is valid in the pymunk world for 31 of 48 seeds, with
one step 41, with three 45 (more gains nothing); learned boundaries lie up to a few steps off."""
OPTIMISM: tuple[int, ...] = (8, 4, 2, 1)
"""Trust margins of the optimistic readings ``plan`` tries, in multiples of ``margin``: the
widest (least optimistic) first."""

_EPS = 1e-9
_CHUNK = 1 << 21  # most (subgoal, region, bound) triples compared at once
_DIVE = 8  # most subgoals of equal promise expanded together in the A* search
_GOAL_TREES = 64  # regressions from recent goals kept per PlanningModel
_SWEEP_MEMO = 200_000  # swept OQBs remembered per PlanningModel (pure, so safe to reuse)
_PAIRWISE_MOST = 4096  # most new subgoals of a level compared pairwise (``undominated``)


@dataclass(frozen=True)
class PlanStep:
    """One monitored action: execute ``action`` while in ``oqb`` until ``next_region`` is entered.

    Attributes:
        action: the action to execute.
        oqb: the Orthogonal-Qualitative Backprojection of ``next_region`` the action runs in.
        expected_behaviour: behaviour of the characteristic region(s) the OQB came from.
        next_region: the region to reach next: the next step's OQB, or the goal.
        region_id: the characteristic region the OQB was taken from (for a swept OQB, which may
            span several regions of the behaviour, the first of them that meets the OQB).
        expected_steps: action steps the regions' mean change per step needs to reach
            ``next_region`` from where the robot is expected to enter the OQB (0 when unknown).
    """

    action: str
    oqb: Box
    expected_behaviour: Behaviour
    next_region: Box
    region_id: int
    expected_steps: float = 0.0


@dataclass(frozen=True)
class Plan:
    """A chain of monitored actions from ``start`` into ``goal``; empty when start is in goal.

    Attributes:
        steps: the monitored actions in execution order.
        nodes_expanded: subgoal regions the search expanded (a measure of its effort).
        reason: a one-line account of how the plan came about.
        cost: the cost the search minimised, ``'steps'`` or ``'expected_steps'``.
        oqb: the reading of OQBs the plan was made with (``'sweep'``, ``'contact'``,
            ``'paper'``); ``validate_plan`` checks the plan against the same reading.
        start: the configuration planned from.
        goal: the goal region.
        optimistic: whether the plan was made on the optimistic reading of the model
            (``optimistic_model`` with ``margin``) because the model itself had none; validate
            it against that reading.
        margin: the trust margin of that optimistic reading (0 when not optimistic).
        clearance: the clearance of its swept OQBs from obstructions (``PlanningModel``).
    """

    steps: tuple[PlanStep, ...]
    nodes_expanded: int
    reason: str
    cost: str
    oqb: str
    start: tuple[float, ...]
    goal: Box
    optimistic: bool = False
    margin: float = 0.0
    clearance: float = 0.0

    def __len__(self) -> int:
        return len(self.steps)

    @property
    def expected_steps(self) -> float:
        """Sum of the steps' expected action steps (0 when the model has no change means)."""
        return float(sum(s.expected_steps for s in self.steps))

    @property
    def actions(self) -> tuple[str, ...]:
        """The actions of the steps, in order."""
        return tuple(s.action for s in self.steps)

    def with_patch(self, index: int, patch: Plan) -> Plan:
        """This plan with step ``index`` replaced by a patch plan ending in its next region.

        The reactive monitor's splice: the patch steps, then the rest of the original sequence.

        Raises:
            InvalidParameterError: ``index`` outside the plan, or a patch ending elsewhere.
        """
        if not 0 <= index < len(self.steps):
            raise InvalidParameterError(
                f'patch index {index} is outside the plan of {len(self.steps)} steps')
        if patch.steps and patch.steps[-1].next_region != self.steps[index].next_region:
            raise InvalidParameterError(
                'a patch plan must end in the next region of the step it replaces')
        return Plan(
            steps=patch.steps + self.steps[index + 1:],
            nodes_expanded=patch.nodes_expanded,
            reason=f'patched at step {index}: {patch.reason}',
            cost=self.cost, oqb=self.oqb, start=patch.start, goal=self.goal,
            optimistic=self.optimistic or patch.optimistic,
            margin=patch.margin if patch.optimistic else self.margin,
            clearance=self.clearance)


def goal_box(lower: Sequence[float], upper: Sequence[float]) -> Box:
    """A goal region from two bound sequences, raising InvalidGoalError on bad bounds.

    Raises:
        InvalidGoalError: NaN bounds, lower > upper, different lengths or no dimensions.
    """
    try:
        return Box(tuple(float(v) for v in lower), tuple(float(v) for v in upper))
    except (InvalidBoxError, TypeError, ValueError) as err:
        raise InvalidGoalError(f'invalid goal region: {err}') from err


def backproject(goal: Box, region: CharacteristicRegion, *, contact: bool = False) -> Box | None:
    """The OQB of ``goal`` with respect to ``region`` (the paper's definition), or None.

    Per sensor the goal is extended against the behaviour: +1 -> (-inf, goal.upper],
    -1 -> [goal.lower, +inf), 0 -> [goal.lower, goal.upper]; the OQB is the region's box
    intersected with that extension. An all-zero behaviour makes no progress: no OQB.

    Args:
        goal: the (sub)goal region.
        region: a characteristic region of some action.
        contact: also require the region to meet the goal (closed boxes; touching counts), so
            that travel from the OQB stays inside the region until the goal is entered.

    Returns:
        The OQB box, or None when the behaviour is all zero, the intersection is empty, or
        (with ``contact``) the region does not meet the goal.
    """
    box = region.box
    if len(region.behaviour) != box.dim or goal.dim != box.dim:
        raise DimensionMismatchError(
            f'region {region.action}#{region.id} has a {box.dim}-D box and a '
            f'{len(region.behaviour)}-sensor behaviour; the goal has {goal.dim} dimensions')
    if not any(region.behaviour):
        return None
    if contact and goal.intersect(box) is None:
        return None
    lower = []
    upper = []
    for b, rlo, rhi, glo, ghi in zip(region.behaviour, box.lower, box.upper,
                                      goal.lower, goal.upper):
        lower.append(max(rlo, glo) if b <= 0 else rlo)
        upper.append(min(rhi, ghi) if b >= 0 else rhi)
    if any(lo > hi for lo, hi in zip(lower, upper)):
        return None
    return Box(tuple(lower), tuple(upper))


def _overlaps(a_lo: float, a_hi: float, b_lo: float, b_hi: float) -> bool:
    """Whether [a_lo, a_hi] meets the interior of [b_lo, b_hi] (or the point b_lo == b_hi).

    Interiors, because the regions of a partition share their faces: a robot moving along the
    face of a blocked region is not blocked by it.
    """
    if b_lo == b_hi:
        return a_lo < b_lo < a_hi
    return a_lo < b_hi and a_hi > b_lo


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

    The behaviour must change one sensor. The goal's extension against the motion is cut at the
    nearest region of the same action with another behaviour (its interior) whose cross-section
    meets it, and split where such a region covers only part of the cross-section; the parts
    swept on past it keep ``clearance`` from its sides. The action's regions are taken to cover
    the whole space (PLS leaves do); space they leave uncovered does not obstruct. Pieces lying
    inside the goal are left out (they make no progress).
    """
    axis_sign = _single_axis(behaviour)
    if axis_sign is None:
        raise InvalidParameterError(
            f'a swept OQB needs a behaviour that changes one sensor, got {behaviour}')
    regions = model.get(action)
    if regions is None:
        raise InvalidParameterError(f'unknown action {action!r}; the model has {sorted(model)}')
    axis, sign = axis_sign
    obstructions = _sort_obstructions([(r.box.lower, r.box.upper) for r in regions
                                       if tuple(r.behaviour) != tuple(behaviour)], axis, sign)
    return [Box(lo, hi) for lo, hi in
            _sweep_pieces(goal.lower, goal.upper, axis, sign,
                          _sweep_records(obstructions, axis, sign), clearance)]


def nominal_behaviours(model: Model) -> dict[str, Behaviour]:
    """Each action's nominal behaviour, read off a learned model when no initial model is at hand.

    The nominal behaviour is that of the action's initial-model region (``RegionMemory.nominal``
    gives it; pass that where it is at hand). A model alone does not say which it was; this takes
    the behaviour whose regions hold the most data of the action among the behaviours that change
    some sensor (an action is designed to do something; the robot spends most steps where it
    does). Counting every behaviour would not do: a robot that follows obstacle faces, trying
    the blocked action at every step, gathers more "no change" data than free motion (measured
    in the default world after three trips). An action with no moving data gets its behaviour
    with the most data; ties, and an action without data, go to the first such region in the
    model's order, which for the initial model is its only region.
    """
    out: dict[str, Behaviour] = {}
    for action in model:
        regions = model[action]
        if not regions:
            continue
        moving: dict[Behaviour, int] = {}
        still: dict[Behaviour, int] = {}
        for r in regions:
            b = tuple(int(v) for v in r.behaviour)
            table = moving if any(b) else still
            table[b] = table.get(b, 0) + int(r.data_count)
        if any(moving.values()):
            support = moving
        elif any(still.values()):
            support = still
        else:
            support = {tuple(int(v) for v in regions[0].behaviour): 0}
        out[action] = max(support, key=lambda b: support[b])  # ties: the first seen
    return out


def step_length(model: Model, nominal: Mapping[str, Behaviour]) -> float:
    """About one action step: the largest mean change per step of a nominal behaviour.

    The data-weighted mean ``|change_mean|`` along the sensors each action's nominal behaviour
    changes, maximum over actions; 0 when no nominal region has data. The default trust margin
    of ``optimistic_model``: a datum says little about configurations more than a step away.
    """
    best = 0.0
    for action, regions in model.items():
        b = nominal.get(action)
        if b is None:
            continue
        total = weight = 0.0
        for r in regions:
            if tuple(r.behaviour) != tuple(b) or not r.data_count or \
                    len(r.change_mean) != len(b):
                continue
            speed = max((abs(m) for m, v in zip(r.change_mean, b) if v), default=0.0)
            if math.isfinite(speed):
                total += speed * r.data_count
                weight += r.data_count
        if weight:
            best = max(best, total / weight)
    return best


def _box_minus(outer: Box, inner: Box) -> list[Box]:
    """``outer`` minus ``inner`` (which lies in it) as boxes meeting only on faces.

    Slabs peeled off one sensor at a time: below and above ``inner`` along sensor 0 over all of
    ``outer``, then along sensor 1 within ``inner``'s range of sensor 0, and so on; at most two
    boxes per sensor, each sharing a face with ``inner`` or an earlier slab.
    """
    lo, hi = list(outer.lower), list(outer.upper)
    out = []
    for i in range(outer.dim):
        if inner.lower[i] > lo[i]:
            top = hi.copy()
            top[i] = inner.lower[i]
            out.append(Box(tuple(lo), tuple(top)))
            lo[i] = inner.lower[i]
        if inner.upper[i] < hi[i]:
            bottom = lo.copy()
            bottom[i] = inner.upper[i]
            out.append(Box(tuple(bottom), tuple(hi)))
            hi[i] = inner.upper[i]
    return out


def data_extent(model: Model) -> Box | None:
    """The bounding box of every region's ``data_box``: the part of space the robot has seen.

    It stands in for the sensor extremes the robot knows (paper, section 5: "the outermost
    rectangle"); None when no region has a data_box.
    """
    lower: list[float] | None = None
    upper: list[float] | None = None
    for regions in model.values():
        for r in regions:
            box = r.data_box
            if box is None:
                continue
            if lower is None or upper is None:
                lower, upper = list(box.lower), list(box.upper)
                continue
            lower = [min(u, v) for u, v in zip(lower, box.lower)]
            upper = [max(u, v) for u, v in zip(upper, box.upper)]
    if lower is None or upper is None:
        return None
    return Box(tuple(lower), tuple(upper))


def optimistic_model(model: Model, nominal: Mapping[str, Behaviour], margin: float, *,
                     extent: Box | None = None) -> dict[str, list[CharacteristicRegion]]:
    """The model read optimistically: a learned exception holds only near its own data.

    PLS generalises every region to the whole box up to the next split, to infinity at the edge
    of the data (paper, section 5). For a region whose behaviour is the action's nominal one
    that is the designer's default anyway; for an exception (an obstacle: "no change in forward
    position") it is a guess, and a wrong guess is never corrected when no task goes there to
    test it: data under one obstacle can leave a wall across all of space. This reading is the
    paper's liberal default ("all unknown configurations are positive") applied to space the
    robot has not explored: a region whose behaviour differs from its action's ``nominal`` one
    is trusted within its ``data_box`` grown by ``margin`` on every side (clipped to its box);
    the rest of its box that lies in ``extent`` gets the nominal behaviour, and what lies
    beyond ``extent`` keeps the region's behaviour (there is no evidence against it either, and
    no way of testing a passage beyond the sensor extremes ever seen: the room's walls). A
    region without a data_box is trusted nowhere. Regions with the nominal behaviour, and
    actions missing from ``nominal``, stay as they are. The pieces meet only on faces, so each
    action's regions partition the space exactly as before.

    The trusted part keeps the region's id and statistics; the other pieces get new ids above
    every id of the model (unique over all actions, in a fixed order) and no data; nominal
    pieces get the data-weighted mean change of the action's nominal regions, so expected step
    counts still work.

    Args:
        model: each action's characteristic regions (with ``data_box``, as RegionMemory gives).
        nominal: each action's nominal behaviour (``RegionMemory.nominal`` or
            ``nominal_behaviours``).
        margin: how far beyond its data an exception is trusted; about one action step
            (``step_length``), so that a face seen at one point also blocks next to it.
        extent: where optimism applies; None: ``data_extent(model)`` (everywhere when no region
            has a data_box).

    Raises:
        InvalidParameterError: a negative or non-finite margin, or a nominal behaviour of the
            wrong length.
    """
    margin = float(margin)
    if not math.isfinite(margin) or margin < 0.0:
        raise InvalidParameterError(f'margin must be a finite number >= 0, got {margin!r}')
    if extent is None:
        extent = data_extent(model)
    next_id = 1 + max((int(r.id) for regions in model.values() for r in regions), default=-1)
    out: dict[str, list[CharacteristicRegion]] = {}
    for action in sorted(model):
        regions = list(model[action])
        b = nominal.get(action)
        if b is None:
            out[action] = regions
            continue
        b = tuple(int(v) for v in b)
        if regions and len(b) != regions[0].box.dim:
            raise InvalidParameterError(
                f'nominal behaviour {b} of {action!r} has {len(b)} entries for a '
                f'{regions[0].box.dim}-D model')
        weights = [(r.change_mean, r.data_count) for r in regions
                   if tuple(r.behaviour) == b and r.data_count and len(r.change_mean) == len(b)]
        total = sum(w for _, w in weights)
        mean = tuple(sum(m[i] * w for m, w in weights) / total for i in range(len(b))) \
            if total else ()
        kept: list[CharacteristicRegion] = []
        for r in regions:
            if tuple(r.behaviour) == b:
                kept.append(r)
                continue
            trusted = None
            if r.data_box is not None:
                grown = Box(tuple(v - margin for v in r.data_box.lower),
                            tuple(v + margin for v in r.data_box.upper))
                trusted = grown.intersect(r.box)
            if trusted is None:
                rest = [r.box]
            else:
                kept.append(dataclasses.replace(r, box=trusted))
                rest = _box_minus(r.box, trusted)
            for piece in rest:
                unknown = piece if extent is None else piece.intersect(extent)
                if unknown is not None and unknown.is_degenerate() and \
                        not piece.is_degenerate():
                    unknown = None  # touches the extent only on a face
                if unknown is None:
                    beyond = [piece]
                else:
                    kept.append(CharacteristicRegion(action, next_id, unknown, b,
                                                     change_mean=mean))
                    next_id += 1
                    beyond = _box_minus(piece, unknown)
                for box in beyond:
                    kept.append(CharacteristicRegion(action, next_id, box, r.behaviour,
                                                     change_mean=r.change_mean))
                    next_id += 1
        out[action] = kept
    return out


@dataclass(frozen=True)
class _BehaviourClass:
    """The regions of one action that share one single-sensor behaviour (swept together)."""

    action: str
    behaviour: Behaviour
    axis: int
    sign: int
    rows: np.ndarray
    records: tuple[_Record, ...]  # its obstructions, nearest first (``_sweep_records``)


class PlanningModel:
    """A model's regions as numpy arrays, built once per model version.

    A box is held as its signed bounds ``(lower, -upper)``: then containment, intersection and
    the contact test are each one comparison or one maximum, and the search computes the OQBs of
    all subgoals of a depth for all regions in a handful of array operations. Rows are ordered by
    action name, then by the model's region order; behaviour classes follow the rows as extra
    references, so the search is deterministic.

    ``clearance`` is how far a swept OQB that passes an obstruction keeps from its sides. A
    learned boundary is only as exact as the data beside it (a step apart), and the robot enters
    the next region at the first step inside it, so a plan that skims a boundary fails where the
    boundary is a step off: at the rounded corner of an obstacle, a move that "increases x" by
    a hair and then blocks is learned as free, and where PLS finds no significant split a
    boundary may lie a few steps off. With a clearance of a few steps (``step_length``,
    ``ROBUST_CLEARANCE_STEPS``) the robot passes obstructions with steps to spare. 0 is the
    paper's OQB.
    """

    def __init__(self, model: Model, *, clearance: float = 0.0) -> None:
        clearance = float(clearance)
        if not math.isfinite(clearance) or clearance < 0.0:
            raise InvalidParameterError(
                f'clearance must be a finite number >= 0, got {clearance!r}')
        self.clearance = clearance
        if not model:
            raise EmptyModelError('the model has no actions; expected at least one action with '
                                  'characteristic regions')
        regions: list[CharacteristicRegion] = []
        for action in sorted(model):
            regions.extend(model[action])
        if not regions:
            raise EmptyModelError(
                f'the model has no characteristic regions for its actions {sorted(model)}')
        dim = regions[0].box.dim
        for r in regions:
            if r.box.dim != dim or len(r.behaviour) != dim:
                raise DimensionMismatchError(
                    f'region {r.action}#{r.id} has a {r.box.dim}-D box and a '
                    f'{len(r.behaviour)}-sensor behaviour; the model is {dim}-D')
            if any(b not in (-1, 0, 1) for b in r.behaviour):
                raise InvalidModelError(
                    f'region {r.action}#{r.id} has behaviour {r.behaviour}; '
                    'expected signs -1, 0 or +1')
        self.model = model
        self.dim = dim
        self.actions: tuple[str, ...] = tuple(sorted(model))
        self.regions: tuple[CharacteristicRegion, ...] = tuple(regions)
        self.lower = np.array([r.box.lower for r in regions], dtype=float)
        self.upper = np.array([r.box.upper for r in regions], dtype=float)
        self.behaviour = np.array([r.behaviour for r in regions], dtype=np.int8)
        self.mean = np.array(
            [r.change_mean if len(r.change_mean) == dim else (math.nan,) * dim
             for r in regions], dtype=float)
        # Signed bounds (lower, -upper). The extension of a subgoal against a behaviour keeps
        # the subgoal's lower bound where the sensor does not increase and its upper bound where
        # it does not decrease; elsewhere a -inf penalty drops the subgoal's bound.
        self.bounds = np.concatenate([self.lower, -self.upper], axis=1)
        keep = np.concatenate([self.behaviour <= 0, self.behaviour >= 0], axis=1)
        self.penalty = np.where(keep, 0.0, -np.inf)
        self.moving = np.any(self.behaviour != 0, axis=1)
        self.diagonal = np.count_nonzero(self.behaviour, axis=1) > 1
        self.classes = self._classes()
        # per class, its regions and their signed bounds, in row order (ref_regions)
        self._class_members = tuple(
            ([self.regions[i] for i in c.rows.tolist()], np.ascontiguousarray(self.bounds[c.rows]))
            for c in self.classes)
        # per reference (rows, then classes): behaviour and mean change per step
        self.ref_behaviour = np.concatenate(
            [self.behaviour] + [np.array([c.behaviour], dtype=np.int8) for c in self.classes])
        self.ref_behaviours: list[Behaviour] = [
            tuple(row) for row in self.ref_behaviour.tolist()]
        self.ref_mean = np.concatenate(
            [self.mean] + [self._class_mean(c)[None] for c in self.classes])
        # |mean change per step| along the sensors a reference changes; 0 where unknown
        step = np.abs(self.ref_mean)
        self._ref_step = np.where((self.ref_behaviour != 0) & np.isfinite(step), step, 0.0)
        finite = np.where(np.isfinite(self.bounds), self.bounds, np.nan)
        both = np.concatenate([finite[:, :dim], -finite[:, dim:]])
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)  # all-NaN columns: no finite bound
            self.extent_lower = np.nanmin(both, axis=0)
            self.extent_upper = np.nanmax(both, axis=0)
        self._per_region: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._sweeps: dict[tuple[float, ...], tuple[list[int], list[list[float]]]] = {}
        self._trees: dict[tuple[tuple[float, ...], tuple[float, ...], str], _GoalTree] = {}
        self._optimistic: dict[tuple[object, ...], PlanningModel] = {}
        self._siblings: dict[float, PlanningModel] = {clearance: self}  # shared by siblings
        self._native: tuple[np.ndarray, ...] | None = None

    def with_clearance(self, clearance: float) -> PlanningModel:
        """This model with another clearance (built once and kept; itself if the same)."""
        clearance = float(clearance)
        found = self._siblings.get(clearance)
        if found is None:
            if len(self._siblings) >= 4:
                self._siblings.clear()
                self._siblings[self.clearance] = self
            found = PlanningModel(self.model, clearance=clearance)
            found._siblings = self._siblings
            self._siblings[clearance] = found
        return found

    def optimistic(self, nominal: Mapping[str, Behaviour] | None = None,
                   margin: float | None = None) -> PlanningModel:
        """The optimistic reading of this model (``optimistic_model``), built once and kept.

        Args:
            nominal: each action's nominal behaviour; None: ``nominal_behaviours(model)``.
            margin: trust radius around a region's data; None: ``step_length``.
        """
        if nominal is None:
            nominal = nominal_behaviours(self.model)
        if margin is None:
            margin = step_length(self.model, nominal)
        return self._optimistic_reading(_nominal_key(nominal), nominal, float(margin))

    def _optimistic_reading(self, nominal_key: tuple[object, ...],
                            nominal: Mapping[str, Behaviour], margin: float) -> PlanningModel:
        """``optimistic`` with the key of ``nominal`` made once for several margins."""
        key = (nominal_key, margin)
        found = self._optimistic.get(key)
        if found is None:
            if len(self._optimistic) >= 16:
                self._optimistic.clear()
            found = self._optimistic[key] = PlanningModel(
                optimistic_model(self.model, nominal, margin), clearance=self.clearance)
        return found

    def __len__(self) -> int:
        return len(self.regions)

    def _classes(self) -> tuple[_BehaviourClass, ...]:
        out = []
        for action in self.actions:
            rows = [i for i, r in enumerate(self.regions) if r.action == action]
            seen: list[Behaviour] = []
            for i in rows:
                b = tuple(int(v) for v in self.regions[i].behaviour)
                if b not in seen and _single_axis(b) is not None:
                    seen.append(b)
            for b in seen:
                axis, sign = _single_axis(b)  # type: ignore[misc]
                members = np.array([i for i in rows if tuple(self.regions[i].behaviour) == b])
                obstructions = _sort_obstructions(
                    [(self.regions[i].box.lower, self.regions[i].box.upper)
                     for i in rows if tuple(self.regions[i].behaviour) != b], axis, sign)
                out.append(_BehaviourClass(action, b, axis, sign, members,
                                           _sweep_records(obstructions, axis, sign)))
        return tuple(out)

    def _class_mean(self, cls: _BehaviourClass) -> np.ndarray:
        """Data-weighted mean change per step over the class's regions with a known mean."""
        means = self.mean[cls.rows]
        known = np.all(np.isfinite(means), axis=1)
        if not np.any(known):
            return np.full(self.dim, np.nan)
        weights = np.array([self.regions[i].data_count + 1.0 for i in cls.rows])[known]
        return np.average(means[known], axis=0, weights=weights)

    def ref_region(self, ref: int, oqb: Box) -> CharacteristicRegion:
        """The region a reference stands for: the row's, or a class's first meeting the OQB."""
        return self.ref_regions([ref], _signed(oqb)[None])[0]

    def ref_regions(self, refs: Sequence[int], oqbs: np.ndarray) -> list[CharacteristicRegion]:
        """``ref_region`` of several references and their OQBs (signed bounds, one row each)."""
        base = len(self.regions)
        dim = self.dim
        out = []
        for ref, oqb in zip(refs, oqbs.tolist()):
            if ref < base:
                out.append(self.regions[ref])
                continue
            # a region meets the OQB (closed boxes: touching counts) when its signed bounds
            # lie at or below the OQB's reach; the first such, or the class's first region
            reach = [-v for v in oqb[dim:]] + [-v for v in oqb[:dim]]
            regions, signed = self._class_members[ref - base]
            if _oqb_native is not None:
                first = _oqb_native.first_below(signed, np.array(reach))
            else:
                first = next((i for i, row in enumerate(signed.tolist())
                              if all(map(operator.le, row, reach))), -1)
            out.append(regions[max(first, 0)])
        return out

    def too_narrow(self, subgoals: np.ndarray, refs: np.ndarray) -> np.ndarray:
        """Which subgoals are narrower, along a sensor the reference changes, than its mean step.

        A robot that moves by about ``|change_mean|`` per step would jump over such a subgoal
        and leave its OQB without entering it, so that patch plans oscillate around it (a thin
        region is usually an artefact of learning, not a real corridor). Unknown means never
        count as too wide a step.
        """
        dim = self.dim
        width = -subgoals[:, dim:] - subgoals[:, :dim]
        return (width < self._ref_step[refs]).any(axis=1)

    def native_layout(self) -> tuple[np.ndarray, ...]:
        """The arrays ``_oqb_native.search_goal_tree`` reads for swept OQBs, built once.

        Region rows backprojected one by one (bounds, penalty, reference), the behaviour
        classes (axis, sign, reference, first record, records), their records' first four
        fields as four columns, and every reference's mean step (``too_narrow``).
        """
        if self._native is None:
            rows, bounds, penalty = self._region_rows('sweep')
            base = len(self.regions)
            meta, records = [], []
            for c, cls in enumerate(self.classes):
                meta.append((cls.axis, cls.sign, base + c, len(records), len(cls.records)))
                records.extend(r[:4] for r in cls.records)
            self._native = (
                np.ascontiguousarray(bounds, dtype=np.float64),
                np.ascontiguousarray(penalty, dtype=np.float64),
                np.ascontiguousarray(rows, dtype=np.int64),
                np.array(meta, dtype=np.int64).reshape(-1, 5),
                np.ascontiguousarray(np.array(records, dtype=np.float64).reshape(-1, 4).T),
                np.ascontiguousarray(self._ref_step, dtype=np.float64))
        return self._native

    def _region_rows(self, mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows backprojected one region at a time in ``mode``, with their bounds and penalty."""
        if mode not in self._per_region:
            rows = np.flatnonzero(self.diagonal if mode == 'sweep' else self.moving)
            self._per_region[mode] = (rows, self.bounds[rows], self.penalty[rows])
        return self._per_region[mode]

    def backproject_many(self, subgoals: np.ndarray, *, mode: str = 'sweep'
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """OQBs of several subgoals (signed bounds, one row each) in one reading of OQBs.

        Returns:
            (subgoal index, reference, OQB signed bounds) of every OQB, ordered by subgoal,
            then reference (region rows, then behaviour classes). A reference below
            ``len(self)`` is a region row; above, a behaviour class.
        """
        dim = self.dim
        rows, bounds, penalty = self._region_rows(mode)
        parts_si, parts_ref, parts_oqb = [], [], []
        if rows.size:
            if mode == 'paper':
                oqb = np.maximum(bounds[None], subgoals[:, None] + penalty[None])
                ok = (oqb[..., :dim] + oqb[..., dim:] <= 0.0).all(axis=2)
                si, mi = ok.nonzero()
                oqb = oqb[si, mi]
            else:  # region meets subgoal: r.lower <= s.upper and -r.upper <= -s.lower
                reach = -np.concatenate([subgoals[:, dim:], subgoals[:, :dim]], axis=1)
                ok = _le_all(bounds[None], reach[:, None])
                si, mi = ok.nonzero()
                oqb = np.maximum(bounds[mi], subgoals[si] + penalty[mi])
            parts_si.append(si)
            parts_ref.append(rows[mi])
            parts_oqb.append(oqb)
        if mode == 'sweep' and self.classes:
            si_list, ref_list, oqb_list = [], [], []
            base = len(self.regions)
            memo = self._sweeps
            if len(memo) > _SWEEP_MEMO:
                memo.clear()
            for k, signed in enumerate(subgoals.tolist()):
                key = tuple(signed)
                found = memo.get(key)
                if found is None:
                    refs: list[int] = []
                    pieces: list[list[float]] = []
                    if dim == 2:
                        for c, cls in enumerate(self.classes):
                            swept = _sweep_signed_2d(signed, cls.axis, cls.sign, cls.records,
                                                     self.clearance)
                            refs.extend([base + c] * len(swept))
                            pieces.extend(swept)
                    else:
                        lo, hi = signed[:dim], [-v for v in signed[dim:]]
                        for c, cls in enumerate(self.classes):
                            for p_lo, p_hi in _sweep_pieces(lo, hi, cls.axis, cls.sign,
                                                            cls.records, self.clearance):
                                refs.append(base + c)
                                pieces.append(list(p_lo) + [-v for v in p_hi])
                    found = memo[key] = (refs, pieces)
                si_list.extend([k] * len(found[0]))
                ref_list.extend(found[0])
                oqb_list.extend(found[1])
            if si_list:
                parts_si.append(np.array(si_list, dtype=np.int64))
                parts_ref.append(np.array(ref_list, dtype=np.int64))
                parts_oqb.append(np.array(oqb_list, dtype=float))
        if not parts_si:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, np.zeros((0, 2 * dim))
        si = np.concatenate(parts_si)
        ref = np.concatenate(parts_ref)
        oqb = np.concatenate(parts_oqb)
        if len(parts_si) > 1:
            order = np.lexsort((ref, si))
            si, ref, oqb = si[order], ref[order], oqb[order]
        return si, ref, oqb


def _nominal_key(nominal: Mapping[str, Behaviour]) -> tuple[object, ...]:
    return tuple(sorted((a, tuple(b)) for a, b in nominal.items()))


def _as_planning_model(model: Model | PlanningModel) -> PlanningModel:
    return model if isinstance(model, PlanningModel) else PlanningModel(model)


def _check_start(start: Sequence[float], dim: int) -> np.ndarray:
    try:
        s = np.asarray(start, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidStartError(f'start configuration is not a sequence of numbers: {err}') \
            from err
    if s.size != dim:
        raise DimensionMismatchError(
            f'start configuration has {s.size} values but the model has {dim} sensors')
    if not all(map(math.isfinite, s.tolist())):
        raise InvalidStartError(f'start configuration {tuple(s.tolist())} has NaN or infinite '
                                'values; expected finite sensor readings')
    return s


def _check_goal(goal: Box, dim: int) -> None:
    if not isinstance(goal, Box):
        raise InvalidGoalError(f'goal must be a Box, got {type(goal).__name__}; '
                               'use goal_box(lower, upper)')
    if goal.dim != dim:
        raise DimensionMismatchError(
            f'goal region has {goal.dim} dimensions but the model has {dim} sensors')


def _validate_parameters(max_depth: int, max_nodes: int, cost: str, oqb: str) -> None:
    if cost not in COSTS:
        raise InvalidParameterError(f'cost must be one of {COSTS}, got {cost!r}')
    if oqb not in OQB_MODES:
        raise InvalidParameterError(f'oqb must be one of {OQB_MODES}, got {oqb!r}')
    if isinstance(max_depth, bool) or not isinstance(max_depth, (int, np.integer)) \
            or max_depth < 1:
        raise InvalidParameterError(f'max_depth must be a positive integer, got {max_depth!r}')
    if isinstance(max_nodes, bool) or not isinstance(max_nodes, (int, np.integer)) \
            or max_nodes < 1:
        raise InvalidParameterError(f'max_nodes must be a positive integer, got {max_nodes!r}')


def _steps_to_reach(points: np.ndarray, behaviour: np.ndarray, mean: np.ndarray,
                    nxt_lower: np.ndarray, nxt_upper: np.ndarray) -> np.ndarray:
    """Expected action steps from each point (row) into its next region; NaN when unknown.

    Each changing sensor must cover its gap to the next region's near face at the mean change per
    step; the sensors change together, so the slowest sets the count. Unknown: no mean, or a
    mean of zero or of the wrong sign.
    """
    inc = behaviour > 0
    dec = behaviour < 0
    moving = inc | dec
    gap = np.where(inc, np.maximum(nxt_lower - points, 0.0),
                   np.where(dec, np.maximum(points - nxt_upper, 0.0), 0.0))
    speed = np.where(inc, mean, -mean)
    with np.errstate(invalid='ignore', divide='ignore'):
        usable = np.all(~moving | (speed > 0.0), axis=1)  # NaN compares False
        steps = np.where(moving, gap / np.where(moving & (speed > 0.0), speed, 1.0), 0.0)
    return np.where(usable, np.max(steps, axis=1, initial=0.0), np.nan)


def _step_cost(est: np.ndarray) -> np.ndarray:
    """Cost of plan steps in expected action steps: at least one, one when unknown."""
    return np.where(np.isnan(est), 1.0, np.maximum(est, 1.0))


class _Subgoals:
    """Growing arrays of the subgoal regions generated so far (signed bounds): a search tree."""

    @classmethod
    def of(cls, bounds: np.ndarray, parent: np.ndarray, ref: np.ndarray,
           cost: np.ndarray) -> _Subgoals:
        """A tree from its arrays (the compiled search's); ``add`` copies them when it grows."""
        nodes = cls.__new__(cls)
        nodes.bounds, nodes.parent, nodes.ref, nodes.cost = bounds, parent, ref, cost
        nodes.n = len(parent)
        return nodes

    def __init__(self, goal: Box) -> None:
        self.bounds = np.empty((256, 2 * goal.dim))
        self.cost = np.empty(256)
        self.parent = np.empty(256, dtype=np.int64)
        self.ref = np.empty(256, dtype=np.int64)
        self.n = 0
        self.add(_signed(goal)[None], np.zeros(1), np.array([-1]), np.array([-1]))

    def add(self, bounds: np.ndarray, cost: np.ndarray, parent: np.ndarray,
            ref: np.ndarray) -> np.ndarray:
        """Append subgoals; returns their node ids."""
        k = len(cost)
        if self.n + k > len(self.cost):
            size = max(2 * len(self.cost), self.n + k)
            for name in ('bounds', 'cost', 'parent', 'ref'):
                old = getattr(self, name)
                new = np.empty((size,) + old.shape[1:], dtype=old.dtype)
                new[:self.n] = old[:self.n]
                setattr(self, name, new)
        ids = np.arange(self.n, self.n + k)
        self.bounds[self.n:self.n + k] = bounds
        self.cost[self.n:self.n + k] = cost
        self.parent[self.n:self.n + k] = parent
        self.ref[self.n:self.n + k] = ref
        self.n += k
        return ids

    def undominated(self, bounds: np.ndarray, cost: np.ndarray) -> np.ndarray:
        """Mask of candidate OQBs not lying inside a subgoal (old or new) that costs no more.

        Every OQB of a smaller subgoal is an OQB of a larger one (the extension, the contact test
        and the sweep are monotone in the subgoal), so a dominated candidate leads to no better
        plan. Among identical candidates of equal cost the first stays.
        """
        n = self.n
        old = self.bounds[:n]
        step = max(1, _CHUNK // (n * bounds.shape[1]))
        keep = np.ones(len(cost), dtype=bool)
        for start in range(0, len(cost), step):  # bound the memory of the comparisons
            part = slice(start, start + step)
            inside = _le_all(old[None], bounds[part, None])
            inside &= self.cost[None, :n] <= cost[part, None] + _EPS
            keep[part] = ~inside.any(axis=1)
        idx = keep.nonzero()[0]
        if 1 < idx.size <= _PAIRWISE_MOST:
            b = bounds[idx]
            c = cost[idx]
            ins = _le_all(b[None, :], b[:, None])  # [i, j]: i lies inside j
            order = np.arange(idx.size)
            earlier = order[None, :] < order[:, None]  # [i, j]: j comes before i
            dominates = ins & (c[None, :] <= c[:, None] + _EPS) & (
                ~ins.T | earlier | (c[None, :] < c[:, None] - _EPS))
            keep[idx[dominates.any(axis=1)]] = False
        elif idx.size > _PAIRWISE_MOST:  # rare: drop exact duplicates only, to bound memory
            _, first = np.unique(bounds[idx], axis=0, return_index=True)
            drop = np.ones(idx.size, dtype=bool)
            drop[first] = False
            keep[idx[drop]] = False
        return keep


def _le_all(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(a <= b).all(axis=-1)`` for broadcast rows, one column at a time.

    numpy reduces a short last axis slowly (55 us against 21 us for 20 x 60 pairs of 4-column
    rows here), and these comparisons are most of a plan search's levels.
    """
    out = a[..., 0] <= b[..., 0]
    for j in range(1, a.shape[-1]):
        out &= a[..., j] <= b[..., j]
    return out


def _signed(box: Box) -> np.ndarray:
    return np.array(box.lower + tuple(-v for v in box.upper))


def plan(model: Model | PlanningModel, start: Sequence[float], goal: Box, *,
         max_depth: int = DEFAULT_MAX_DEPTH, cost: Cost = 'steps',
         max_nodes: int = DEFAULT_MAX_NODES, oqb: OqbMode = 'sweep', optimistic: bool = False,
         nominal: Mapping[str, Behaviour] | None = None, margin: float | None = None,
         clearance: float | None = 0.0) -> Plan:
    """Search a chain of OQBs from ``start`` into ``goal`` (paper, section 3).

    The search regresses from the goal, many subgoals at once (numpy arrays over subgoals x
    regions). With ``cost='steps'`` it finds the plan with the fewest steps: breadth-first, as
    in the paper, for up to two sensors (the regression from a goal is kept per PlanningModel
    and reused for other starts, ``_GoalTree``; built by the compiled search where it is
    built, see ``COMPILED_SEARCH``); in A* order on a lower bound of the steps still
    needed for more (``_search_fewest_steps``). With ``'expected_steps'`` every step costs
    the action steps its regions' mean change per step needs to reach the next region (at least
    one; one when unknown), estimated from the middle of its OQB clipped to the model's finite
    extent, and for the first step from the start itself; the search goes on while a cheaper plan
    is possible and returns the cheapest found (label-correcting, bounded by the best plan so
    far). An OQB inside a subgoal generated at no higher cost is skipped: every OQB of it is an
    OQB of the larger subgoal too, so this loses no plan and breaks cycles. A subgoal other than
    the goal that is narrower, along the sensor an action changes, than the action's mean change
    per step is not aimed at with that action (``PlanningModel.too_narrow``). Ties go to the first
    subgoal, then the first action by name and region.

    Args:
        model: each action's characteristic regions, or a PlanningModel built from them (build
            one per model version when planning often: it holds the arrays).
        start: the configuration to plan from.
        goal: the goal region (see ``goal_box``).
        max_depth: most plan steps.
        cost: ``'steps'`` (fewest plan steps) or ``'expected_steps'`` (fewest action steps).
        max_nodes: most subgoals to expand before giving up.
        oqb: reading of OQBs, ``'sweep'``, ``'contact'`` or ``'paper'`` (module docstring).
        optimistic: when the model has no plan, plan on its optimistic reading
            (``optimistic_model``: learned exceptions trusted only near their data) and return
            that plan with ``Plan.optimistic`` set and the reason saying so. The least optimism
            that gives a plan is used: exceptions are trusted within 8, 4, 2 and then 1 times
            ``margin`` of their data, the first reading with a plan wins (so a far-reaching
            guess is made only when no nearer one does). False, the default, is the paper's
            planner on the model as learned.
        nominal: each action's nominal behaviour for the optimistic reading; None:
            ``nominal_behaviours(model)`` (the most-supported moving behaviour per action).
        margin: the smallest trust margin of the optimistic reading; None: ``step_length``.
        clearance: how far swept OQBs keep from the sides of obstructions they pass
            (``PlanningModel``); None: ``ROBUST_CLEARANCE_STEPS`` action steps
            (``step_length``), for a plan that must work as it stands (``/ginko/plan``). 0,
            the default, is the paper's OQB.

    Returns:
        The plan; empty when the start already lies in the goal.

    Raises:
        NoPlanError: no chain of OQBs within the limits reaches the start (``reason`` says why;
            with ``optimistic``, on neither reading).
        InvalidStartError, InvalidGoalError, DimensionMismatchError, EmptyModelError,
        InvalidModelError, InvalidParameterError: bad inputs.
    """
    _validate_parameters(max_depth, max_nodes, cost, oqb)
    pm = _as_planning_model(model)
    if clearance is None:
        if nominal is None:
            nominal = nominal_behaviours(pm.model)
        clearance = ROBUST_CLEARANCE_STEPS * step_length(pm.model, nominal)
    if isinstance(clearance, bool) or not isinstance(clearance, (int, float)) or \
            not math.isfinite(clearance) or clearance < 0:
        raise InvalidParameterError(f'clearance must be a finite number >= 0, got {clearance!r}')
    pm = pm.with_clearance(clearance)
    _check_goal(goal, pm.dim)
    s = _check_start(start, pm.dim)
    start_t = tuple(s.tolist())
    if goal.contains(start_t):
        return Plan((), 0, 'start already in the goal', cost, oqb, start_t, goal,
                    clearance=pm.clearance)
    try:
        return _plan_on(pm, s, start_t, goal, max_depth, cost, max_nodes, oqb)
    except NoPlanError as err:
        if not optimistic:
            raise
        first = err
    if nominal is None:
        nominal = nominal_behaviours(pm.model)
    if margin is None:
        margin = step_length(pm.model, nominal)
    expanded = first.nodes_expanded
    last: NoPlanError = first
    nominal_key = _nominal_key(nominal)
    for factor in OPTIMISM:
        trust = float(margin) * factor
        try:
            found = _plan_on(pm._optimistic_reading(nominal_key, nominal, trust), s, start_t,
                             goal, max_depth, cost, max_nodes, oqb)
        except NoPlanError as err:
            expanded += err.nodes_expanded
            last = err
            if not margin:
                break  # every factor gives the same reading
            continue
        return dataclasses.replace(
            found, optimistic=True, margin=trust, clearance=pm.clearance,
            nodes_expanded=expanded + found.nodes_expanded,
            reason=f'optimistic: {found.reason}, on the model with learned exceptions trusted '
                   f'only within {trust:g} of their data (the model itself has no plan: '
                   f'{first.reason})')
    raise NoPlanError(f'{first.reason}; on the optimistic reading of the model too: '
                      f'{last.reason}', nodes_expanded=expanded)


def _plan_on(pm: PlanningModel, s: np.ndarray, start_t: tuple[float, ...], goal: Box,
             max_depth: int, cost: str, max_nodes: int, oqb: str) -> Plan:
    """``plan`` on one PlanningModel from a start outside the goal, all inputs checked."""
    if cost == 'steps' and pm.dim <= 2:
        best, nodes, expanded, limited = _search_goal_tree(pm, s, goal, max_depth, max_nodes,
                                                           oqb)
    elif cost == 'steps':
        best, nodes, expanded, limited = _search_fewest_steps(pm, s, goal, max_depth, max_nodes,
                                                              oqb)
    else:
        best, nodes, expanded, limited = _search_expected_steps(pm, s, goal, max_depth,
                                                                max_nodes, oqb)
    if best is None:
        if nodes.n == 1 and not limited:
            reason = ("no action's region moves the robot toward the goal: the goal has no OQB "
                      'on this model')
        elif limited:
            reason = (f'depth limit {max_depth} reached after {expanded} subgoals without '
                      f'reaching the start {start_t}')
        else:
            reason = (f'the start {start_t} lies in none of the OQBs of the {nodes.n - 1} '
                      f'subgoals reachable from the goal ({expanded} expanded)')
        raise NoPlanError(reason, nodes_expanded=expanded)
    return _build_plan(pm, nodes, best[1:], s, start_t, goal, cost, oqb, expanded)


_Found = tuple[float, int, int, np.ndarray]  # cost, parent node, reference, OQB (signed)


def _expand(pm: PlanningModel, nodes: _Subgoals, batch: np.ndarray, mode: str
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """OQBs of a batch of subgoals: (parent node, reference, OQB), too-narrow aims dropped."""
    per_subgoal = 2 * pm.dim * max(len(pm), 1)
    if batch.size * per_subgoal <= _CHUNK:
        si, ref, oqbs = pm.backproject_many(nodes.bounds[batch], mode=mode)
        parent = batch[si]
    else:  # bound the memory of the subgoal x region comparisons
        chunks = np.array_split(batch, -(-batch.size * per_subgoal // _CHUNK))
        parts = [pm.backproject_many(nodes.bounds[chunk], mode=mode) + (chunk,)
                 for chunk in chunks]
        parent = np.concatenate([chunk[si] for si, _, _, chunk in parts])
        ref = np.concatenate([r for _, r, _, _ in parts])
        oqbs = np.concatenate([o for _, _, o, _ in parts])
    narrow = pm.too_narrow(nodes.bounds[parent], ref) & (parent != 0)
    if narrow.any():
        parent, ref, oqbs = parent[~narrow], ref[~narrow], oqbs[~narrow]
    return parent, ref, oqbs


class _GoalTree:
    """The breadth-first regression from one goal, kept per PlanningModel and grown on demand.

    Which subgoals regress from a goal does not depend on the start, so plans to the same goal
    from other starts (every /ginko/plan request between two model versions, or a robot that
    moved) only scan the levels already built. Levels are built exactly as a fresh search
    would, so the answer does not depend on what was asked before.
    """

    def __init__(self, goal: Box) -> None:
        self.nodes = _Subgoals(goal)
        self.levels: list[np.ndarray] | None = [np.zeros(1, dtype=np.int64)]
        self.expanded_before = [0]  # subgoals expanded to build the levels before each level
        self.exhausted = False


def _search_goal_tree(pm: PlanningModel, s: np.ndarray, goal: Box, max_depth: int,
                      max_nodes: int, mode: str
                      ) -> tuple[_Found | None, _Subgoals, int, bool]:
    """Breadth-first search on plan steps: the first depth with an OQB holding the start wins.

    Ties go to the first subgoal of that depth (by action name, then region, then the order of
    their parents); an OQB inside a subgoal of no greater depth is pruned (``undominated``).
    Levels of swept OQBs of two sensors are built by the compiled twin of this search where it
    is built (``_native_search``); every other case, and every machine without it, builds them
    here, one level at a time.
    """
    native = _oqb_native is not None and mode == 'sweep' and pm.dim == 2
    key = (goal.lower, goal.upper, mode)
    tree = pm._trees.pop(key, None)
    if tree is None and native:
        return _native_search(pm, s, goal, key, max_depth, max_nodes)
    if tree is None:
        tree = _GoalTree(goal)
    _keep_tree(pm, key, tree)
    if tree.levels is None:
        _levels(tree)
    nodes = tree.nodes
    s_signed = np.concatenate([s, -s])
    depth = 1
    while depth <= max_depth:
        if depth >= len(tree.levels):
            if tree.exhausted:
                return None, nodes, tree.expanded_before[-1], False
            if native:  # the levels built so far did not hold the start: deeper ones do
                return _native_search(pm, s, goal, key, max_depth, max_nodes)
            frontier = tree.levels[-1]
            expanded = tree.expanded_before[-1]
            if expanded + frontier.size > max_nodes:
                raise NoPlanError(
                    f'node limit {max_nodes} reached after expanding {expanded} subgoals '
                    'without reaching the start', nodes_expanded=expanded)
            parent, ref, oqbs = _expand(pm, nodes, frontier, mode)
            cost = np.full(ref.size, float(depth))
            keep = nodes.undominated(oqbs, cost)
            ids = nodes.add(oqbs[keep], cost[keep], parent[keep], ref[keep])
            tree.levels.append(ids)
            tree.expanded_before.append(expanded + frontier.size)
            tree.exhausted = ids.size == 0
        ids = tree.levels[depth]
        if ids.size:
            holds = _le_all(nodes.bounds[ids], s_signed)
            if holds.any():
                k = int(ids[int(holds.argmax())])
                return ((float(depth), int(nodes.parent[k]), int(nodes.ref[k]), nodes.bounds[k]),
                        nodes, tree.expanded_before[depth], False)
        elif tree.exhausted:
            return None, nodes, tree.expanded_before[depth], False
        depth += 1
    return None, nodes, tree.expanded_before[min(max_depth, len(tree.levels) - 1)], True


_NATIVE_STATUS = ('found', 'exhausted', 'depth limit', 'node limit')
_NATIVE_MOST = 2 ** 62  # limits beyond a C long mean "no limit" alike


def _keep_tree(pm: PlanningModel, key: tuple[object, ...], tree: _GoalTree) -> None:
    """Keep ``tree`` as the most recently used of at most ``_GOAL_TREES`` (its key popped)."""
    if len(pm._trees) >= _GOAL_TREES:
        pm._trees.pop(next(iter(pm._trees)))
    pm._trees[key] = tree


def _native_search(pm: PlanningModel, s: np.ndarray, goal: Box, key: tuple[object, ...],
                   max_depth: int, max_nodes: int) -> tuple[_Found | None, _Subgoals, int, bool]:
    """``_search_goal_tree`` by ``_oqb_native``: its result, and the tree kept for other starts.

    The compiled search builds, from scratch, the levels ``_search_goal_tree`` builds one at a
    time, node for node in the same order (``test/planner/test_native.py``), and stops where
    that search would: at the first level holding ``s``, at an empty level, after
    ``max_depth`` levels, or before a level that would pass ``max_nodes``. A kept tree's levels
    did not hold this start, so the fresh search gives the answer the kept tree would.
    """
    status, expanded, found, n, bounds, parent, ref = _oqb_native.search_goal_tree(
        _signed(goal), np.ascontiguousarray(s, dtype=np.float64), *pm.native_layout(),
        pm.clearance, min(int(max_depth), _NATIVE_MOST), min(int(max_nodes), _NATIVE_MOST),
        _PAIRWISE_MOST)
    nodes = _Subgoals.of(np.frombuffer(bounds).reshape(n, 4),
                         np.frombuffer(parent, dtype=np.int64),
                         np.frombuffer(ref, dtype=np.int64), np.empty(0))  # costs: _levels
    outcome = _NATIVE_STATUS[status]
    tree = _GoalTree.__new__(_GoalTree)
    tree.nodes = nodes
    tree.levels = None  # made from the parents when the tree is reused (_levels)
    tree.exhausted = outcome == 'exhausted'
    _keep_tree(pm, key, tree)
    if outcome == 'node limit':
        raise NoPlanError(
            f'node limit {max_nodes} reached after expanding {expanded} subgoals without '
            'reaching the start', nodes_expanded=expanded)
    if outcome != 'found':
        return None, nodes, expanded, outcome == 'depth limit'
    depth = 1
    node = int(nodes.parent[found])
    while node > 0:
        depth += 1
        node = int(nodes.parent[node])
    return ((float(depth), int(nodes.parent[found]), int(nodes.ref[found]), nodes.bounds[found]),
            nodes, expanded, False)


def _levels(tree: _GoalTree) -> None:
    """The levels, expansion counts and costs of a tree the compiled search built.

    A level's subgoals follow one another in their parents' order, so the parents are sorted
    and a level ends where they leave the level before it; building a level expanded every
    subgoal before it.
    """
    n = tree.nodes.n
    starts = [0, 1]
    while starts[-1] < n:
        starts.append(int(np.searchsorted(tree.nodes.parent, starts[-1], side='left')))
    tree.levels = [np.arange(a, b) for a, b in zip(starts[:-1], starts[1:])]
    tree.expanded_before = starts[:-1]
    nodes = tree.nodes
    nodes.cost = np.repeat(np.arange(len(tree.levels), dtype=float),
                           np.diff(starts))  # a subgoal's cost is its depth
    # the search's arrays are read-only views of its bytes: the Python search may grow them
    nodes.bounds, nodes.parent, nodes.ref = nodes.bounds.copy(), nodes.parent.copy(), \
        nodes.ref.copy()
    if tree.exhausted:
        tree.levels.append(np.arange(n, n))
        tree.expanded_before.append(n)


def _search_fewest_steps(pm: PlanningModel, s: np.ndarray, goal: Box, max_depth: int,
                         max_nodes: int, mode: str
                         ) -> tuple[_Found | None, _Subgoals, int, bool]:
    """A* over subgoals on plan steps, expanding in batches of equal (f, depth), deepest first.

    The heuristic counts the sensors along which the start lies outside a subgoal, divided by
    the most sensors one behaviour changes: every step backward frees at most that many, so it
    never overestimates, and the first plan found at the lowest open f is a shortest one. With
    many sensors this dives through the lattice of equally short orders in which they could be
    changed, where breadth-first search visits all of them (8 sensors: 255 subgoals instead of
    some 50). Used for more than two sensors: with two the bound is at most 2, prunes little
    and only splits the levels of the breadth-first search (``_search_goal_tree``).
    """
    dim = pm.dim
    s_signed = np.concatenate([s, -s])
    most = max(1, int(np.max(np.count_nonzero(pm.ref_behaviour, axis=1), initial=1)))

    def heuristic(inside: np.ndarray) -> np.ndarray:
        outside = dim - np.count_nonzero(inside[:, :dim] & inside[:, dim:], axis=1)
        return -(-outside // most)

    nodes = _Subgoals(goal)
    f = np.empty(256)
    f[0] = heuristic(nodes.bounds[:1] <= s_signed)[0]
    open_ids = np.zeros(1, dtype=np.int64)
    expanded = 0
    limited = False
    best: _Found | None = None
    while open_ids.size:
        f_open = f[open_ids]
        g_open = nodes.cost[open_ids]
        low = f_open.min()
        if best is not None and low >= best[0]:
            break
        at_low = f_open == low
        deepest = g_open[at_low].max()
        take = at_low & (g_open == deepest)
        if np.count_nonzero(take) > _DIVE:
            take &= np.cumsum(take) <= _DIVE  # dive: the first few of many equally good
        batch = open_ids[take]
        open_ids = open_ids[~take]
        if expanded + batch.size > max_nodes:
            if best is not None:
                break
            raise NoPlanError(
                f'node limit {max_nodes} reached after expanding {expanded} subgoals without '
                'reaching the start', nodes_expanded=expanded)
        expanded += batch.size
        parent, ref, oqbs = _expand(pm, nodes, batch, mode)
        if ref.size == 0:
            continue
        g = deepest + 1.0
        inside = oqbs <= s_signed
        has_start = inside.all(axis=1)
        if has_start.any():
            j = int(has_start.argmax())
            if best is None or g < best[0]:
                best = (g, int(parent[j]), int(ref[j]), oqbs[j])
            if g <= low:
                break  # nothing left open can be shorter
        h = heuristic(inside)
        useful = ~has_start & (g + h <= max_depth)
        limited |= bool(np.any(~has_start & ~useful))
        if best is not None:
            useful &= g + h < best[0]
        parent, ref, oqbs, h = parent[useful], ref[useful], oqbs[useful], h[useful]
        cost = np.full(ref.size, g)
        keep = nodes.undominated(oqbs, cost)
        ids = nodes.add(oqbs[keep], cost[keep], parent[keep], ref[keep])
        if nodes.n > f.size:
            f = np.concatenate([f, np.empty(max(f.size, nodes.n - f.size))])
        f[ids] = g + h[keep]
        open_ids = np.concatenate([open_ids, ids])
    return best, nodes, expanded, limited


def _search_expected_steps(pm: PlanningModel, s: np.ndarray, goal: Box, max_depth: int,
                           max_nodes: int, mode: str
                           ) -> tuple[_Found | None, _Subgoals, int, bool]:
    """Label-correcting search on expected action steps, one depth at a time."""
    dim = pm.dim
    s_signed = np.concatenate([s, -s])
    g_lo = np.asarray(goal.lower)
    g_hi = np.asarray(goal.upper)
    extent_lo = np.fmin(np.fmin(pm.extent_lower, s), np.where(np.isfinite(g_lo), g_lo, np.nan))
    extent_hi = np.fmax(np.fmax(pm.extent_upper, s), np.where(np.isfinite(g_hi), g_hi, np.nan))
    nodes = _Subgoals(goal)
    frontier = np.zeros(1, dtype=np.int64)
    expanded = 0
    best: _Found | None = None
    depth = 0
    while frontier.size and depth < max_depth:
        if expanded + frontier.size > max_nodes:
            if best is not None:
                break
            raise NoPlanError(
                f'node limit {max_nodes} reached after expanding {expanded} subgoals without '
                'reaching the start', nodes_expanded=expanded)
        expanded += frontier.size
        depth += 1
        parent, ref, oqbs = _expand(pm, nodes, frontier, mode)
        if ref.size == 0:
            frontier = ref
            break
        has_start = _le_all(oqbs, s_signed)
        p_lo = nodes.bounds[parent, :dim]
        p_hi = -nodes.bounds[parent, dim:]
        lo = oqbs[:, :dim]
        hi = -oqbs[:, dim:]
        centre = 0.5 * (np.where(np.isfinite(lo), lo, np.minimum(extent_lo, hi))
                        + np.where(np.isfinite(hi), hi, np.maximum(extent_hi, lo)))
        est = _steps_to_reach(centre, pm.ref_behaviour[ref], pm.ref_mean[ref], p_lo, p_hi)
        new_cost = nodes.cost[parent] + _step_cost(est)
        if has_start.any():
            k_all = has_start.nonzero()[0]
            est0 = _steps_to_reach(np.broadcast_to(s, (k_all.size, dim)),
                                   pm.ref_behaviour[ref[k_all]], pm.ref_mean[ref[k_all]],
                                   p_lo[k_all], p_hi[k_all])
            total = nodes.cost[parent[k_all]] + _step_cost(est0)
            k = int(np.argmin(total))
            if best is None or total[k] < best[0] - _EPS:
                j = k_all[k]
                best = (float(total[k]), int(parent[j]), int(ref[j]), oqbs[j])
        # a subgoal holding the start is only useful as the plan's first step
        useful = ~has_start
        if best is not None:
            useful &= new_cost < best[0] - _EPS
        parent, ref, oqbs, new_cost = (
            parent[useful], ref[useful], oqbs[useful], new_cost[useful])
        keep = nodes.undominated(oqbs, new_cost)
        frontier = nodes.add(oqbs[keep], new_cost[keep], parent[keep], ref[keep])
    return best, nodes, expanded, bool(frontier.size)


def _build_plan(pm: PlanningModel, nodes: _Subgoals, found: tuple[int, int, np.ndarray],
                s: np.ndarray, start_t: tuple[float, ...], goal: Box, cost: str, oqb: str,
                expanded: int) -> Plan:
    """Walk the chain of subgoals back to the goal and estimate each step's action steps."""
    dim = pm.dim
    parent, ref, first = found
    refs = [ref]
    chain = [first]
    node = parent
    while nodes.parent[node] >= 0:
        refs.append(int(nodes.ref[node]))
        chain.append(nodes.bounds[node])
        node = int(nodes.parent[node])
    signed = np.array(chain)
    boxes = [Box.of_floats(tuple(row[:dim]), tuple([-v for v in row[dim:]]))
             for row in signed.tolist()]
    boxes.append(goal)
    regions = pm.ref_regions(refs, signed)
    means = pm.ref_mean[refs].tolist()
    behaviours = pm.ref_behaviours
    steps = []
    point = s.tolist()
    for k, ref in enumerate(refs):
        behaviour = behaviours[ref]
        est = _walk(point, behaviour, means[k], boxes[k + 1])
        steps.append(PlanStep(
            action=regions[k].action, oqb=boxes[k], expected_behaviour=behaviour,
            next_region=boxes[k + 1], region_id=int(regions[k].id), expected_steps=est))
    reason = f'{len(steps)}-step plan found after expanding {expanded} subgoals (cost {cost})'
    return Plan(tuple(steps), expanded, reason, cost, oqb, start_t, goal,
                clearance=pm.clearance)


def _walk(point: list[float], behaviour: Behaviour, mean: list[float], nxt: Box) -> float:
    """Move ``point`` (in place) into ``nxt`` along ``behaviour``; the expected action steps.

    The scalar twin of ``_steps_to_reach`` for one plan step; 0 when the mean is not usable.
    """
    usable = True
    steps = 0.0
    for i, b in enumerate(behaviour):
        if b == 0:
            continue
        target = max(point[i], nxt.lower[i]) if b > 0 else min(point[i], nxt.upper[i])
        speed = b * mean[i]
        if speed > 0.0:
            steps = max(steps, abs(target - point[i]) / speed)
        else:
            usable = False  # NaN, zero or the wrong sign
        point[i] = target
    return steps if usable else 0.0


def validate_plan(model: Model, plan: Plan, start: Sequence[float], goal: Box) -> list[str]:
    """Problems that keep ``plan`` from being a chain of OQBs from ``start`` into ``goal``.

    Checks, in the plan's reading of OQBs, that every step's OQB is a backprojection of its next
    region with respect to a region of that action (the one named by ``region_id``, with the
    step's behaviour; for a swept OQB one of the action's swept OQBs for that behaviour, and the
    named region meets it), that the start lies in the first OQB, that each next region is the
    following step's OQB and that the last one is the goal. Sweeps use the plan's clearance. An
    optimistic plan (``plan.optimistic``) is a chain on ``optimistic_model(model, nominal,
    plan.margin)``: validate it against that model.

    Returns:
        Human-readable problems; empty when the plan is valid.
    """
    problems: list[str] = []
    start_t = tuple(float(v) for v in start)
    if not plan.steps:
        if not goal.contains(start_t):
            problems.append(f'empty plan but the start {start_t} is not in the goal {goal}')
        return problems
    if not plan.steps[0].oqb.contains(start_t):
        problems.append(f'the start {start_t} is not in the first OQB {plan.steps[0].oqb}')
    for k, step in enumerate(plan.steps):
        regions = model.get(step.action)
        if regions is None:
            problems.append(f'step {k}: unknown action {step.action!r}')
            continue
        region = next((r for r in regions if r.id == step.region_id), None)
        if region is None:
            problems.append(f'step {k}: action {step.action!r} has no region {step.region_id}')
            continue
        if tuple(region.behaviour) != tuple(step.expected_behaviour):
            problems.append(f'step {k}: expected behaviour {step.expected_behaviour} differs '
                            f'from region behaviour {region.behaviour}')
        if plan.oqb == 'sweep' and _single_axis(step.expected_behaviour) is not None:
            swept = backproject_sweep(step.next_region, model, step.action,
                                      step.expected_behaviour, clearance=plan.clearance)
            if step.oqb not in swept:
                problems.append(f'step {k}: OQB {step.oqb} is none of the swept OQBs {swept} of '
                                f'the next region {step.next_region} for {step.action}')
            if region.box.intersect(step.oqb) is None:
                problems.append(f'step {k}: region {step.action}#{region.id} does not meet the '
                                f'OQB {step.oqb}')
        else:
            oqb = backproject(step.next_region, region, contact=plan.oqb != 'paper')
            if oqb != step.oqb:
                problems.append(f'step {k}: OQB {step.oqb} is not the backprojection {oqb} of '
                                f'the next region {step.next_region} w.r.t. '
                                f'{step.action}#{region.id}')
        if k + 1 < len(plan.steps) and step.next_region != plan.steps[k + 1].oqb:
            problems.append(f'step {k}: next region {step.next_region} is not the OQB of step '
                            f'{k + 1}')
    if plan.steps[-1].next_region != goal:
        problems.append(f'the last next region {plan.steps[-1].next_region} is not the goal '
                        f'{goal}')
    return problems
