"""The plan search (paper, section 3): a chain of OQBs regressed from the goal to the start.

"The search for a plan is characterized by a subgoal region (initially the goal region), a
function that returns the OQBs of the subgoal region for each action, and a stopping
criterion." The paper names no search order and no cost; ours: breadth-first order makes the
plan with the fewest steps win (``cost='steps'``; ``_search_goal_tree``, with a compiled twin
in ``ginko_planner.oqb.native`` for two sensors and one-sensor behaviours); for more
than two sensors an A* order finds plans as short (``_search_fewest_steps``, ours);
``Plan.search`` says which ran and why (``native.search_used``);
``'expected_steps'`` is the quantitative extension the paper's closing section asks for
(``_search_expected_steps``, ours). ``validate_plan`` checks a plan against the model it was
made on.

>>> from ginko_learner.box import Box
>>> from ginko_learner.regions import CharacteristicRegion
>>> left = CharacteristicRegion('move_left', 0, Box((2.0, 0.0), (6.0, 4.0)), (-1, 0))
>>> p = plan({'move_left': [left]}, (5.0, 1.5), Box((0.0, 1.0), (3.0, 2.0)))
>>> [(s.action, s.oqb) for s in p.steps]
[('move_left', Box(lower=(0.0, 1.0), upper=(inf, 2.0)))]
"""
from __future__ import annotations

import dataclasses
import math
from typing import Literal, Mapping, Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidParameterError
from ginko_learner.regions import Behaviour, Model
from ginko_planner.errors import InvalidGoalError, InvalidStartError, NoPlanError
from ginko_planner.oqb import native
from ginko_planner.oqb.backprojection import backproject
from ginko_planner.oqb.optimistic import OPTIMISM, _nominal_key, nominal_behaviours, step_length
from ginko_planner.oqb.plan import Plan, PlanStep
from ginko_planner.oqb.planning_model import PlanningModel, _as_planning_model
from ginko_planner.oqb.subgoals import (
    _CHUNK, _EPS, _Found, _GoalTree, _keep_tree, _le_all, _node_limit, _Subgoals)
from ginko_planner.oqb.sweep import backproject_sweep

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

_DIVE = 8  # most subgoals of equal promise expanded together in the A* search


def _check_start(start: Sequence[float], dim: int) -> np.ndarray:
    try:
        s = np.asarray(start, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InvalidStartError(f'start configuration is not a sequence of numbers: {err}') \
            from err
    if s.size != dim:
        raise DimensionMismatchError(
            f'start configuration has {s.size} values but the model has {dim} sensors; '
            'expected one value per sensor')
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
            f'goal region has {goal.dim} dimensions but the model has {dim} sensors; '
            'expected bounds one per sensor')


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
    found = _build_plan(pm, nodes, best[1:], s, start_t, goal, cost, oqb, expanded)
    used, why = native.search_used(oqb, pm.dim, pm.has_diagonal, cost)
    return dataclasses.replace(found, search=f'{used} ({why})')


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
    compiled = native.covers(mode, pm.dim, pm.has_diagonal)
    key = (goal.lower, goal.upper, mode)
    tree = pm._trees.pop(key, None)
    if tree is None and compiled:
        return native._native_search(pm.native_layout(), pm.clearance, pm._trees, s, goal, key,
                                     max_depth, max_nodes)
    if tree is None:
        tree = _GoalTree(goal)
    _keep_tree(pm._trees, key, tree)
    if tree.levels is None:
        native._levels(tree)
    assert tree.levels is not None  # _levels made them
    nodes = tree.nodes
    s_signed = np.concatenate([s, -s])
    depth = 1
    while depth <= max_depth:
        if depth >= len(tree.levels):
            if tree.exhausted:
                return None, nodes, tree.expanded_before[-1], False
            if compiled:  # the levels built so far did not hold the start: deeper ones do
                return native._native_search(pm.native_layout(), pm.clearance, pm._trees, s,
                                             goal, key, max_depth, max_nodes)
            frontier = tree.levels[-1]
            expanded = tree.expanded_before[-1]
            if expanded + frontier.size > max_nodes:
                raise _node_limit(max_nodes, expanded)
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
            raise _node_limit(max_nodes, expanded)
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
            raise _node_limit(max_nodes, expanded)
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
        if plan.oqb == 'sweep' and any(step.expected_behaviour):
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
