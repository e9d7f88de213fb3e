"""The only place where ginko_planner's core types become ROS messages and back."""
from __future__ import annotations

from typing import Sequence

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ginko_learner.box import Box
from ginko_learner.conversions import box_to_msg, build_msg, marker_bounds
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


OQB_COLOUR = ColorRGBA(r=1.0, g=0.85, b=0.1, a=0.9)
GOAL_COLOUR = ColorRGBA(r=0.1, g=0.9, b=0.3, a=0.9)


def _outline(box: BoxMsg, lo: Sequence[float], hi: Sequence[float], ns: str, index: int,
             colour: ColorRGBA, frame_id: str, stamp) -> Marker | None:
    """A box's x-y rectangle as a closed line strip (outlines, so the learned regions' cubes
    stay visible under them), clipped to [lo, hi]; None with fewer than two sensors."""
    if len(box.lower) < 2:
        return None
    xy = Box(tuple(box.lower[:2]), tuple(box.upper[:2])).clip(lo, hi)
    (x0, y0), (x1, y1) = xy.lower, xy.upper
    m = Marker(ns=ns, id=index, type=Marker.LINE_STRIP, action=Marker.ADD, color=colour)
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.pose.orientation.w = 1.0
    m.scale.x = 0.05  # line width
    m.points = [Point(x=float(x), y=float(y), z=0.02)
                for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0))]
    return m


def plan_markers(steps: Sequence[PlanStepMsg], goal: BoxMsg | None, *,
                 known_lower: Sequence[float], known_upper: Sequence[float], frame_id: str,
                 stamp) -> MarkerArray:
    """The active plan's OQBs (namespace ``oqb``, one per step in order) and its goal
    (``goal``) as outlines beside the learner's region markers; an empty plan clears them.
    Infinite sides are drawn to one metre beyond the sensor extremes seen, as the regions'."""
    lo, hi = marker_bounds(known_lower, known_upper)
    markers = [Marker(action=Marker.DELETEALL)]
    for i, step in enumerate(steps):
        m = _outline(step.oqb, lo, hi, 'oqb', i, OQB_COLOUR, frame_id, stamp)
        if m is not None:
            m.text = step.action
            markers.append(m)
    if goal is not None and steps:
        m = _outline(goal, lo, hi, 'goal', 0, GOAL_COLOUR, frame_id, stamp)
        if m is not None:
            markers.append(m)
    return MarkerArray(markers=markers)
