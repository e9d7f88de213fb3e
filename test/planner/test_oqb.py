"""OQB planning: the paper's definition, the sweep, the search, its errors, and its properties."""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidParameterError
from ginko_learner.regions import CharacteristicRegion
from ginko_planner.errors import (
    EmptyModelError, InvalidGoalError, InvalidModelError, InvalidStartError, NoPlanError)
from ginko_planner.oqb import (
    Plan, PlanningModel, PlanStep, backproject, backproject_sweep, goal_box, plan, validate_plan)
from helpers.planner_world import FAR, run_in_world

INF = math.inf


def region(action: str, box: Box, behaviour: tuple[int, ...], rid: int = 0,
           mean: tuple[float, ...] = ()) -> CharacteristicRegion:
    return CharacteristicRegion(action, rid, box, behaviour, change_mean=mean)


# -- the paper's definition -------------------------------------------------------------------

def test_backproject_of_left_pointing_region_is_the_shaded_sub_region():
    # R_c to the right of R_g, overlapping its rows: only the rows of R_g lead into it
    goal = Box((0.0, 2.0), (4.0, 4.0))
    r_c = region('move_left', Box((3.0, 0.0), (8.0, 6.0)), (-1, 0))
    assert backproject(goal, r_c) == Box((3.0, 2.0), (8.0, 4.0))


def test_backproject_of_down_left_region_is_the_whole_region_to_its_upper_right():
    goal = Box((0.0, 0.0), (4.0, 4.0))
    r_c = region('move_down_left', Box((3.0, 3.0), (8.0, 8.0)), (-1, -1))
    assert backproject(goal, r_c) == r_c.box


def test_backproject_with_all_zero_behaviour_has_no_oqb():
    goal = Box((0.0, 0.0), (4.0, 4.0))
    assert backproject(goal, region('stay', Box.everything(2), (0, 0))) is None


def test_backproject_is_none_when_region_lies_outside_the_extension():
    goal = Box((0.0, 0.0), (1.0, 1.0))
    # moving right from x > 1 leads away from the goal
    assert backproject(goal, region('move_right', Box((2.0, 0.0), (3.0, 1.0)), (1, 0))) is None


def test_backproject_with_contact_needs_the_region_to_meet_the_goal():
    goal = Box((8.0, 0.0), (9.0, 1.0))
    far = region('move_right', Box((0.0, 0.0), (2.0, 1.0)), (1, 0))
    assert backproject(goal, far) == Box((0.0, 0.0), (2.0, 1.0))
    assert backproject(goal, far, contact=True) is None


def test_backproject_rejects_mismatched_dimensions():
    with pytest.raises(DimensionMismatchError):
        backproject(Box((0.0,), (1.0,)), region('a', Box.everything(2), (1, 0)))


boxes_1d = st.tuples(st.floats(-10, 10), st.floats(0.1, 10)).map(lambda t: (t[0], t[0] + t[1]))


@st.composite
def oqb_cases(draw):
    dim = draw(st.integers(1, 4))
    goal = [draw(boxes_1d) for _ in range(dim)]
    box = [draw(boxes_1d) for _ in range(dim)]
    behaviour = tuple(draw(st.sampled_from((-1, 0, 1))) for _ in range(dim))
    return (Box(tuple(g[0] for g in goal), tuple(g[1] for g in goal)),
            region('a', Box(tuple(b[0] for b in box), tuple(b[1] for b in box)), behaviour),
            [draw(st.floats(0, 1)) for _ in range(dim)])


def _gaps(goal: Box, point) -> list[float]:
    return [max(lo - v, 0.0, v - hi) for lo, v, hi in zip(goal.lower, point, goal.upper)]


@settings(max_examples=300, deadline=None)
@given(oqb_cases())
def test_every_point_of_an_oqb_moved_along_the_behaviour_approaches_the_goal(case):
    goal, r, fractions = case
    oqb = backproject(goal, r)
    if oqb is None:
        return
    point = [lo + f * (hi - lo) for lo, f, hi in zip(oqb.lower, fractions, oqb.upper)]
    gaps = _gaps(goal, point)
    # a constant sensor of an OQB already lies in the goal's range
    assert all(g == 0.0 for g, b in zip(gaps, r.behaviour) if b == 0)
    if goal.contains(point):
        return
    outside = [g for g, b in zip(gaps, r.behaviour) if b and g > 0.0]
    assert outside, 'a point outside the goal must be outside along a changing sensor'
    eps = min(min(outside), sum(outside) / len(point)) / 2
    # a step too small for floating point to move every coordinate proves nothing
    assume(eps > 1e-12 * (1.0 + max(abs(v) for v in point)))
    moved = [v + eps * b for v, b in zip(point, r.behaviour)]
    new_gaps = _gaps(goal, moved)
    for g, h, b in zip(gaps, new_gaps, r.behaviour):
        if b and g > 0.0:
            assert h < g  # strictly closer along every changing sensor outside the goal
        if not b:
            assert h == g == 0.0
    assert goal.distance(moved) < goal.distance(point)


