"""The navigation loop: plan, execute as monitored actions, learn from every step, explore.

"GINKO's learning is driven by its attempts to perform tasks": every step the robot takes, while
executing a plan or exploring, goes to the learner. The loop plans on the current model
(``oqb.plan``), runs the plan under a ``ReactiveMonitor`` (patch plans on premature exits, a
stall check when the world blocks an action the model believed free), and re-plans on the
updated model after a failure. When the model has no plan, the loop plans on its optimistic
reading (``Navigator(optimistic=True)``, the default; ``ginko_planner.oqb.optimistic_model``):
every learned exception to an action's nominal behaviour holds only near the data it was learned
from, and the nominal behaviour elsewhere. Executing that plan tests the beliefs the model has no
evidence for (a wall generalised across unexplored space, say): where the world agrees the robot
gets through and the learner sees the misclassified data; where it does not, the step stalls and
is learned from like any other. Patch plans fall back the same way. Measured in the pymunk
default world over three trips (far, home, far) for 48 seeds: every trip succeeds either way,
in 909 steps on average instead of 1194, and the learned model has a plan from (1, 1) valid in
the world for 20 seeds instead of 9. When a step stalls (the world blocked an action the model
believed free) it first follows the obstacle: it slides along it, trying the blocked action at
every step, so that the learner sees the whole face and its end rather than one point (PLS needs
a few distinct data to split, and a gap believed in at an untried place is tested). When no
plan exists even optimistically, or plans keep failing, it explores: it asks a human for
actions to try if it can, else wanders (random actions held for random durations) with probes of
the actions the model says move toward the goal, each followed along what blocks it. Then it
plans again, within limits.

The loop is pure: the world and the learner come in as callables and protocols (the planner
node passes ROS clients, tests pass an exact geometric world and a learner), and it builds
nothing itself. It never imports rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidParameterError
from ginko_learner.regions import Behaviour, Model
from ginko_monitor.explorer import Wanderer
from ginko_monitor.monitors import FailureCause, MonitorEvent, ReactiveMonitor
from ginko_planner.errors import InvalidStartError, NoPlanError
from ginko_planner.oqb import (
    COSTS, DEFAULT_MAX_DEPTH, OQB_MODES, Cost, OqbMode, Plan, PlanningModel, plan)

NominalSource = Mapping[str, Behaviour] | Callable[[str], Behaviour]


class Learner(Protocol):
    """What navigation needs of the learner (``ginko_learner.memory.RegionMemory`` fits)."""

    def observe(self, before: Sequence[float], action: str, after: Sequence[float]) -> object:
        """Learn from one executed action."""

    def model(self) -> Model:
        """Each action's current characteristic regions."""


WorldStep = Callable[[str], Sequence[float]]
"""Executes one action step in the world and returns the new configuration."""

PlanListener = Callable[[Plan, Box], None]
"""Told of every plan the loop executes, with the goal it leads into: each new plan, and after a
patch the plan with the patch spliced in (the reactive monitor's, ``Plan.with_patch``): the
planner node latches it on /ginko/active_plan, a patched plan as the next revision, which the
monitor node follows."""


class Phase(str, Enum):
    """What the loop is doing (values match the NavigateToRegion feedback's ``phase``)."""

    PLANNING = 'planning'
    EXECUTING = 'executing'
    EXPLORING = 'exploring'
    WAITING_FOR_ASSISTANCE = 'waiting_for_assistance'


