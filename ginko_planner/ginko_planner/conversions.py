"""The only place where ginko_planner's core types become ROS messages and back."""
from __future__ import annotations

from ginko_learner.conversions import box_to_msg, build_msg
from ginko_msgs.msg import PlanStep as PlanStepMsg

from ginko_planner.oqb import Plan, PlanStep


def plan_step_to_msg(step: PlanStep) -> PlanStepMsg:
    return build_msg(PlanStepMsg, action=step.action, oqb=box_to_msg(step.oqb),
                     expected_behaviour=[int(b) for b in step.expected_behaviour],
                     next_region=box_to_msg(step.next_region), region_id=int(step.region_id),
                     expected_steps=float(step.expected_steps))


def plan_to_msgs(plan: Plan) -> list[PlanStepMsg]:
    return [plan_step_to_msg(s) for s in plan.steps]