# -- the sweep ---------------------------------------------------------------------------------

def test_sweep_stops_at_the_nearest_obstruction_and_goes_past_it_beside():
    goal = Box((8.0, 0.0), (9.0, 10.0))
    model = {'move_right': [
        region('move_right', Box((-INF, -INF), (5.0, INF)), (1, 0), 0),
        region('move_right', Box((5.0, -INF), (6.0, 4.0)), (0, 0), 1),  # a wall below y = 4
        region('move_right', Box((5.0, 4.0), (INF, INF)), (1, 0), 2),
        region('move_right', Box((6.0, -INF), (INF, 4.0)), (1, 0), 3)]}
    swept = backproject_sweep(goal, model, 'move_right', (1, 0))
    assert Box((6.0, 0.0), (9.0, 10.0)) in swept       # the whole row, cut at the wall
    assert Box((-INF, 4.0), (9.0, 10.0)) in swept      # above the wall, all the way back
    assert len(swept) == 2


def test_sweep_passes_along_the_face_of_an_obstruction():
    goal = Box((8.0, 6.0), (9.0, 7.0))
    model = {'move_right': [
        region('move_right', Box((-INF, -INF), (INF, 6.0)), (0, 0), 0),  # blocked below 6
        region('move_right', Box((-INF, 6.0), (INF, INF)), (1, 0), 1)]}
    assert backproject_sweep(goal, model, 'move_right', (1, 0)) == [
        Box((-INF, 6.0), (9.0, 7.0))]


@st.composite
def boxes_2d(draw):
    """Boxes on a coarse grid (shared faces, degenerate sides) with infinite sides too."""
    lo, hi = [], []
    for _ in range(2):
        a = draw(st.one_of(st.integers(-6, 6).map(float), st.just(-INF)))
        width = draw(st.one_of(st.integers(0, 6).map(float), st.just(INF)))
        lo.append(a)
        hi.append(INF if a == -INF and width != INF and draw(st.booleans()) else
                  (draw(st.integers(-6, 6).map(float)) if a == -INF else a + width))
    return tuple(lo), tuple(hi)


@settings(max_examples=400, deadline=None)
@given(st.lists(boxes_2d(), max_size=8), boxes_2d(), st.integers(0, 1), st.sampled_from((1, -1)),
       st.sampled_from((0.0, 0.25, 1.0)))
def test_the_2d_sweep_gives_the_general_sweeps_pieces_in_its_order(obstructions, goal, axis,
                                                                     sign, clearance):
    from ginko_planner.oqb.sweep import (_sort_obstructions, _sweep_pieces, _sweep_records,
                                         _sweep_signed_2d)
    records = _sweep_records(_sort_obstructions(obstructions, axis, sign), axis, sign)
    lo, hi = goal
    general = [list(p_lo) + [-v for v in p_hi]
               for p_lo, p_hi in _sweep_pieces(lo, hi, axis, sign, records, clearance)]
    signed = list(lo) + [-v for v in hi]
    assert _sweep_signed_2d(signed, axis, sign, records, clearance) == general


@st.composite
def grid_models(draw):
    """Random partitions: per action a grid of cells with nominal or zero behaviour."""
    dim = draw(st.integers(1, 3))
    cuts = [sorted(set(draw(st.lists(st.integers(1, 9), max_size=3)))) for _ in range(dim)]
    model = {}
    for d in range(dim):
        for sign in (1, -1):
            name = f'a{d}{"+" if sign > 0 else "-"}'
            cells = [((), ())]
            for k in range(dim):
                edges = [-INF] + [float(c) for c in cuts[k]] + [INF]
                cells = [(lo + (a,), hi + (b,)) for lo, hi in cells
                         for a, b in zip(edges[:-1], edges[1:])]
            regions = []
            for lo, hi in cells:
                moves = draw(st.booleans()) or draw(st.booleans())
                behaviour = tuple((sign if (i == d and moves) else 0) for i in range(dim))
                mean = tuple(0.5 * b for b in behaviour)
                regions.append(region(name, Box(lo, hi), behaviour, len(regions), mean))
            model[name] = regions
    start = tuple(draw(st.floats(0, 10)) for _ in range(dim))
    lo = [draw(st.integers(0, 9)) for _ in range(dim)]
    goal = Box(tuple(float(v) for v in lo), tuple(v + 1.0 for v in lo))
    return model, start, goal


