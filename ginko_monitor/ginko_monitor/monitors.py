"""Plan monitors (paper, section 3): the basic monitor and the reactive one with patch plans.

A plan is a sequence of monitored actions: execute a step's action while the configuration is in
its OQB until its next region is entered. The basic monitor checks, in this order, whether the
configuration is in the goal (to stop early on fortuitous events), whether the next region has
been entered, and whether the current OQB has been left prematurely. On a premature exit the
reactive monitor asks for a patch plan from the current configuration to the next OQB of the
original sequence and splices it in: "a natural solution to the problem of ambiguity native to
qualitative analysis".

The monitors only need plans shaped like ``ginko_planner.oqb.Plan`` (``PlanLike``), so this
package does not import the planner.

>>> from ginko_learner.box import Box
>>> from ginko_planner.oqb import Plan, PlanStep
>>> goal = Box((8.0, 0.0), (9.0, 1.0))
>>> step = PlanStep('move_right', Box((0.0, 0.0), (9.0, 1.0)), (1, 0), goal, 0)
>>> p = Plan((step,), 1, '', 'steps', 'sweep', (1.0, 0.5), goal)
>>> SimpleMonitor().check(p, goal, 0, (5.0, 0.5)).event
<MonitorEvent.CONTINUE: 'continue'>
>>> SimpleMonitor().check(p, goal, 0, (8.2, 0.5)).event
<MonitorEvent.GOAL_REACHED: 'goal_reached'>
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Protocol, Self, Sequence, TypeVar

from ginko_learner.box import Box
from ginko_learner.errors import GinkoError, InvalidParameterError
from ginko_monitor.errors import InvalidMonitorInputError, PlanFinishedError


class StepLike(Protocol):
    """What a monitor reads of a plan step (read-only: frozen steps qualify)."""

    @property
    def action(self) -> str: ...

    @property
    def oqb(self) -> Box: ...

    @property
    def next_region(self) -> Box: ...

    @property
    def expected_behaviour(self) -> tuple[int, ...]: ...


class PlanLike(Protocol):
    """What a monitor reads of a plan, and the reactive monitor's splice (a plan is patched
    with a plan of its own type)."""

    @property
    def steps(self) -> Sequence[StepLike]: ...

    def with_patch(self, index: int, patch: Self) -> Self: ...


PatchPlanner = Callable[[tuple[float, ...], Box], PlanLike]
"""Plans from a configuration into a target region; raises a GinkoError when none exists."""

S = TypeVar('S', bound=StepLike)


def splice(steps: Sequence[S], index: int, patch: Sequence[S]) -> tuple[S, ...]:
    """The reactive monitor's splice: step ``index`` replaced by the patch plan's steps, then
    the rest of the original sequence (``PlanLike.with_patch`` of every plan type).

    Raises:
        InvalidParameterError: ``index`` outside the plan, or a patch ending elsewhere than the
            next region of the step it replaces.
    """
    if not 0 <= index < len(steps):
        raise InvalidParameterError(
            f'patch index {index} is outside the plan of {len(steps)} steps')
    if patch and patch[-1].next_region != steps[index].next_region:
        raise InvalidParameterError(
            'a patch plan must end in the next region of the step it replaces')
    return tuple(patch) + tuple(steps[index + 1:])


@dataclass(frozen=True)
class MonitoredPlan:
    """A plan that is its steps and nothing more: what the monitor node follows of a plan that
    arrives as a message (``ginko_planner.oqb.Plan`` is the planner's, with its search's
    account)."""

    steps: tuple[StepLike, ...]

    def with_patch(self, index: int, patch: PlanLike) -> MonitoredPlan:
        """This plan with step ``index`` replaced by ``patch`` (``splice``)."""
        return MonitoredPlan(splice(self.steps, index, patch.steps))


@dataclass(frozen=True)
class PatchRequest:
    """A patch plan a reactive monitor with deferred patches waits for.

    Attributes:
        index: the step the patch replaces.
        configuration: where the OQB was left: the patch plans from here.
        target: the region the patch must end in (the step's next region).
        reason: why a patch is needed (the premature exit).
    """

    index: int
    configuration: tuple[float, ...]
    target: Box
    reason: str


class MonitorEvent(Enum):
    """What a monitor saw after an action step (values match ginko_msgs/MonitorEvent kinds)."""

    GOAL_REACHED = 'goal_reached'
    NEXT_REGION = 'next_region'
    PREMATURE_EXIT = 'premature_exit'
    CONTINUE = 'continue'
    PATCH_PLAN = 'patch_plan'
    PLAN_FAILED = 'plan_failed'


class FailureCause(Enum):
    """Why a reactive monitor gave up on its plan."""

    NONE = 'none'
    STALLED = 'stalled'
    NO_PATCH = 'no_patch'
    PATCH_LIMIT = 'patch_limit'


@dataclass(frozen=True)
class MonitorResult:
    """A monitor's verdict on one configuration.

    Attributes:
        event: what happened.
        index: the plan step to execute next (advanced past every next region entered; 0 after
            a patch, which starts the spliced plan).
        message: a readable account, for logs and the monitor events topic.
        cause: why the plan failed (``FailureCause.NONE`` unless ``PLAN_FAILED``).
    """

    event: MonitorEvent
    index: int
    message: str
    cause: FailureCause = FailureCause.NONE


def _configuration(values: Sequence[float], dim: int) -> tuple[float, ...]:
    try:
        config = tuple(float(v) for v in values)
    except (TypeError, ValueError) as err:
        raise InvalidMonitorInputError(f'configuration is not a sequence of numbers: {err}') \
            from err
    if len(config) != dim:
        raise InvalidMonitorInputError(
            f'configuration has {len(config)} values but the plan has {dim} sensors')
    if not all(math.isfinite(v) for v in config):
        raise InvalidMonitorInputError(f'configuration {config} has NaN or infinite values')
    return config


class SimpleMonitor:
    """The basic monitor: a stateless predicate on (plan, goal, step index, configuration)."""

    def check(self, plan: PlanLike, goal: Box, index: int,
              configuration: Sequence[float]) -> MonitorResult:
        """Classify a configuration against step ``index`` of ``plan``.

        The order is the paper's: goal first (fortuitous events end the plan early), then the
        next region (advance), then the current OQB (left prematurely), else continue. Past the
        last step, anything but the goal is a premature exit.

        Raises:
            InvalidMonitorInputError: a negative index, or a bad configuration.
        """
        config = _configuration(configuration, goal.dim)
        steps = plan.steps
        if index < 0:
            raise InvalidMonitorInputError(f'plan index must be >= 0, got {index}')
        if goal.contains(config):
            return MonitorResult(MonitorEvent.GOAL_REACHED, index, f'goal reached at {config}')
        if index >= len(steps):
            return MonitorResult(MonitorEvent.PREMATURE_EXIT, index,
                                 f'plan of {len(steps)} steps exhausted outside the goal '
                                 f'at {config}')
        step = steps[index]
        if step.next_region.contains(config):
            return MonitorResult(MonitorEvent.NEXT_REGION, index + 1,
                                 f'step {index} ({step.action}) entered its next region')
        if not step.oqb.contains(config):
            return MonitorResult(MonitorEvent.PREMATURE_EXIT, index,
                                 f'step {index} ({step.action}) left its OQB at {config} '
                                 'without reaching the next region')
        return MonitorResult(MonitorEvent.CONTINUE, index, f'step {index} ({step.action})')


class ReactiveMonitor:
    """Runs one plan as monitored actions: advances, patches premature exits, detects stalls.

    The caller executes ``current_action`` and reports each step with ``update(before, after)``.
    A premature exit asks ``patch_planner`` for a plan from the current configuration into the
    next OQB of the original plan (the goal after the last step) and splices it in: the patch,
    then the rest of the original. With no patch planner, no patch, or too many patches the plan
    fails, so that the caller can explore. An action that changes no sensor (beyond
    ``dead_band``) ``stall_limit`` times in a row inside its OQB also fails the plan: the model
    promised motion the world did not give (the robot is blocked), and waiting would loop for
    ever.

    A caller that plans patches asynchronously (the monitor node asks /ginko/plan) defers them:
    a premature exit then returns ``PREMATURE_EXIT`` with ``pending_patch`` saying what to plan,
    and the caller answers with ``patch`` or ``no_patch``; meanwhile the monitor goes on
    checking configurations. A caller that sees configurations rather than its own steps
    reports them with ``check`` (no stall count).

    Args:
        plan: the plan to run.
        goal: the goal region.
        patch_planner: plans patches; None disables patching (unless ``defer_patches``).
        stall_limit: consecutive unchanged configurations that fail a step.
        dead_band: largest change per sensor that still counts as no change (sensor noise).
        max_patches: most patch plans for this plan.
        defer_patches: the caller plans patches (``pending_patch``); no ``patch_planner``.
    """

    def __init__(self, plan: PlanLike, goal: Box, patch_planner: PatchPlanner | None = None, *,
                 stall_limit: int = 3, dead_band: float | Sequence[float] = 0.0,
                 max_patches: int = 8, defer_patches: bool = False) -> None:
        if defer_patches and patch_planner is not None:
            raise InvalidMonitorInputError(
                'a monitor defers its patches or has a patch planner, not both')
        if stall_limit < 1:
            raise InvalidMonitorInputError(f'stall_limit must be >= 1, got {stall_limit}')
        if max_patches < 0:
            raise InvalidMonitorInputError(f'max_patches must be >= 0, got {max_patches}')
        bands = (dead_band,) * goal.dim if isinstance(dead_band, (int, float)) else \
            tuple(dead_band)
        if len(bands) != goal.dim or not all(b >= 0.0 for b in bands):
            raise InvalidMonitorInputError(
                f'dead_band must be one non-negative value or one per sensor ({goal.dim}), '
                f'got {dead_band!r}')
        self._plan = plan
        self._goal = goal
        self._planner = patch_planner
        self._stall_limit = stall_limit
        self._dead_band = bands
        self._max_patches = max_patches
        self._simple = SimpleMonitor()
        self._index = 0
        self._stalled = 0
        self._patches = 0
        self._finished = False
        self._succeeded = False
        self._defer = defer_patches
        self._pending: PatchRequest | None = None

    @property
    def plan(self) -> PlanLike:
        """The plan being run (with any patches spliced in)."""
        return self._plan

    @property
    def index(self) -> int:
        """The step being executed."""
        return self._index

    @property
    def patch_plans(self) -> int:
        """Patch plans spliced in so far."""
        return self._patches

    @property
    def finished(self) -> bool:
        """Whether the goal was reached or the plan failed."""
        return self._finished

    @property
    def succeeded(self) -> bool:
        """Whether the goal was reached."""
        return self._succeeded

    @property
    def pending_patch(self) -> PatchRequest | None:
        """The patch plan asked for and not answered yet (deferred patches only)."""
        return self._pending

    @property
    def current_action(self) -> str:
        """The action to execute next.

        Raises:
            PlanFinishedError: the plan has finished.
        """
        if self._finished or self._index >= len(self._plan.steps):
            raise PlanFinishedError('the plan has finished; there is no action to execute')
        return self._plan.steps[self._index].action

    def begin(self, configuration: Sequence[float]) -> MonitorResult:
        """Check the configuration before the first action (it may already be further on)."""
        return self._assess(_configuration(configuration, self._goal.dim))

    def check(self, configuration: Sequence[float]) -> MonitorResult:
        """Classify a configuration reached other than by this monitor's own steps (an
        observer's): as ``update`` does, without counting stalls.

        Raises:
            PlanFinishedError: the plan has already finished.
            InvalidMonitorInputError: a bad configuration.
        """
        if self._finished:
            raise PlanFinishedError('check after the plan finished; start a new monitor')
        return self._assess(_configuration(configuration, self._goal.dim))

    def update(self, before: Sequence[float], after: Sequence[float]) -> MonitorResult:
        """Report one executed step of ``current_action``: configurations before and after.

        Raises:
            PlanFinishedError: the plan has already finished.
            InvalidMonitorInputError: bad configurations.
        """
        if self._finished:
            raise PlanFinishedError('update after the plan finished; start a new monitor')
        dim = self._goal.dim
        prev = _configuration(before, dim)
        config = _configuration(after, dim)
        moved = any(abs(a - b) > band for a, b, band in zip(config, prev, self._dead_band))
        self._stalled = 0 if moved else self._stalled + 1
        return self._assess(config)

    def _assess(self, config: tuple[float, ...]) -> MonitorResult:
        result = self._simple.check(self._plan, self._goal, self._index, config)
        if result.event is MonitorEvent.NEXT_REGION:
            self._stalled = 0
            entered = [self._index]
            self._index = result.index
            while True:  # the configuration may lie in several next regions at once
                again = self._simple.check(self._plan, self._goal, self._index, config)
                if again.event is not MonitorEvent.NEXT_REGION:
                    break
                entered.append(self._index)
                self._index = again.index
            if again.event is MonitorEvent.GOAL_REACHED:
                return self._finish(again, success=True)
            if again.event is MonitorEvent.PREMATURE_EXIT:
                return self._patch(config, again.message)
            return MonitorResult(MonitorEvent.NEXT_REGION, self._index,
                                 f'entered the next region of step(s) {entered}; now step '
                                 f'{self._index} ({self._plan.steps[self._index].action})')
        if result.event is MonitorEvent.GOAL_REACHED:
            return self._finish(result, success=True)
        if result.event is MonitorEvent.PREMATURE_EXIT:
            return self._patch(config, result.message)
        if self._stalled >= self._stall_limit:
            action = self._plan.steps[self._index].action
            return self._finish(MonitorResult(
                MonitorEvent.PLAN_FAILED, self._index,
                f'step {self._index} ({action}) changed no sensor for {self._stalled} steps '
                f'inside its OQB at {config}: the world blocks what the model promised',
                FailureCause.STALLED), success=False)
        return result

    def patch(self, patch: PlanLike) -> MonitorResult:
        """Splice in the patch plan that ``pending_patch`` asked for.

        Raises:
            InvalidMonitorInputError: no patch plan was asked for.
            InvalidParameterError: the patch does not end in the region asked for (nothing
                changes: answer with ``no_patch`` then).
        """
        pending = self._asked()
        spliced = self._plan.with_patch(pending.index, patch)
        self._pending = None
        return self._spliced(spliced, len(patch.steps), pending.configuration, pending.reason)

    def no_patch(self, reason: str) -> MonitorResult:
        """The patch plan ``pending_patch`` asked for cannot be had: the plan fails.

        Raises:
            InvalidMonitorInputError: no patch plan was asked for.
        """
        pending = self._asked()
        self._pending = None
        return self._finish(MonitorResult(
            MonitorEvent.PLAN_FAILED, self._index, f'{pending.reason}; no patch plan: {reason}',
            FailureCause.NO_PATCH), success=False)

    def _asked(self) -> PatchRequest:
        if self._finished:
            raise PlanFinishedError('the plan has finished; it takes no patch plan')
        if self._pending is None:
            raise InvalidMonitorInputError('no patch plan was asked for')
        return self._pending

    def _patch(self, config: tuple[float, ...], why: str) -> MonitorResult:
        if self._pending is not None:  # deferred: the patch asked for is still on its way
            return MonitorResult(MonitorEvent.CONTINUE, self._index,
                                 f'{why}; waiting for the patch plan asked for')
        if self._planner is None and not self._defer:
            return self._finish(MonitorResult(
                MonitorEvent.PLAN_FAILED, self._index, f'{why}; no patch planner',
                FailureCause.NO_PATCH), success=False)
        if self._patches >= self._max_patches:
            return self._finish(MonitorResult(
                MonitorEvent.PLAN_FAILED, self._index,
                f'{why}; patch limit {self._max_patches} reached', FailureCause.PATCH_LIMIT),
                success=False)
        if not self._plan.steps:
            return self._finish(MonitorResult(
                MonitorEvent.PLAN_FAILED, self._index, f'{why}; an empty plan has no step to '
                'patch', FailureCause.NO_PATCH), success=False)
        index = min(self._index, len(self._plan.steps) - 1)  # past the end: patch the last
        target = self._plan.steps[index].next_region
        if self._planner is None:  # deferred: the caller plans it
            self._pending = PatchRequest(index, config, target, why)
            return MonitorResult(MonitorEvent.PREMATURE_EXIT, self._index, why)
        try:
            patch = self._planner(config, target)
        except GinkoError as err:
            return self._finish(MonitorResult(
                MonitorEvent.PLAN_FAILED, self._index, f'{why}; no patch plan: {err}',
                FailureCause.NO_PATCH), success=False)
        return self._spliced(self._plan.with_patch(index, patch), len(patch.steps), config, why)

    def _spliced(self, plan: PlanLike, patch_steps: int, config: tuple[float, ...],
                 why: str) -> MonitorResult:
        """Go on with ``plan``, which has a patch of ``patch_steps`` steps spliced in."""
        self._plan = plan
        self._index = 0
        self._stalled = 0
        self._patches += 1
        if not self._plan.steps:
            return self._assess(config)
        return MonitorResult(MonitorEvent.PATCH_PLAN, 0,
                             f'{why}; patched with {patch_steps} step(s) '
                             f'({self._patches} patch plan(s) so far)')

    def _finish(self, result: MonitorResult, *, success: bool) -> MonitorResult:
        self._finished = True
        self._succeeded = success
        self._pending = None  # a finished plan takes no patch
        return result
