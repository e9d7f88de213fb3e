"""The navigation loop in an exact stand-in of the default world: learning on the way."""
from __future__ import annotations

import math

import pytest

from ginko_learner.errors import InvalidParameterError
from ginko_planner.errors import InvalidStartError
from ginko_planner.navigation import (
    AssistanceRequest, NavigationFeedback, NavigationLimits, Navigator, Phase, navigate)
from ginko_planner.oqb import plan, validate_plan
from helpers.planner_world import FAR, HOME, NOMINAL, run_in_world


def three_trips(world, learner, seed: int, **options):
    navigator = Navigator(world.step, learner, seed=seed, **options)
    return [navigator.navigate(world.config, goal) for goal in (FAR, HOME, FAR)]


def check_learned_the_way(results, learner, default_world, *, block: bool = False,
                          in_world: bool = True) -> None:
    """Three successful trips, and a plan from (1, 1) on the learned model that goes around.

    ``in_world``: the plan must also work in the exact world as it stands, without patches or
    learning (the stand-in tree learner places some boundaries one step off a face, so its
    plans may still need the monitors).
    """
    assert [r.success for r in results] == [True, True, True], [r.message for r in results]
    assert FAR.contains(results[-1].final_configuration)
    p = plan(learner.model(), (1.0, 1.0), FAR)
    assert validate_plan(learner.model(), p, (1.0, 1.0), FAR) == []
    assert {'move_up', 'move_right', 'move_down'} <= set(p.actions), p.actions
    if in_world:
        assert run_in_world(default_world((1.0, 1.0), block=block), p, FAR)


@pytest.mark.parametrize('seed', [0, 1])
def test_navigation_learns_its_way_around_both_obstacles_with_a_tree_learner(
        default_world, tree_learner, seed):
    world, learner = default_world((1.0, 1.0)), tree_learner()
    results = three_trips(world, learner, seed)
    check_learned_the_way(results, learner, default_world, in_world=False)
    # the first plan is the inadequate model's straight line; it fails and is learned from
    assert results[0].plans[0] == 2 and results[0].replans >= 1
    assert learner.observed == sum(r.steps_taken for r in results)  # every step is learned


@pytest.mark.parametrize('block', [False, True])
@pytest.mark.parametrize('seed', [0, 3])
def test_navigation_learns_its_way_with_the_real_region_memory(default_world, block, seed):
    from ginko_learner import memory
    learner = memory.RegionMemory(['x', 'y'], NOMINAL)
    world = default_world((1.0, 1.0), block=block)
    results = three_trips(world, learner, seed)
    check_learned_the_way(results, learner, default_world, block=block)
    assert learner.experiences == sum(r.steps_taken for r in results)
    assert sum(r.relearns for r in results) >= 1  # failed plans asked for a repartition


def test_navigation_with_expected_steps_cost_also_learns_its_way(default_world, tree_learner):
    world, learner = default_world((1.0, 1.0)), tree_learner()
    check_learned_the_way(three_trips(world, learner, 2, cost='expected_steps'), learner,
                          default_world, in_world=False)


def test_navigation_is_deterministic_for_a_seed(default_world, tree_learner):
    a = three_trips(default_world((1.0, 1.0)), tree_learner(), 5)
    b = three_trips(default_world((1.0, 1.0)), tree_learner(), 5)
    assert a == b


def test_navigation_from_inside_the_goal_takes_no_step(default_world, tree_learner):
    world = default_world((9.0, 9.0))
    result = navigate(world.step, tree_learner(), world.config, FAR)
    assert result.success and result.steps_taken == 0 and result.plans == ()


def test_navigation_stops_at_the_step_limit(default_world, tree_learner):
    world = default_world((1.0, 1.0))
    result = navigate(world.step, tree_learner(), world.config, FAR,
                      limits=NavigationLimits(max_steps=5))
    assert not result.success and result.steps_taken == 5
    assert result.message.startswith('step limit 5 reached')


def test_navigation_can_be_cancelled(default_world, tree_learner):
    world = default_world((1.0, 1.0))
    seen: list[NavigationFeedback] = []
    result = navigate(world.step, tree_learner(), world.config, FAR,
                      feedback=seen.append, cancelled=lambda: len(seen) >= 7)
    assert not result.success and result.message.startswith('cancelled after 7 steps')


