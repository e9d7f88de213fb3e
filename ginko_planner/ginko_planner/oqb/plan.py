"""Plans: chains of monitored actions, each an action run in an OQB until its next region.

The paper (section 3): "Given a solution sequence of OQBs and associated actions, the final
generated plan is the sequence of actions with associated monitors". ``Plan.with_patch`` is the
reactive monitor's splice of a patch plan (``ginko_monitor.monitors.splice``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ginko_learner.box import Box
from ginko_learner.regions import Behaviour
from ginko_monitor.monitors import splice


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
        search: the search that made it and why (``native.search_used``): the compiled
            breadth-first one, or which Python one; empty for an empty plan.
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
    search: str = field(default='', compare=False)  # the same plan, whichever search made it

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
        return Plan(
            steps=splice(self.steps, index, patch.steps),
            nodes_expanded=patch.nodes_expanded,
            reason=f'patched at step {index}: {patch.reason}',
            cost=self.cost, oqb=self.oqb, start=patch.start, goal=self.goal,
            optimistic=self.optimistic or patch.optimistic,
            margin=patch.margin if patch.optimistic else self.margin,
            clearance=self.clearance, search=patch.search)
