"""Optimistic planning where the model has no evidence: a wall learned in one place is not
believed everywhere, and the learning on later trips corrects what a trip left wrong."""
from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion
from ginko_planner.errors import NoPlanError
from ginko_planner.navigation import NavigationLimits, Navigator
from ginko_planner.oqb import (
    ROBUST_CLEARANCE_STEPS, PlanningModel, backproject_sweep, data_extent, nominal_behaviours,
    optimistic_model, plan, step_length, validate_plan)
from helpers.planner_world import FAR, HOME, NOMINAL, run_in_world

INF = math.inf
START = (1.0, 1.0)
ROOM = Box((0.25, 0.25), (9.75, 9.75))  # where the robot's centre can be


def _b(xlo: float, xhi: float, ylo: float, yhi: float) -> Box:
    return Box((xlo, ylo), (xhi, yhi))


def seen_everywhere(model) -> dict[str, list[CharacteristicRegion]]:
    """The model with every region's data_box its box within the room (as if all explored)."""
    out = {}
    for action, regions in model.items():
        out[action] = [CharacteristicRegion(
            r.action, r.id, r.box, r.behaviour, r.data_count, r.support, r.marked_incorrect,
            r.change_mean, r.change_std, r.box.intersect(ROOM)) for r in regions]
    return out


def false_wall_model(world_model) -> dict[str, list[CharacteristicRegion]]:
    """The default world's model with move_up split on y only under obstacle B.

    A blocked band y in [3.85, 3.975] spans all x, learned from data under B (x in
    [5.75, 7.25]) only: the model believes move_up is blocked everywhere at y = 3.9.
    """
    model = seen_everywhere(world_model)
    up, stop, step = (0, 1), (0, 0), (0.0, 0.2)
    pieces = [
        (_b(-INF, 5.75, -INF, 3.85), up), (_b(5.75, 7.25, -INF, 3.75), up),
        (_b(5.75, 7.25, 3.75, 3.85), stop), (_b(7.25, INF, -INF, 3.85), up),
        (_b(-INF, INF, 3.85, 3.975), stop),  # the band
        (_b(-INF, 5.75, 3.975, 9.75), up), (_b(5.75, 7.25, 3.975, 9.75), stop),
        (_b(7.25, INF, 3.975, 9.75), up), (_b(-INF, INF, 9.75, INF), stop)]
    regions = []
    for k, (box, behaviour) in enumerate(pieces):
        data = _b(5.75, 7.25, 3.85, 3.95) if k == 4 else box.intersect(ROOM)
        regions.append(CharacteristicRegion(
            'move_up', 100 + k, box, behaviour, data_count=10, support=10,
            change_mean=step if any(behaviour) else (0.0, 0.0), change_std=(0.0, 0.0),
            data_box=data))
    model['move_up'] = regions
    return model


# -- the false wall ------------------------------------------------------------------------------

def test_a_wall_learned_under_one_obstacle_blocks_every_plan_on_the_model(world_model):
    with pytest.raises(NoPlanError):
        plan(false_wall_model(world_model), START, FAR)
    with pytest.raises(NoPlanError):
        plan(false_wall_model(world_model), START, FAR, optimistic=False)


def test_the_optimistic_plan_goes_up_through_x_1_and_works_in_the_world(world_model,
                                                                         default_world):
    model = false_wall_model(world_model)
    p = plan(model, START, FAR, optimistic=True, nominal=NOMINAL)
    assert p.optimistic and 'optimistic' in p.reason and p.margin > 0.0
    first = p.steps[0]
    assert first.action == 'move_up' and first.oqb.contains(START)
    assert first.next_region.lower[1] > 3.975  # past the band, at x = 1
    assert {'move_up', 'move_right', 'move_down'} <= set(p.actions)
    assert validate_plan(optimistic_model(model, NOMINAL, p.margin), p, START, FAR) == []
    assert run_in_world(default_world(START), p, FAR)
    # the planner node's way: nominal behaviours read off the model itself
    assert nominal_behaviours(model) == NOMINAL
    assert plan(model, START, FAR, optimistic=True).actions == p.actions


