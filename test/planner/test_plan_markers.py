"""The active plan's OQBs as markers (issue #21 item 6): outlines beside the region cubes."""
from __future__ import annotations

import math

from ginko_msgs.msg import Box, PlanStep
from visualization_msgs.msg import Marker

from ginko_planner.conversions import plan_markers


def _step(action: str, lower, upper) -> PlanStep:
    return PlanStep(action=action, oqb=Box(lower=lower, upper=upper))


def test_each_oqb_and_the_goal_is_a_closed_outline_clipped_beyond_the_seen_extremes():
    steps = [_step('move_up', [0.5, -math.inf], [1.5, 8.0]),
             _step('move_right', [0.5, 8.0], [math.inf, 9.5])]
    goal = Box(lower=[8.0, 8.0], upper=[9.5, 9.5])
    array = plan_markers(steps, goal, known_lower=[0.0, 0.0], known_upper=[10.0, 10.0],
                         frame_id='world', stamp=Marker().header.stamp)
    first, *outlines = array.markers
    assert first.action == Marker.DELETEALL
    assert [(m.ns, m.id, m.text) for m in outlines] == [
        ('oqb', 0, 'move_up'), ('oqb', 1, 'move_right'), ('goal', 0, '')]
    assert all(m.type == Marker.LINE_STRIP and m.header.frame_id == 'world' for m in outlines)
    corners = [[(p.x, p.y) for p in m.points] for m in outlines]
    assert corners[0] == [(0.5, -1.0), (1.5, -1.0), (1.5, 8.0), (0.5, 8.0), (0.5, -1.0)]
    assert corners[1] == [(0.5, 8.0), (11.0, 8.0), (11.0, 9.5), (0.5, 9.5), (0.5, 8.0)]
    assert corners[2] == [(8.0, 8.0), (9.5, 8.0), (9.5, 9.5), (8.0, 9.5), (8.0, 8.0)]


def test_an_ended_plan_clears_its_markers():
    array = plan_markers([], Box(lower=[8.0, 8.0], upper=[9.5, 9.5]), known_lower=[],
                         known_upper=[], frame_id='world', stamp=Marker().header.stamp)
    assert [m.action for m in array.markers] == [Marker.DELETEALL]
