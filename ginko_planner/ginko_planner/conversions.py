"""The only place where ginko_planner's core types become ROS messages and back."""
from __future__ import annotations

from ginko_learner.box import Box
from ginko_learner.conversions import box_to_msg, build_msg
from ginko_msgs.msg import Box as BoxMsg
from ginko_msgs.msg import PlanStep as PlanStepMsg

from ginko_planner.oqb import Plan, PlanStep


def plan_step_to_msg(step: PlanStep, boxes: dict[int, BoxMsg] | None = None) -> PlanStepMsg:
    """A plan step as a message; ``boxes`` shares the Box messages of boxes already converted
    (a step's next region is the next step's OQB: the same box)."""
    return build_msg(PlanStepMsg, action=step.action, oqb=_box_msg(step.oqb, boxes),
                     expected_behaviour=[int(b) for b in step.expected_behaviour],
                     next_region=_box_msg(step.next_region, boxes),
                     region_id=int(step.region_id), expected_steps=float(step.expected_steps))


def _box_msg(box: Box, boxes: dict[int, BoxMsg] | None) -> BoxMsg:
    if boxes is None:
        return box_to_msg(box)
    msg = boxes.get(id(box))
    if msg is None:
        msg = boxes[id(box)] = box_to_msg(box)
    return msg


def plan_to_msgs(plan: Plan) -> list[PlanStepMsg]:
    boxes: dict[int, BoxMsg] = {}  # the plan holds every box while this runs: ids stay unique
    return [plan_step_to_msg(s, boxes) for s in plan.steps]
