"""The optimistic reading of a model (ours): learned exceptions trusted only near their data.

A model learned on the way can believe in a wall that is not there: PLS extends a region to the
next split, to infinity at the edge of its data, so data under one obstacle may block an action
across all of space, and no task that avoids the place ever corrects it. When the model has no
plan, ``plan(..., optimistic=True)`` plans on ``optimistic_model``: each learned exception to an
action's nominal behaviour is trusted only within a margin of its data (``data_box``), and the
nominal behaviour holds in the space no datum speaks for. (This is not the paper's "liberal"
boundary, which only places a PLS split next to the negative datum.)
Executing such a plan under the monitors tests the belief; a step the world blocks is learned
from like any other.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping

from ginko_learner.box import Box
from ginko_learner.errors import InvalidParameterError
from ginko_learner.regions import Behaviour, CharacteristicRegion, Model

OPTIMISM: tuple[int, ...] = (8, 4, 2, 1)
"""Trust margins of the optimistic readings ``plan`` tries, in multiples of ``margin``: the
widest (least optimistic) first."""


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
    test it: data under one obstacle can leave a wall across all of space. This reading (ours;
    it borrows the spirit of the paper's liberal boundary, "all unknown configurations are
    positive", but the paper applies that only to where a PLS split is placed) assumes the
    nominal behaviour in space the robot has not explored: a region whose behaviour differs
    from its action's ``nominal`` one is trusted within its ``data_box`` grown by ``margin`` on
    every side (clipped to its box); the rest of its box that lies in ``extent`` gets the
    nominal behaviour, and what lies beyond ``extent`` keeps the region's behaviour (there is
    no evidence against it either, and no way of testing a passage beyond the sensor extremes
    ever seen: the room's walls). A region without a data_box is trusted nowhere. Regions with
    the nominal behaviour, and actions missing from ``nominal``, stay as they are. The pieces
    meet only on faces, so each action's regions partition the space exactly as before.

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


def _nominal_key(nominal: Mapping[str, Behaviour]) -> tuple[object, ...]:
    return tuple(sorted((a, tuple(b)) for a, b in nominal.items()))