def _segment_clear(model, action, behaviour, point, target: Box) -> bool:
    """Whether moving from point along the behaviour's axis meets no other-behaviour interior."""
    axis = next(i for i, b in enumerate(behaviour) if b)
    sign = behaviour[axis]
    end = target.lower[axis] if sign > 0 else target.upper[axis]
    a, b = sorted((point[axis], end))
    for r in model[action]:
        if tuple(r.behaviour) == tuple(behaviour):
            continue
        if r.box.lower[axis] < b and r.box.upper[axis] > a and all(
                r.box.lower[j] < point[j] < r.box.upper[j] for j in range(len(point))
                if j != axis):
            return False
    return True


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_models(), st.data())
def test_travel_from_a_swept_oqb_meets_no_region_of_another_behaviour(case, data):
    model, _, goal = case
    action = data.draw(st.sampled_from(sorted(model)))
    behaviour = next((tuple(r.behaviour) for r in model[action] if any(r.behaviour)), None)
    if behaviour is None:
        return
    for oqb in backproject_sweep(goal, model, action, behaviour):
        clipped = oqb.clip((-20.0,) * goal.dim, (20.0,) * goal.dim)
        fractions = [data.draw(st.floats(0, 1)) for _ in range(goal.dim)]
        point = [lo + f * (hi - lo) for lo, f, hi in zip(clipped.lower, fractions, clipped.upper)]
        if goal.contains(point):
            continue
        assert _segment_clear(model, action, behaviour, point, goal)


# -- the search --------------------------------------------------------------------------------

def test_plan_from_inside_the_goal_is_empty_and_valid(world_model):
    p = plan(world_model, (8.5, 8.5), FAR)
    assert p.steps == () and p.reason == 'start already in the goal'
    assert validate_plan(world_model, p, (8.5, 8.5), FAR) == []


def test_plan_on_correct_model_goes_around_both_obstacles(world_model, default_world):
    p = plan(world_model, (1.0, 1.0), FAR)
    assert p.actions == ('move_up', 'move_right', 'move_down', 'move_right', 'move_up')
    assert validate_plan(world_model, p, (1.0, 1.0), FAR) == []
    assert run_in_world(default_world((1.0, 1.0)), p, FAR)
    assert run_in_world(default_world((1.0, 1.0), block=True), p, FAR)


@pytest.mark.parametrize('cost', ['steps', 'expected_steps'])
@pytest.mark.parametrize('reading', ['sweep', 'contact'])
def test_every_sound_reading_and_cost_goes_up_right_and_down(world_model, default_world, cost,
                                                            reading):
    p = plan(world_model, (1.0, 1.0), FAR, cost=cost, oqb=reading)
    assert {'move_up', 'move_right', 'move_down'} <= set(p.actions)
    assert validate_plan(world_model, p, (1.0, 1.0), FAR) == []
    assert run_in_world(default_world((1.0, 1.0)), p, FAR)


def test_literal_paper_reading_plans_through_obstacle_b(world_model, default_world):
    p = plan(world_model, (1.0, 1.0), FAR, oqb='paper')
    assert p.actions == ('move_up', 'move_right')  # the ambiguity the paper admits
    assert validate_plan(world_model, p, (1.0, 1.0), FAR) == []
    assert not run_in_world(default_world((1.0, 1.0)), p, FAR)


def test_expected_steps_plan_needs_no_more_expected_steps(world_model):
    fewest = plan(world_model, (1.0, 1.0), FAR, cost='steps')
    quick = plan(world_model, (1.0, 1.0), FAR, cost='expected_steps')
    assert quick.expected_steps <= fewest.expected_steps + 1e-9
    assert all(s.expected_steps > 0 for s in quick.steps[:-1])
    # the first step from (1, 1) up to y = 6.25 at 0.2 per step
    assert fewest.steps[0].expected_steps == pytest.approx((6.25 - 1.0) / 0.2)


