"""The only place where ginko_monitor's core types become ROS messages and back.

Plans arrive as ``ActivePlan`` messages and patch plans as /ginko/plan answers; the monitors
follow them as ``MonitoredPlan``s of ``MessageStep``s, which keep each step's message, so that a
plan with a patch spliced in is sent on with the planner's steps unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence, cast

from ginko_learner.box import Box
from ginko_learner.conversions import box_from_msg
from ginko_msgs.msg import ActivePlan, MonitorEvent
from ginko_msgs.msg import Box as BoxMsg
from ginko_msgs.msg import PlanStep as PlanStepMsg
from ginko_msgs.srv import Plan as PlanSrv

from ginko_monitor.monitors import MonitoredPlan, PatchRequest


@dataclass(frozen=True)
class MessageStep:
    """A plan step message as the monitors read it (``StepLike``), the message kept."""

    action: str
    oqb: Box
    next_region: Box
    expected_behaviour: tuple[int, ...]
    msg: PlanStepMsg = field(compare=False, repr=False)


def steps_from_msgs(msgs: Sequence[PlanStepMsg]) -> MonitoredPlan:
    """The monitors' view of plan step messages; InvalidBoxError for a malformed box."""
    return MonitoredPlan(tuple(
        MessageStep(action=s.action, oqb=box_from_msg(s.oqb),
                    next_region=box_from_msg(s.next_region),
                    expected_behaviour=tuple(s.expected_behaviour), msg=s) for s in msgs))


def plan_from_msg(msg: ActivePlan) -> tuple[MonitoredPlan, Box]:
    """The monitors' view of an ActivePlan message: its steps and its goal."""
    return steps_from_msgs(msg.steps), box_from_msg(msg.goal)


def plan_to_msg(plan: MonitoredPlan, *, plan_id: int, revision: int,
                goal: BoxMsg) -> ActivePlan:
    """An active plan of ``plan``'s steps (their messages), from its first step."""
    return ActivePlan(plan_id=plan_id, revision=revision, goal=goal, index=0, active=True,
                      steps=[cast(MessageStep, s).msg for s in plan.steps])


def patch_request(pending: PatchRequest) -> PlanSrv.Request:
    """The /ginko/plan request for a patch plan a reactive monitor waits for."""
    return PlanSrv.Request(goal_lower=list(pending.target.lower),
                           goal_upper=list(pending.target.upper),
                           start=list(pending.configuration))


def event_msg(kind: str, *, step: int, plan_index: int, action: str,
              configuration: Sequence[float], message: str) -> MonitorEvent:
    """A /ginko/monitor/events message (its header stamp is the node's to set)."""
    return MonitorEvent(kind=kind, step=step, plan_index=plan_index, action=action,
                        configuration=[float(v) for v in configuration], message=message)