def test_the_optimistic_reading_still_trusts_the_wall_where_it_was_seen(world_model):
    model = false_wall_model(world_model)
    margin = 0.2
    om = optimistic_model(model, NOMINAL, margin)
    pm = PlanningModel(om)
    up = {r.id: r for r in om['move_up']}

    def behaviour_at(point):
        (region,) = [r for r in up.values() if _strictly_inside(r.box, point)]
        return region.behaviour

    assert behaviour_at((6.5, 3.9)) == (0, 0)  # under B, where the data are
    assert behaviour_at((5.6, 3.9)) == (0, 0)  # within the margin
    assert behaviour_at((1.0, 3.9)) == (0, 1)  # far from the data: nominal
    assert behaviour_at((9.0, 3.9)) == (0, 1)
    assert behaviour_at((1.0, 9.9)) == (0, 0)  # beyond the extremes ever seen: as learned
    assert behaviour_at((6.5, 5.0)) == (0, 0)  # B itself is seen everywhere
    trusted = up[104]  # the band keeps its id, statistics and data box
    assert trusted.box == _b(5.55, 7.45, 3.85, 3.975) and trusted.data_count == 10
    assert pm.dim == 2 and len(om['move_up']) > len(model['move_up'])
    # where every region's data cover it (the room), nothing changes
    for action in ('move_right', 'move_left', 'move_down'):
        for x in np.linspace(0.3, 9.7, 25):
            for y in np.linspace(0.3, 9.7, 25):
                before = [r.behaviour for r in model[action] if r.box.contains((x, y))]
                after = [r.behaviour for r in om[action] if r.box.contains((x, y))]
                assert set(after) == set(before), (action, x, y)


def test_plan_with_optimistic_returns_the_models_own_plan_when_there_is_one(world_model):
    model = seen_everywhere(world_model)
    plain = plan(model, START, FAR)
    p = plan(model, START, FAR, optimistic=True)
    assert not p.optimistic and p.steps == plain.steps


def test_without_evidence_anywhere_an_exception_is_trusted_nowhere():
    model = {'move_right': [
        CharacteristicRegion('move_right', 0, _b(-INF, 5.0, -INF, INF), (1, 0)),
        CharacteristicRegion('move_right', 1, _b(5.0, INF, -INF, INF), (0, 0))]}
    om = optimistic_model(model, {'move_right': (1, 0)}, 0.2)
    assert data_extent(model) is None
    assert {r.behaviour for r in om['move_right']} == {(1, 0)}
    with pytest.raises(NoPlanError):
        plan(model, (0.0, 0.0), _b(8.0, 9.0, -1.0, 1.0))
    p = plan(model, (0.0, 0.0), _b(8.0, 9.0, -1.0, 1.0), optimistic=True)
    assert p.optimistic and p.actions == ('move_right',)


def test_nominal_behaviours_prefer_the_best_supported_moving_behaviour():
    def r(rid, behaviour, n):
        return CharacteristicRegion('a', rid, Box.everything(2), behaviour, data_count=n)
    # a robot that follows faces gathers more "no change" than free motion
    assert nominal_behaviours({'a': [r(0, (0, 0), 90), r(1, (1, 0), 40), r(2, (1, 0), 30),
                                     r(3, (1, 1), 50)]}) == {'a': (1, 0)}
    assert nominal_behaviours({'a': [r(0, (0, 0), 5), r(1, (1, 0), 0)]}) == {'a': (0, 0)}
    assert nominal_behaviours({'a': [r(0, (0, 0), 3)]}) == {'a': (0, 0)}
    assert nominal_behaviours({'a': [r(0, (0, -1), 0), r(1, (1, 0), 0)]}) == {'a': (0, -1)}


def test_step_length_is_the_nominal_regions_mean_step(world_model):
    assert step_length(world_model, NOMINAL) == pytest.approx(0.2)
    assert step_length({'a': [CharacteristicRegion('a', 0, Box.everything(1), (1,))]},
                       {'a': (1,)}) == 0.0


def test_bad_margins_are_refused(world_model):
    for margin in (-0.1, math.nan, math.inf):
        with pytest.raises(Exception, match='margin'):
            optimistic_model(world_model, NOMINAL, margin)


# -- clearance -------------------------------------------------------------------------------

def test_a_sweep_past_an_obstruction_keeps_its_clearance():
    goal = Box((8.0, 0.0), (9.0, 10.0))
    model = {'move_right': [
        CharacteristicRegion('move_right', 0, _b(-INF, 5.0, -INF, INF), (1, 0)),
        CharacteristicRegion('move_right', 1, _b(5.0, 6.0, -INF, 4.0), (0, 0)),
        CharacteristicRegion('move_right', 2, _b(5.0, 6.0, 4.0, INF), (1, 0)),
        CharacteristicRegion('move_right', 3, _b(6.0, INF, -INF, INF), (1, 0))]}
    plain = backproject_sweep(goal, model, 'move_right', (1, 0))
    clear = backproject_sweep(goal, model, 'move_right', (1, 0), clearance=0.5)
    assert Box((6.0, 0.0), (9.0, 10.0)) in plain and Box((6.0, 0.0), (9.0, 10.0)) in clear
    assert Box((-INF, 4.0), (9.0, 10.0)) in plain
    assert Box((-INF, 4.5), (9.0, 10.0)) in clear
    p = plan(model, (0.0, 4.2), goal)
    assert p.actions == ('move_right',) and p.clearance == 0.0
    with pytest.raises(NoPlanError):
        plan(model, (0.0, 4.2), goal, clearance=0.5)  # too close to the wall's corner
    p = plan(model, (0.0, 4.7), goal, clearance=0.5)
    assert p.clearance == 0.5 and validate_plan(model, p, (0.0, 4.7), goal) == []