def test_expected_steps_are_zero_without_change_means(inadequate_model):
    p = plan(inadequate_model, (1.0, 1.0), FAR)
    assert [s.expected_steps for s in p.steps] == [0.0, 0.0]


def test_inadequate_model_plans_straight_for_the_goal(inadequate_model):
    p = plan(inadequate_model, (1.0, 1.0), FAR)
    assert len(p.steps) == 2 and validate_plan(inadequate_model, p, (1.0, 1.0), FAR) == []


def test_plan_is_deterministic_and_the_same_on_a_planning_model(world_model):
    a = plan(world_model, (1.0, 1.0), FAR)
    b = plan(world_model, (1.0, 1.0), FAR)
    pm = PlanningModel(world_model)
    c = plan(pm, (1.0, 1.0), FAR)
    d = plan(pm, (1.0, 1.0), FAR)  # memoised sweeps give the same answer
    assert a == b == c == d


def test_plans_do_not_depend_on_earlier_requests(world_model):
    pm = PlanningModel(world_model)
    plan(pm, (1.0, 1.0), FAR)                      # grows the regression from FAR deep
    near = plan(pm, (9.0, 1.0), FAR)
    assert near == plan(PlanningModel(world_model), (9.0, 1.0), FAR)
    assert near.actions == ('move_up',)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_models())
def test_a_star_finds_plans_as_short_as_breadth_first_search(case):
    from ginko_planner.oqb import search as core
    model, start, goal = case
    pm = PlanningModel(model)
    s = core._check_start(start, pm.dim)
    bfs, _, _, _ = core._search_goal_tree(pm, s, goal, 8, 20_000, 'sweep')
    a_star, _, _, _ = core._search_fewest_steps(pm, s, goal, 8, 20_000, 'sweep')
    if goal.contains(start):
        return
    assert (bfs is None) == (a_star is None)
    if bfs is not None:
        assert a_star[0] == bfs[0]


def test_start_outside_every_oqb_raises_no_plan_error_with_reason():
    model = {'move_right': [region('move_right', Box.everything(2), (1, 0))]}
    with pytest.raises(NoPlanError) as err:
        plan(model, (1.0, 5.0), Box((8.0, 0.0), (9.0, 1.0)))  # wrong row: no action moves y
    assert 'lies in none of the OQBs' in err.value.reason
    assert err.value.nodes_expanded >= 1


def test_goal_without_oqb_says_no_region_moves_toward_it():
    model = {'stay': [region('stay', Box.everything(2), (0, 0))]}
    with pytest.raises(NoPlanError, match="no action's region moves the robot toward the goal"):
        plan(model, (1.0, 1.0), FAR)


def test_depth_limit_is_reported(world_model):
    with pytest.raises(NoPlanError, match='depth limit 3 reached'):
        plan(world_model, (1.0, 1.0), FAR, max_depth=3)


def test_node_limit_is_reported(world_model):
    with pytest.raises(NoPlanError, match='node limit 2 reached'):
        plan(world_model, (1.0, 1.0), FAR, max_nodes=2)


def test_subgoal_narrower_than_a_step_is_not_aimed_at():
    # the only way is through a band 0.1 high; moving up 0.5 per step would jump over it
    band = (4.0, 4.1)
    model = {
        'move_up': [region('move_up', Box.everything(2), (0, 1), 0, (0.0, 0.5))],
        'move_right': [
            region('move_right', Box((-INF, -INF), (5.0, band[0])), (0, 0), 0),
            region('move_right', Box((-INF, band[0]), (INF, band[1])), (1, 0), 1, (0.5, 0.0)),
            region('move_right', Box((-INF, band[1]), (5.0, INF)), (0, 0), 2),
            region('move_right', Box((5.0, -INF), (INF, band[0])), (1, 0), 3, (0.5, 0.0)),
            region('move_right', Box((5.0, band[1]), (INF, INF)), (1, 0), 4, (0.5, 0.0))]}
    goal = Box((8.0, 3.0), (9.0, 5.0))
    with pytest.raises(NoPlanError):
        plan(model, (1.0, 0.5), goal)
    fine = dict(model)
    fine['move_up'] = [region('move_up', Box.everything(2), (0, 1), 0, (0.0, 0.05))]
    assert plan(fine, (1.0, 0.5), goal).actions == ('move_up', 'move_right')


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_models(), st.sampled_from(['sweep', 'contact', 'paper']),
       st.sampled_from(['steps', 'expected_steps']))