def test_feedback_reports_every_step_with_its_phase(default_world, tree_learner):
    world = default_world((1.0, 1.0))
    seen: list[NavigationFeedback] = []
    result = navigate(world.step, tree_learner(), world.config, FAR, feedback=seen.append)
    assert result.success and len(seen) == result.steps_taken
    assert [f.steps_taken for f in seen] == list(range(1, len(seen) + 1))
    assert seen[0].phase is Phase.EXECUTING and seen[0].action == 'move_up'
    assert {f.phase for f in seen} == {Phase.EXECUTING, Phase.EXPLORING}
    assert seen[-1].configuration == result.final_configuration


def test_navigation_asks_for_assistance_and_learns_from_the_answer(default_world, tree_learner):
    # GINKO is told move_up does nothing: no plan leads up, so it asks
    learner = tree_learner(dict(NOMINAL, move_up=(0, 0)))
    world = default_world((1.0, 1.0))
    requests: list[AssistanceRequest] = []

    def assist(request: AssistanceRequest) -> list[str]:
        requests.append(request)
        return ['move_up'] * 10 + ['not_an_action']

    result = navigate(world.step, learner, world.config, FAR, ask_assistance=assist)
    assert result.success, result.message
    first = requests[0]
    assert first.configuration == (1.0, 1.0) and first.goal == FAR
    assert first.actions == ('move_down', 'move_left', 'move_right', 'move_up')
    assert first.reason.startswith('no plan')
    assert result.explore_steps >= 10
    assert any(r.behaviour == (0, 1) for r in learner.model()['move_up'])


def test_empty_assistance_answer_falls_back_to_exploring(default_world, tree_learner):
    learner = tree_learner(dict(NOMINAL, move_up=(0, 0)))
    world = default_world((1.0, 1.0))
    asked = []
    result = navigate(world.step, learner, world.config, FAR,
                      ask_assistance=lambda r: asked.append(r) or None, seed=1)
    assert asked and result.success, result.message


def test_navigation_rejects_bad_inputs(default_world, tree_learner):
    world = default_world((1.0, 1.0))
    with pytest.raises(InvalidStartError):
        navigate(world.step, tree_learner(), (math.nan, 1.0), FAR)
    with pytest.raises(InvalidParameterError):
        NavigationLimits(max_steps=0)
    with pytest.raises(InvalidParameterError):
        Navigator(world.step, tree_learner(), cost='fast')
    with pytest.raises(InvalidParameterError):
        Navigator(world.step, tree_learner(), probe_share=2.0)


def test_every_plan_told_leads_into_the_goal_a_patched_one_as_spliced(default_world):
    """on_plan hears the plan executed: after a patch the plan with the patch spliced in (the
    planner node latches it as the next revision, which the monitor node follows)."""
    memory = pytest.importorskip('ginko_learner.memory')
    from ginko_planner.parameters import NavigationParameters
    told = []
    world = default_world((1.0, 1.0))
    learner = memory.RegionMemory(['x', 'y'], NOMINAL, t_alpha=1.0,
                                  split_ranking='dissimilarity')
    options = NavigationParameters(oqb='paper', optimistic=False, probe_share=0.0,
                                   novelty=0.0, follow_obstacles=False,
                                   max_hold=10).navigator_options()
    navigator = Navigator(world.step, learner, seed=2, limits=NavigationLimits(max_steps=400),
                          on_plan=lambda p, target: told.append((p, target)), **options)
    result = navigator.navigate(world.config, FAR)
    assert result.patch_plans >= 1
    assert len(told) == len(result.plans) + result.patch_plans
    assert all(target == FAR for _, target in told)
    assert all(p.steps[-1].next_region == FAR for p, _ in told if p.steps)


def test_without_obstacle_following_a_stalled_step_is_replanned_at_once(default_world,
                                                                        tree_learner):
    def exploring_before_the_second_plan(**options) -> int:
        world, phases, marks = default_world((1.0, 1.0)), [], []
        navigate(world.step, tree_learner(), world.config, FAR, seed=0,
                 feedback=lambda fb: phases.append(fb.phase),
                 on_plan=lambda p, target: marks.append(len(phases)), **options)
        assert len(marks) >= 2
        return sum(ph is Phase.EXPLORING for ph in phases[marks[0]:marks[1]])

    assert exploring_before_the_second_plan() > 0  # slid along the obstacle first
    assert exploring_before_the_second_plan(follow_obstacles=False) == 0
