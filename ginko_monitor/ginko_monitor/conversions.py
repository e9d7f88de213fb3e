"""The only place where ginko_monitor's core types become ROS messages and back.

Plans arrive as ``ActivePlan`` messages (the executor's patched plans as their next
revisions); the monitors follow them as ``MonitoredPlan``s of ``MessageStep``s, which keep each
step's message.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from ginko_learner.box import Box
from ginko_learner.conversions import box_from_msg
from ginko_msgs.msg import ActivePlan, MonitorEvent
from ginko_msgs.msg import PlanStep as PlanStepMsg

from ginko_monitor.monitors import MonitoredPlan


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


def event_msg(kind: str, *, step: int, plan_index: int, action: str,
              configuration: Sequence[float], message: str) -> MonitorEvent:
    """A /ginko/monitor/events message (its header stamp is the node's to set)."""
    return MonitorEvent(kind=kind, step=step, plan_index=plan_index, action=action,
                        configuration=[float(v) for v in configuration], message=message)