def test_every_plan_returned_is_valid_against_its_model(case, reading, cost):
    model, start, goal = case
    try:
        p = plan(model, start, goal, oqb=reading, cost=cost, max_depth=8)
    except NoPlanError as err:
        assert err.reason
        return
    assert validate_plan(model, p, start, goal) == []
    assert p.oqb == reading and p.cost == cost
    assert plan(model, start, goal, oqb=reading, cost=cost, max_depth=8) == p


def test_validate_plan_reports_what_is_wrong(world_model):
    p = plan(world_model, (1.0, 1.0), FAR)
    assert validate_plan(world_model, p, (7.0, 5.0), FAR)[0].startswith('the start')
    assert any('is not the goal' in m for m in
               validate_plan(world_model, p, (1.0, 1.0), Box((0.0, 0.0), (1.0, 1.0))))
    bad_step = PlanStep('move_up', Box((0.0, 0.0), (1.0, 1.0)), (0, 1), p.steps[0].next_region,
                        p.steps[0].region_id)
    tampered = Plan((bad_step,) + p.steps[1:], 0, '', p.cost, p.oqb, p.start, p.goal)
    problems = validate_plan(world_model, tampered, (1.0, 1.0), FAR)
    assert any('step 0' in m for m in problems)
    unknown = Plan((PlanStep('fly', p.steps[0].oqb, (0, 1), p.steps[0].next_region, 0),)
                   + p.steps[1:], 0, '', p.cost, p.oqb, p.start, p.goal)
    assert "unknown action 'fly'" in validate_plan(world_model, unknown, (1.0, 1.0), FAR)[0]


def test_with_patch_splices_patch_then_rest(world_model):
    p = plan(world_model, (1.0, 1.0), FAR)
    patch = plan(world_model, (2.0, 7.0), p.steps[1].next_region)
    spliced = p.with_patch(1, patch)
    assert spliced.steps == patch.steps + p.steps[2:]
    with pytest.raises(InvalidParameterError):
        p.with_patch(1, plan(world_model, (2.0, 7.0), FAR))  # ends elsewhere
    with pytest.raises(InvalidParameterError):
        p.with_patch(9, patch)


# -- bad inputs ---------------------------------------------------------------------------------

@pytest.mark.parametrize('lower, upper', [
    ((math.nan, 0.0), (1.0, 1.0)), ((2.0, 0.0), (1.0, 1.0)), ((0.0,), (1.0, 1.0)), ((), ())])
def test_goal_box_rejects_bad_bounds(lower, upper):
    with pytest.raises(InvalidGoalError):
        goal_box(lower, upper)


@pytest.mark.parametrize('start, error', [
    ((math.nan, 1.0), InvalidStartError), ((1.0, math.inf), InvalidStartError),
    ((1.0,), DimensionMismatchError), ((1.0, 2.0, 3.0), DimensionMismatchError),
    (('a', 'b'), InvalidStartError)])
def test_plan_rejects_bad_starts(world_model, start, error):
    with pytest.raises(error):
        plan(world_model, start, FAR)


def test_plan_rejects_goal_of_wrong_dimension_or_type(world_model):
    with pytest.raises(DimensionMismatchError):
        plan(world_model, (1.0, 1.0), Box((0.0,), (1.0,)))
    with pytest.raises(InvalidGoalError):
        plan(world_model, (1.0, 1.0), ((8.0, 8.0), (9.0, 9.0)))


@pytest.mark.parametrize('model', [{}, {'move_right': []}])
def test_plan_rejects_empty_models(model):
    with pytest.raises(EmptyModelError):
        plan(model, (1.0, 1.0), FAR)


def test_plan_rejects_models_with_bad_regions():
    with pytest.raises(InvalidModelError):
        plan({'a': [region('a', Box.everything(2), (2, 0))]}, (1.0, 1.0), FAR)
    with pytest.raises(DimensionMismatchError):
        plan({'a': [region('a', Box.everything(2), (1, 0)),
                    region('a', Box.everything(3), (1, 0, 0), 1)]}, (1.0, 1.0), FAR)


@pytest.mark.parametrize('kwargs', [
    {'cost': 'time'}, {'oqb': 'loose'}, {'max_depth': 0}, {'max_depth': 2.5},
    {'max_nodes': 0}, {'max_depth': True}])
def test_plan_rejects_bad_parameters(world_model, kwargs):
    with pytest.raises(InvalidParameterError):
        plan(world_model, (1.0, 1.0), FAR, **kwargs)