def test_clearance_none_is_a_few_steps(world_model):
    p = plan(seen_everywhere(world_model), START, FAR, clearance=None)
    assert p.clearance == pytest.approx(ROBUST_CLEARANCE_STEPS * 0.2)
    assert validate_plan(world_model, p, START, FAR) == []
    with pytest.raises(Exception, match='clearance'):
        plan(world_model, START, FAR, clearance=-1.0)


# -- the optimistic model is still a partition -------------------------------------------------

def _strictly_inside(box: Box, point) -> bool:
    return all(lo < v < hi for lo, v, hi in zip(box.lower, point, box.upper))


def _random_model(rng: np.random.Generator, dim: int, nominal: tuple[int, ...]):
    """A PLS-like partition: random axis splits of all space, leaves with random behaviours
    and random data boxes inside [0, 10]^dim (or none)."""
    choices = [nominal, (0,) * dim, tuple(-v for v in nominal)]
    leaves = []

    def grow(lower, upper, depth):
        if depth == 0 or rng.random() < 0.25:
            leaves.append(Box(tuple(lower), tuple(upper)))
            return
        j = int(rng.integers(dim))
        lo = max(lower[j], 0.0)
        hi = min(upper[j], 10.0)
        if hi - lo < 0.5:
            leaves.append(Box(tuple(lower), tuple(upper)))
            return
        t = float(rng.uniform(lo + 0.1, hi - 0.1))
        left_upper, right_lower = list(upper), list(lower)
        left_upper[j] = t
        right_lower[j] = float(np.nextafter(t, INF))
        grow(lower, left_upper, depth - 1)
        grow(right_lower, upper, depth - 1)

    grow([-INF] * dim, [INF] * dim, 5)
    regions = []
    for k, box in enumerate(leaves):
        behaviour = choices[int(rng.integers(len(choices)))]
        data_box = None
        area = box.intersect(Box((0.0,) * dim, (10.0,) * dim))
        if area is not None and rng.random() < 0.8:
            a = rng.uniform(area.lower, area.upper)
            b = rng.uniform(area.lower, area.upper)
            data_box = Box(tuple(np.minimum(a, b)), tuple(np.maximum(a, b)))
        regions.append(CharacteristicRegion('a', k, box, behaviour, data_count=5, support=5,
                                            data_box=data_box))
    return {'a': regions}


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), dim=st.integers(1, 3),
       margin=st.sampled_from([0.0, 0.2, 1.0, 3.0]))
def test_the_optimistic_model_is_a_partition_with_the_promised_behaviours(seed, dim, margin):
    rng = np.random.default_rng(seed)
    nominal = tuple(1 if i == 0 else 0 for i in range(dim))
    model = _random_model(rng, dim, nominal)
    extent = data_extent(model)
    om = optimistic_model(model, {'a': nominal}, margin)
    ids = [r.id for r in om['a']]
    assert len(set(ids)) == len(ids)
    assert min(ids) >= 0 and set(r.id for r in model['a']) >= set(
        r.id for r in om['a'] if r.data_count)
    points = rng.uniform(-3.0, 13.0, (300, dim))
    # also the corners of every finite region: on faces, where regions meet
    corners = [r.box.lower for r in om['a'] if all(map(math.isfinite, r.box.lower))]
    for point in list(map(tuple, points)) + corners:
        holding = [r for r in om['a'] if r.box.contains(point)]
        assert holding, f'{point} lies in no region'
        inside = [r for r in holding if _strictly_inside(r.box, point)]
        assert len(inside) <= 1, f'{point} lies inside {len(inside)} regions'
        if point in corners or not inside:
            continue
        (original,) = [r for r in model['a'] if r.box.contains(point)]
        got = inside[0].behaviour
        if original.behaviour == nominal:
            assert got == nominal
            continue
        data = original.data_box
        near = data is not None and all(
            lo - margin <= v <= hi + margin for lo, v, hi in zip(data.lower, point, data.upper))
        unknown = extent is None or extent.contains(point)  # no data at all: all unknown
        if near:
            assert got == original.behaviour
        elif unknown:
            assert got == nominal
        else:
            assert got == original.behaviour


# -- navigation ----------------------------------------------------------------------------

