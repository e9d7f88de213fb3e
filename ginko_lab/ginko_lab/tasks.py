"""Navigation tasks offline: plans checked in the pure simulator, and the planner's own loop.

:func:`check_tasks` is the offline plan check: plan with OQBs on a model, then execute each plan
step's action in the pure simulator until its next region is entered; a robot that stops making
progress, leaves the step's OQB or runs out of steps fails (or, ``reactive=True``, gets a patch
plan to the step's next region, as the reactive monitor does). The model is not changed.
:func:`navigate_tasks` runs the planner node's navigation loop (``Navigator``: plans, reactive
monitoring, relearning, exploration) in the pure simulator, learning on the way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from ginko_lab.errors import LabError
from ginko_lab.runs import Run

if TYPE_CHECKING:  # the planner is imported when a task is checked
    from ginko_planner.oqb.search import Cost

__all__ = ['DEFAULT_TASKS', 'DETOUR_TASKS', 'TaskCheck', 'check_tasks', 'execute_task',
           'navigate_tasks', 'position_axes', 'task_list', 'task_summary']

#: A navigation task: (goal lower bounds, goal upper bounds).
Task = tuple[tuple[Any, ...], tuple[Any, ...]]
DEFAULT_TASKS = (((8.0, 8.0), (9.5, 9.5)), ((0.5, 0.5), (1.5, 1.5)), ((8.0, 8.0), (9.5, 9.5)),
                 ((4.5, 0.5), (5.5, 1.5)), ((1.0, 8.0), (2.0, 9.0)), ((0.5, 0.5), (1.5, 1.5)))
"""The navigation tasks of ``scripts/ginko run`` (and of the ablation's cells) in the default
world, also the offline check's for a run without summary.json: the far corner needs going
around both obstacles."""
# More tasks of the default geometry whose straight route is blocked by obstacle A or B, so
# that the offline check has enough of them to tell 95 % from 80 %.
DETOUR_TASKS = (((8.0, 0.5), (9.5, 2.0)), ((1.0, 1.0), (2.0, 2.0)), ((4.5, 8.0), (5.5, 9.5)),
                ((8.0, 8.0), (9.5, 9.5)), ((4.5, 0.5), (5.5, 1.5)), ((8.0, 5.0), (9.5, 6.5)),
                ((0.5, 4.0), (2.0, 5.5)), ((4.5, 4.0), (5.5, 5.0)), ((8.0, 0.5), (9.5, 2.0)),
                ((1.0, 8.0), (2.0, 9.0)))


@dataclass
class TaskCheck:
    """One navigation task executed offline on a fixed model."""

    start: tuple[float, ...]
    goal_lower: tuple[float, ...]
    goal_upper: tuple[float, ...]
    planned: bool
    success: bool
    plan_steps: int = 0
    """Steps of the first plan (monitored actions)."""
    expected_steps: float = 0.0
    """Action steps the first plan expects (from the regions' mean change; 0 if unknown)."""
    action_steps: int = 0
    """Action steps executed."""
    patch_plans: int = 0
    replans: int = 0
    """Plans after the first (the navigation loop's; 0 in the fixed-model check)."""
    explore_steps: int = 0
    """Action steps spent exploring (the navigation loop's; 0 in the fixed-model check)."""
    message: str = ''
    path: list[Any] = field(default_factory=list)
    """Positions visited (true positions of the simulated robot)."""

    def as_dict(self) -> dict[str, Any]:
        d = {k: v for k, v in self.__dict__.items() if k != 'path'}
        d['start'] = list(self.start)
        d['goal_lower'] = list(self.goal_lower)
        d['goal_upper'] = list(self.goal_upper)
        return d


def task_list(run: Run, *, detours: bool = True) -> list[Task]:
    """The run's navigation tasks (summary.json, else `run`'s), plus the detour set."""
    tasks: list[Task] = []
    for t in (run.summary or {}).get('tasks') or []:
        try:
            tasks.append((tuple(float(v) for v in t['goal_lower']),
                          tuple(float(v) for v in t['goal_upper'])))
        except (KeyError, TypeError, ValueError):
            continue
    if not tasks:
        tasks = [(tuple(lo), tuple(hi)) for lo, hi in DEFAULT_TASKS]
    if detours:
        tasks += [(tuple(lo), tuple(hi)) for lo, hi in DETOUR_TASKS]
    return tasks


def _progress(before: np.ndarray, after: np.ndarray, behaviour: Sequence[int],
              threshold: float) -> bool:
    return any(b and b * (a - c) > threshold for b, c, a in zip(behaviour, before, after))


def execute_task(sim: Any, model: Any, start: Sequence[float], goal: Any, *,
                 cost: Cost = 'steps', reactive: bool = False, max_patches: int = 5,
                 max_steps: int = 2000, stuck_after: int = 5, oqb: str = 'sweep') -> TaskCheck:
    """Plan from ``start`` to ``goal`` on ``model`` and execute the plan in ``sim``.

    Each plan step's action is repeated until its next region is entered. The step fails when
    the robot leaves the step's OQB first, or makes no progress in the expected direction (more
    than a tenth of a step) ``stuck_after`` times in a row; with ``reactive`` a patch plan from
    there to the step's next region replaces it (at most ``max_patches`` times).
    """
    from ginko_planner.errors import PlanningError
    from ginko_planner.oqb import plan as make_plan
    config = sim.reset(start)
    check = TaskCheck(tuple(float(v) for v in start), goal.lower, goal.upper, False, False)
    check.path.append(sim.position)
    try:
        current = make_plan(model, config, goal, cost=cost,
                            oqb=oqb)  # type: ignore[arg-type]  # an OqbMode name
    except PlanningError as err:
        check.message = f'no plan: {err}'
        return check
    check.planned = True
    check.plan_steps = len(current.steps)
    check.expected_steps = float(current.expected_steps)
    threshold = 0.1 * sim.step_size
    index = 0
    while index < len(current.steps):
        step = current.steps[index]
        stuck = 0
        failure = ''
        while not step.next_region.contains(tuple(config)):
            if goal.contains(tuple(config)):
                break
            if not step.oqb.contains(tuple(config)):
                failure = f'left the OQB of step {index} ({step.action})'
            elif stuck >= stuck_after:
                failure = f'blocked in step {index} ({step.action})'
            elif check.action_steps >= max_steps:
                check.message = f'step limit {max_steps} reached'
                return check
            if failure:
                break
            before = config
            config = sim.step(step.action)
            check.action_steps += 1
            check.path.append(sim.position)
            stuck = 0 if _progress(before, config, step.expected_behaviour, threshold) \
                else stuck + 1
        if goal.contains(tuple(config)):
            break
        if failure:
            if not reactive or check.patch_plans >= max_patches:
                check.message = failure
                return check
            try:
                patch = make_plan(model, config, step.next_region, cost=cost,
                                  oqb=oqb)  # type: ignore[arg-type]  # an OqbMode
            except PlanningError as err:
                check.message = f'{failure}; no patch plan: {err}'
                return check
            check.patch_plans += 1
            current = current.with_patch(index, patch) if patch.steps else current
            index = 0 if patch.steps else index + 1
            continue
        index += 1
    check.success = bool(goal.contains(tuple(config)))
    check.message = 'reached the goal' if check.success else 'plan ended outside the goal'
    return check


def check_tasks(model: Any, world_name: str, tasks: Sequence[Task], *,
                seed: int = 0, cost: Cost = 'steps', reactive: bool = False,
                oqb: str = 'sweep') -> list[TaskCheck]:
    """Every task from the centre of the previous task's goal (the first from the start), with
    plans of the ``oqb`` reading (a profile's: ``sweep`` by default, ``paper``)."""
    from ginko_planner.oqb import PlanningModel
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    planning = PlanningModel(model)
    dim = planning.dim
    out = []
    start: tuple[float, ...] = tuple(world.start)
    axes = position_axes(world)
    for lower, upper in tasks:
        goal = _goal(lower, upper, dim, axes)
        if goal.dim != dim or len(world.sensors) != dim:
            raise LabError(f'task goal {lower}..{upper} has {goal.dim} dimensions; the '
                               f'model has {dim} sensors')
        out.append(execute_task(sim, planning, start, goal, cost=cost, reactive=reactive,
                                oqb=oqb))
        start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
    return out


def _goal(lower: Sequence[float], upper: Sequence[float], dim: int,
          axes: Sequence[int]) -> Any:
    """A task's goal box: one bound per sensor as given, or bounds on (x, y) alone with every
    other sensor unbounded."""
    from ginko_planner.oqb import goal_box
    if len(lower) == 2 and dim != 2:
        lo, hi = [-math.inf] * dim, [math.inf] * dim
        for k, i in enumerate(axes):
            lo[i], hi[i] = lower[k], upper[k]
        return goal_box(lo, hi)
    return goal_box(lower, upper)


def position_axes(world: Any) -> tuple[int, int]:
    """Indices of the x and y position sensors in the world's configuration."""
    x = next(i for i, s in enumerate(world.sensors) if s.kind == 'position' and s.axis == 0)
    y = next(i for i, s in enumerate(world.sensors) if s.kind == 'position' and s.axis == 1)
    return x, y


def navigate_tasks(memory: Any, world_name: str, tasks: Sequence[Task], *,
                   seed: int = 0, cost: Cost = 'steps',
                   planner: Optional[dict[str, Any]] = None) -> Optional[list[TaskCheck]]:
    """The tasks by the planner's navigation loop in the pure simulator, learning on the way.

    ``ginko_planner.navigation.Navigator`` (what the planner node runs) on a copy of
    ``memory``: plans, reactive monitoring, relearning and exploration, every step learned, the
    model carried from task to task as in a live run; ``planner``: the planner node's
    parameters (a profile's: ``ginko_planner.parameters``). None when the loop is not installed.
    """
    import copy
    try:
        from ginko_planner.navigation import Navigator
    except ImportError:
        return None
    from ginko_learner.errors import GinkoError
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world
    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    learner = copy.deepcopy(memory)
    path: list[Any] = []

    def world_step(action: str) -> list[float]:
        config = sim.step(action).tolist()
        path.append(sim.position)
        return config

    from ginko_planner.parameters import NavigationParameters
    options = NavigationParameters.from_mapping(planner or {}).navigator_options()
    navigator = Navigator(world_step, learner, cost=cost, seed=seed, **options)
    out = []
    start: tuple[float, ...] = tuple(world.start)
    axes = position_axes(world)
    dim = len(world.sensors)
    for lower, upper in tasks:
        goal = _goal(lower, upper, dim, axes)
        config = sim.reset(start)
        path = [sim.position]
        try:
            result = navigator.navigate(config.tolist(), goal)
        except GinkoError as err:  # a task the loop refuses counts as failed
            out.append(TaskCheck(tuple(start), goal.lower, goal.upper, False, False,
                                 message=f'navigation refused: {err}', path=path))
            start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
            continue
        plans = list(getattr(result, 'plans', ()) or ())
        out.append(TaskCheck(tuple(start), goal.lower, goal.upper, bool(plans), result.success,
                             plan_steps=int(plans[0]) if plans else 0,
                             action_steps=int(result.steps_taken),
                             patch_plans=int(result.patch_plans),
                             replans=int(result.replans),
                             explore_steps=int(result.explore_steps), message=result.message,
                             path=path))
        start = tuple(0.5 * (a + b) for a, b in zip(lower, upper))
    return out


def task_summary(checks: Sequence[TaskCheck]) -> dict[str, Any]:
    """Success rate, mean plan length, action steps, patch plans, replans and exploration.

    ``mean_action_steps`` is over every task (a failed task counts the steps it took before
    it stopped), so two arms on the same tasks compare like for like;
    ``mean_action_steps_succeeded`` only over the tasks that reached their goal.
    """
    n = len(checks)
    ok = [c for c in checks if c.success]
    planned = [c for c in checks if c.planned]
    return {
        'tasks': n, 'planned': len(planned), 'succeeded': len(ok),
        'success_rate': len(ok) / n if n else None,
        'mean_plan_steps': (float(np.mean([c.plan_steps for c in planned])) if planned
                            else None),
        'mean_expected_steps': (float(np.mean([c.expected_steps for c in planned]))
                                if planned else None),
        'mean_action_steps_succeeded': (float(np.mean([c.action_steps for c in ok])) if ok
                                        else None),
        'mean_action_steps': (float(np.mean([c.action_steps for c in checks])) if n
                              else None),
        'patch_plans': int(sum(c.patch_plans for c in checks)),
        'replans': int(sum(c.replans for c in checks)),
        'explore_steps': int(sum(c.explore_steps for c in checks)),
    }