@dataclass(frozen=True)
class NavigationLimits:
    """Bounds on one navigation task, so that it always ends.

    Attributes:
        max_steps: most action steps in all (executing and exploring).
        max_replans: most plans after the first plus patch plans.
        max_explore_steps: most steps of one exploration.
        failures_before_explore: failed plans in a row before exploring (re-planning on the
            updated model comes first: often the failure itself taught what was needed).
    """

    max_steps: int = 4000
    max_replans: int = 400
    max_explore_steps: int = 150
    failures_before_explore: int = 3

    def __post_init__(self) -> None:
        for name in ('max_steps', 'max_replans', 'max_explore_steps',
                     'failures_before_explore'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise InvalidParameterError(f'{name} must be an integer >= 1, got {value!r}')


@dataclass(frozen=True)
class NavigationFeedback:
    """Progress after one action step (the NavigateToRegion action's feedback)."""

    configuration: tuple[float, ...]
    plan_index: int
    plan_length: int
    action: str
    steps_taken: int
    patch_plans: int
    phase: Phase


@dataclass(frozen=True)
class AssistanceRequest:
    """GINKO asks a human for actions to try (ginko_msgs/AssistanceRequest)."""

    configuration: tuple[float, ...]
    goal: Box
    actions: tuple[str, ...]
    reason: str


@dataclass(frozen=True)
class NavigationResult:
    """How a navigation task ended (the NavigateToRegion action's result).

    Attributes:
        success: whether the configuration ended in the goal.
        message: why it ended.
        steps_taken: action steps in all.
        patch_plans: patch plans spliced in by the reactive monitor.
        relearns: repartitions asked of the learner after failed plans.
        replans: plans made after the first one.
        explore_steps: steps spent exploring.
        final_configuration: where the robot ended.
        plans: length of every plan executed, in order (patches not included).
        optimistic_plans: plans and patch plans made on the optimistic reading of the model.
    """

    success: bool
    message: str
    steps_taken: int
    patch_plans: int
    relearns: int
    replans: int
    explore_steps: int
    final_configuration: tuple[float, ...]
    plans: tuple[int, ...] = field(default=())
    optimistic_plans: int = 0


class _Stop(Exception):
    """Ends the loop from deep inside (limit reached, cancelled, goal reached exploring)."""

    def __init__(self, success: bool, message: str) -> None:
        super().__init__(message)
        self.success = success
        self.message = message


class Navigator:
    """Plans, executes monitored actions, learns from every step and explores when stuck.

    Args:
        world_step: executes one action step, returns the new configuration.
        learner: observes every step and provides the current model.
        limits: bounds on each task.
        cost: plan cost (ours; the paper names none), ``'steps'`` or ``'expected_steps'``.
        oqb: reading of OQBs for planning (see ``ginko_planner.oqb``).
        max_depth: most steps of a plan.
        seed: seed of the exploration (ignored when ``wanderer`` is given).
        wanderer: the random wander to explore with; by default one over the model's actions.
        max_hold: longest hold of a wander action (for the default wanderer).
        probe_share: share of exploration holds spent probing actions that the model says move
            toward the goal (0 is the paper's pure random wander).
        novelty: the default wanderer's bias toward actions not chosen lately (ours; 0 picks
            uniformly, as the paper's random wander).
        follow_obstacles: after a plan step stalls, slide along what blocked it trying the
            action (ours; False replans at once). ``ginko_planner.parameters`` holds these
            choices' defaults for the node and the lab.
        stall_limit: steps without change that fail a plan step (and end a probe).
        max_patches: most patch plans for one plan before it counts as failed (a patch that
            keeps missing its target is a sign of a wrong model: re-plan, or explore).
        dead_band: largest change per sensor that counts as no change.
        ask_assistance: asked for actions to try when stuck; None or an empty answer: explore.
        feedback: called after every step with the progress.
        cancelled: polled before every step; True cancels the task.
        on_plan: told of every plan and patch plan made, before it is executed.
        optimistic: when the model has no plan (or patch), plan on its optimistic reading and
            execute that before exploring (``plan(..., optimistic=True)``). False is the paper's
            loop: no plan, explore.
        nominal: each action's nominal behaviour for the optimistic reading, as a mapping or a
            function of the action; None: the learner's ``nominal(action)`` if it has one
            (RegionMemory does), else the best-supported moving behaviour of each action
            (``ginko_planner.oqb.nominal_behaviours``).
        optimistic_margin: how far beyond its data a learned exception is trusted at least;
            None: one action step as the model measures it (``ginko_planner.oqb.step_length``).
        clearance: how far plans keep from the sides of obstructions they pass
            (``ginko_planner.oqb.PlanningModel``); None: a few action steps
            (``plan(clearance=None)``). 0, the default, is the paper's OQBs: while learning, a
            plan that skims a boundary tests it, and the monitors recover when it is off.
    """

    def __init__(self, world_step: WorldStep, learner: Learner, *,
                 limits: NavigationLimits | None = None, cost: Cost = 'steps',
                 oqb: OqbMode = 'sweep', max_depth: int = DEFAULT_MAX_DEPTH, seed: int = 0,
                 wanderer: Wanderer | None = None, max_hold: int = 15,
                 probe_share: float = 0.5, novelty: float = 1.0,
                 follow_obstacles: bool = True, stall_limit: int = 3, max_patches: int = 4,
                 dead_band: float = 1e-9,
                 ask_assistance: Callable[[AssistanceRequest], Sequence[str] | None]
                 | None = None,
                 feedback: Callable[[NavigationFeedback], None] | None = None,
                 cancelled: Callable[[], bool] | None = None,
                 on_plan: PlanListener | None = None, optimistic: bool = True,
                 nominal: NominalSource | None = None,
                 optimistic_margin: float | None = None,
                 clearance: float | None = 0.0) -> None:
        if cost not in COSTS:
            raise InvalidParameterError(f'cost must be one of {COSTS}, got {cost!r}')
        if oqb not in OQB_MODES:
            raise InvalidParameterError(f'oqb must be one of {OQB_MODES}, got {oqb!r}')
        if not 0.0 <= probe_share <= 1.0:
            raise InvalidParameterError(f'probe_share must lie in [0, 1], got {probe_share!r}')
        if stall_limit < 1:
            raise InvalidParameterError(f'stall_limit must be >= 1, got {stall_limit!r}')
        if optimistic_margin is not None and not (
                math.isfinite(optimistic_margin) and optimistic_margin >= 0.0):
            raise InvalidParameterError(
                f'optimistic_margin must be a finite number >= 0, got {optimistic_margin!r}')
        self._world_step = world_step
        self._learner = learner
        self.limits = limits if limits is not None else NavigationLimits()
        self.cost = cost
        self.oqb = oqb
        self.max_depth = max_depth
        self._rng = np.random.default_rng(seed)
        self._wanderer = wanderer
        self._max_hold = max_hold
        self._probe_share = probe_share
        if not novelty >= 0.0:
            raise InvalidParameterError(f'novelty must be >= 0, got {novelty!r}')
        self._novelty = float(novelty)
        self._follow_obstacles = bool(follow_obstacles)
        self._stall_limit = stall_limit
        self._max_patches = max_patches
        self._dead_band = dead_band
        self._ask = ask_assistance
        self._feedback = feedback
        self._cancelled = cancelled
        self._on_plan = on_plan
        self._model_cache: tuple[object, PlanningModel] | None = None
        self.optimistic = bool(optimistic)
        self.optimistic_margin = optimistic_margin
        if clearance is not None and not (math.isfinite(clearance) and clearance >= 0.0):
            raise InvalidParameterError(
                f'clearance must be a finite number >= 0, got {clearance!r}')
        self.clearance = clearance
        if nominal is None:
            source = getattr(learner, 'nominal', None)
            nominal = source if callable(source) or isinstance(source, Mapping) else None
        self._nominal_source = nominal
        self._optimistic_plans = 0

    # -- the task ------------------------------------------------------------------------------

    def navigate(self, start: Sequence[float], goal: Box) -> NavigationResult:
        """Bring the robot from ``start`` into ``goal``, learning on the way.

        Raises:
            InvalidStartError: a start with NaN or infinite values.
            InvalidGoalError, DimensionMismatchError: a goal the model cannot use.
        """
        config = tuple(float(v) for v in start)
        if not all(math.isfinite(v) for v in config):
            raise InvalidStartError(f'start configuration {config} has NaN or infinite values')
        if goal.dim != len(config):
            raise DimensionMismatchError(
                f'goal region has {goal.dim} dimensions but the start configuration has '
                f'{len(config)} sensors; expected one bound per sensor')
        self._goal = goal
        self._config = config
        self._steps = 0
        self._patches = 0
        self._relearns = 0
        self._plans: list[int] = []
        self._explore_steps = 0
        self._optimistic_plans = 0
        self._phase = Phase.PLANNING
        self._plan_index = 0
        self._plan_length = 0
        failures = 0
        last_reason = ''
        try:
            while True:
                if goal.contains(self._config):
                    return self._result(True, f'goal reached after {self._steps} steps')
                self._check_limits()
                self._phase = Phase.PLANNING
                try:
                    current = self._plan(self._config, goal)
                except NoPlanError as err:
                    last_reason = f'no plan: {err.reason}'
                    self._explore(last_reason)
                    failures = 0
                    continue
                self._plans.append(len(current))
                ok, message, blocked = self._execute(current)
                if ok:
                    return self._result(True, f'goal reached after {self._steps} steps')
                last_reason = message
                failures += 1
                if blocked is not None and self._follow_obstacles:
                    # learn the extent of what blocked the action, not just one point of it
                    self._phase = Phase.EXPLORING
                    self._follow(blocked, self.limits.max_explore_steps)
                self._relearn()
                if failures >= self.limits.failures_before_explore:
                    self._explore(f'{failures} plans failed in a row; last: {message}')
                    failures = 0
        except _Stop as stop:
            message = stop.message if stop.success or not last_reason else \
                f'{stop.message} (last problem: {last_reason})'
            return self._result(stop.success, message)

    # -- planning and execution ----------------------------------------------------------------

    def _planning_model(self) -> PlanningModel:
        """The current model as a PlanningModel, rebuilt only when the learner's version moves."""
        model = self._learner.model()
        version = getattr(self._learner, 'version', None)
        key = (version,) if version is not None else (id(model),)
        if self._model_cache is not None and self._model_cache[0] == key and (
                version is not None or self._model_cache[1].model is model):
            return self._model_cache[1]
        pm = PlanningModel(model)
        self._model_cache = (key, pm)
        return pm

    def _plan(self, start: Sequence[float], target: Box) -> Plan:
        """A plan told to ``on_plan`` (see :meth:`_patch_plan`)."""
        found = self._patch_plan(start, target)
        if self._on_plan is not None:
            self._on_plan(found, target)
        return found

    def _patch_plan(self, start: Sequence[float], target: Box) -> Plan:
        """A plan (or patch) on the model; with ``optimistic``, when it has none, on its
        optimistic reading (counted in ``NavigationResult.optimistic_plans``)."""
        pm = self._planning_model()
        found = plan(pm, start, target, max_depth=self.max_depth, cost=self.cost, oqb=self.oqb,
                     optimistic=self.optimistic, nominal=self._nominal(pm),
                     margin=self.optimistic_margin, clearance=self.clearance)
        if found.optimistic:
            self._optimistic_plans += 1
        return found

    def _nominal(self, pm: PlanningModel) -> Mapping[str, Behaviour] | None:
        """The nominal behaviours for the optimistic reading (None: the planner's default)."""
        source = self._nominal_source
        if source is None:
            return None
        if callable(source):
            return {a: tuple(source(a)) for a in pm.actions}
        return source

    def _execute(self, current: Plan) -> tuple[bool, str, str | None]:
        """Run one plan under a ReactiveMonitor: (success, message, action found blocked)."""
        budget = self.limits.max_replans - (len(self._plans) - 1) - self._patches
        monitor = ReactiveMonitor(current, self._goal, self._patch_plan,
                                  stall_limit=self._stall_limit, dead_band=self._dead_band,
                                  max_patches=max(0, min(budget, self._max_patches)))
        result = monitor.begin(self._config)
        self._phase = Phase.EXECUTING
        while not monitor.finished:
            self._plan_index = monitor.index
            self._plan_length = len(monitor.plan.steps)
            before = self._config
            self._act(monitor.current_action)
            result = monitor.update(before, self._config)
            if result.event is MonitorEvent.PATCH_PLAN:
                self._patches += 1
                if self._on_plan is not None:
                    self._on_plan(monitor.plan, self._goal)  # type: ignore[arg-type]
        if monitor.succeeded:
            return True, result.message, None
        if result.cause is FailureCause.PATCH_LIMIT and monitor.patch_plans >= budget:
            raise _Stop(False, f'replan limit {self.limits.max_replans} reached')
        blocked = monitor.plan.steps[monitor.index].action \
            if result.cause is FailureCause.STALLED else None
        return False, result.message, blocked

    def _relearn(self) -> None:
        """Ask the learner to repartition now (passive consistency checking defers it)."""
        repartition = getattr(self._learner, 'repartition', None)
        if callable(repartition):
            repartition()
            self._relearns += 1

    # -- exploration ---------------------------------------------------------------------------

    def _explore(self, reason: str) -> None:
        """Try something new: the human's suggested actions if asked and answered, else wander.

        The wander alternates random holds (the paper's experiment) with probes of the actions
        the model says move toward the goal (``probe_share`` of the holds), each followed along
        whatever blocks it, so that exploring also tests the beliefs that keep plans from
        existing.
        """
        actions = tuple(sorted(self._planning_model().actions))
        if self._ask is not None:
            self._phase = Phase.WAITING_FOR_ASSISTANCE
            answer = self._ask(AssistanceRequest(self._config, self._goal, actions, reason))
            suggested = [a for a in (answer or ()) if a in actions]
            if suggested:
                self._phase = Phase.EXPLORING
                for action in suggested[:self.limits.max_explore_steps]:
                    self._act(action, exploring=True)
                    if self._goal.contains(self._config):
                        return
                return
        self._phase = Phase.EXPLORING
        if self._wanderer is None:
            self._wanderer = Wanderer(actions, seed=self._rng, max_hold=self._max_hold,
                                      novelty=self._novelty)
        used = 0
        budget = self.limits.max_explore_steps
        while used < budget and not self._goal.contains(self._config):
            toward = self._toward_goal()
            if toward and self._rng.random() < self._probe_share:
                probe = toward[int(self._rng.integers(len(toward)))]
                used += self._follow(probe, budget - used)
            else:
                used += self._wander_hold(budget - used)

    def _wander_hold(self, budget: int) -> int:
        """One hold of the random wander, cut short when the world blocks it."""
        assert self._wanderer is not None
        action = self._wanderer.next_action()
        hold = min(budget, self._wanderer.remaining + 1)
        self._wanderer.interrupt()
        used = still = 0
        while used < hold and still < self._stall_limit:
            used += 1
            still = 0 if self._try(action) else still + 1
            if self._goal.contains(self._config):
                break
        return used

    def _follow(self, probe: str, budget: int) -> int:
        """Probe an action while sliding sideways along what blocks it; the steps used.

        Try ``probe`` once; if the world blocks it, step sideways (an action moving along other
        sensors, toward the goal if one does, else a random one) and try again; when the side is
        blocked too, turn to the opposite side once. Once the probe moves, hold it while it does.
        The learner thus sees the blocked action along the whole face of the obstacle and past
        its end, instead of at one point: a belief such as "move_right is blocked for every y
        beyond x = 5.7", or a gap that is not there, is put to the test, and the way around is
        found.
        """
        model = self._planning_model().model
        usual = {a: _usual_behaviour(model[a]) for a in sorted(model)}
        probe_dims = {i for i, b in enumerate(usual.get(probe) or ()) if b}
        sides = [a for a, b in usual.items() if b is not None and a != probe
                 and not probe_dims & {i for i, v in enumerate(b) if v}]
        used = 0
        if not sides:
            while used < budget:
                used += 1
                if not self._try(probe):
                    break
            return used
        toward = [a for a in sides if a in self._toward_goal()]
        side = (toward or sides)[int(self._rng.integers(len(toward or sides)))]
        turned = False
        while used < budget:
            used += 1
            if self._try(probe):
                held = 1
                while used < budget and held < 4 * self._max_hold and self._try(probe):
                    used += 1
                    held += 1
                return used
            if self._goal.contains(self._config):
                return used
            still = 0
            while used < budget and still < self._stall_limit:
                used += 1
                if self._try(side):
                    break
                still += 1
            if self._goal.contains(self._config):
                return used
            if still >= self._stall_limit:
                if turned:
                    return used
                back = usual[side]
                assert back is not None  # sides have a usual behaviour
                opposite = [a for a in sides if usual[a] == tuple(-v for v in back)]
                others = [a for a in sides if a != side]
                if not (opposite or others):
                    return used
                side = (opposite or others)[0]
                turned = True
        return used

    def _try(self, action: str) -> bool:
        """Execute one exploration step; whether any sensor changed."""
        before = self._config
        self._act(action, exploring=True)
        return any(abs(a - b) > self._dead_band for a, b in zip(self._config, before))

    def _toward_goal(self) -> list[str]:
        """Actions whose usual behaviour (their best-supported moving region) nears the goal."""
        model = self._planning_model().model
        out = []
        for action in sorted(model):
            behaviour = _usual_behaviour(model[action])
            if behaviour is None:
                continue
            for i, b in enumerate(behaviour):
                v = self._config[i]
                if (b > 0 and v < self._goal.lower[i]) or (b < 0 and v > self._goal.upper[i]):
                    out.append(action)
                    break
        return out

    # -- one step ------------------------------------------------------------------------------

    def _act(self, action: str, *, exploring: bool = False) -> None:
        """Execute one action step, learn from it, report it, enforce the limits."""
        self._check_limits()
        before = self._config
        after = tuple(float(v) for v in self._world_step(action))
        self._learner.observe(before, action, after)
        self._config = after
        self._steps += 1
        if exploring:
            self._explore_steps += 1
        if self._feedback is not None:
            self._feedback(NavigationFeedback(
                after, self._plan_index, self._plan_length, action, self._steps,
                self._patches, self._phase))

    def _check_limits(self) -> None:
        if self._cancelled is not None and self._cancelled():
            raise _Stop(False, f'cancelled after {self._steps} steps')
        if self._steps >= self.limits.max_steps:
            raise _Stop(False, f'step limit {self.limits.max_steps} reached')
        if len(self._plans) - 1 + self._patches > self.limits.max_replans:
            raise _Stop(False, f'replan limit {self.limits.max_replans} reached')

    def _result(self, success: bool, message: str) -> NavigationResult:
        return NavigationResult(
            success=success, message=message, steps_taken=self._steps,
            patch_plans=self._patches, relearns=self._relearns,
            replans=max(0, len(self._plans) - 1), explore_steps=self._explore_steps,
            final_configuration=self._config, plans=tuple(self._plans),
            optimistic_plans=self._optimistic_plans)


def _usual_behaviour(regions: Sequence) -> Behaviour | None:
    """The moving behaviour with the most data among an action's regions (first if no data)."""
    support: dict[Behaviour, int] = {}
    for r in regions:
        if any(r.behaviour):
            b = tuple(int(v) for v in r.behaviour)
            support[b] = support.get(b, 0) + r.data_count
    if not support:
        return None
    return max(support, key=lambda b: support[b])  # ties: the first seen


def navigate(world_step: WorldStep, learner: Learner, start: Sequence[float], goal: Box,
             **options: object) -> NavigationResult:
    """One navigation task with a fresh ``Navigator`` (keyword options as for ``Navigator``)."""
    navigator = Navigator(world_step, learner, **options)  # type: ignore[arg-type]
    return navigator.navigate(start, goal)