class FrozenLearner:
    """A learner that learns nothing: its model stays the false-wall model."""

    def __init__(self, model) -> None:
        self._model = model
        self.observed = 0
        self.version = 0

    def observe(self, before, action, after) -> None:
        self.observed += 1

    def model(self):
        return self._model


def test_navigator_plans_optimistically_when_the_model_has_no_plan(world_model, default_world):
    world = default_world(START)
    learner = FrozenLearner(false_wall_model(world_model))
    result = Navigator(world.step, learner, seed=1).navigate(START, FAR)
    assert result.success, result.message
    assert result.optimistic_plans >= 1 and result.explore_steps == 0
    assert learner.observed == result.steps_taken


def test_navigator_without_optimism_explores_as_the_paper_does(world_model, default_world):
    world = default_world(START)
    learner = FrozenLearner(false_wall_model(world_model))
    limits = NavigationLimits(max_steps=200, max_explore_steps=50)
    result = Navigator(world.step, learner, seed=1, limits=limits,
                       optimistic=False).navigate(START, FAR)
    assert result.optimistic_plans == 0 and result.explore_steps > 0
    assert result.steps_taken <= 200


def test_navigator_refuses_bad_optimism_options():
    with pytest.raises(Exception, match='optimistic_margin'):
        Navigator(lambda a: (0.0,), FrozenLearner({}), optimistic_margin=-1.0)
    with pytest.raises(Exception, match='clearance'):
        Navigator(lambda a: (0.0,), FrozenLearner({}), clearance=math.nan)


# -- three trips in the pymunk world with the real region memory ------------------------------

def _execute_in_pymunk(p, goal: Box, limit: int = 500) -> bool:
    """Each step's action until its next region is entered, as the graph test does."""
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    sim = Simulator(load_world('default'))
    x = tuple(sim.reset(list(START)).tolist())
    for step in p.steps:
        for _ in range(limit):
            if step.next_region.contains(x) or goal.contains(x):
                break
            new = tuple(sim.step(step.action).tolist())
            if new == x:
                return False  # blocked: not valid in the real world
            x = new
        else:
            return False
    return goal.contains(x)


class _NodeLearner:
    """The memory as the planner node sees the learner: no nominal(), a version."""

    def __init__(self, memory) -> None:
        self._memory = memory

    def observe(self, before, action, after) -> None:
        self._memory.observe(before, action, after)

    def model(self):
        return self._memory.model()

    @property
    def version(self) -> int:
        return self._memory.version


def _three_trips(seed: int):
    from ginko_learner.initial_model import default_initial_model_path as default_initial_model
    from ginko_learner.replay import memory_from_parameters
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    sim = Simulator(load_world('default'))
    memory = memory_from_parameters({'initial_model': default_initial_model()})
    config = tuple(sim.configuration().tolist())
    results = []
    for i, goal in enumerate((FAR, HOME, FAR)):
        navigator = Navigator(lambda a: tuple(sim.step(a).tolist()), _NodeLearner(memory),
                              seed=seed * 10 + i + 1)
        results.append(navigator.navigate(config, goal))
        config = results[-1].final_configuration
    return memory, results


def _final_plan_ok(memory) -> tuple[bool, str]:
    """/ginko/plan from (1, 1) as the planner node makes it: the model's own plan with a few
    steps of clearance, or the optimistic one when the model has none."""
    try:
        p = plan(memory.model(), START, FAR, optimistic=True, clearance=None)
    except NoPlanError as err:
        return False, str(err)
    ok = {'move_up', 'move_right', 'move_down'} <= set(p.actions) and _execute_in_pymunk(p, FAR)
    return ok, f'{p.actions} optimistic={p.optimistic}'


@pytest.mark.slow
@pytest.mark.parametrize('seed', range(8))
def test_three_trips_in_the_pymunk_world_leave_a_plan_valid_in_it(seed):
    import pymunk  # noqa: F401  (pinned: a missing pymunk fails the test)
    memory, results = _three_trips(seed)
    assert [r.success for r in results] == [True] * 3, [r.message for r in results]
    assert FAR.contains(results[-1].final_configuration)
    ok, what = _final_plan_ok(memory)
    assert ok, what


@pytest.mark.slow
def test_three_trips_leave_a_valid_plan_for_most_seeds():
    """Measured: 22 of seeds 0..23 (45 of 0..47); the paper's loop without optimism and
    clearance: 3 of 24. The rest believe in a gap no trip tested (under A, say)."""
    import pymunk  # noqa: F401  (pinned: a missing pymunk fails the test)
    good = trips = 0
    for seed in range(24):
        memory, results = _three_trips(seed)
        trips += all(r.success for r in results)
        good += _final_plan_ok(memory)[0]
    assert trips == 24
    assert good >= 20
