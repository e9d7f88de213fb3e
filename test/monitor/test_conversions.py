"""ginko_monitor.conversions: plans as the monitor node receives them, events as it sends them."""
from __future__ import annotations

import math

import pytest
from ginko_msgs.msg import ActivePlan, PlanStep
from ginko_msgs.msg import Box as BoxMsg

from ginko_learner.box import Box
from ginko_learner.errors import InvalidBoxError
from ginko_monitor.conversions import event_msg, plan_from_msg, steps_from_msgs

INF = math.inf
ROW = BoxMsg(lower=[-INF, 0.0], upper=[9.0, 1.0])
COLUMN = BoxMsg(lower=[8.0, -INF], upper=[9.0, 9.0])
GOAL = BoxMsg(lower=[8.0, 8.0], upper=[9.0, 9.0])


def step(action, oqb, behaviour, next_region, region_id, expected_steps=0.0) -> PlanStep:
    return PlanStep(action=action, oqb=oqb, expected_behaviour=behaviour,
                    next_region=next_region, region_id=region_id, expected_steps=expected_steps)


def test_an_active_plan_is_followed_with_the_planners_step_messages_kept():
    first = step('move_right', ROW, [1, 0], COLUMN, 3, 35.0)
    second = step('move_up', COLUMN, [0, 1], GOAL, 4, 40.0)
    plan, goal = plan_from_msg(ActivePlan(plan_id=7, revision=2, goal=GOAL, index=0,
                                          active=True, steps=[first, second]))
    assert goal == Box((8.0, 8.0), (9.0, 9.0))
    assert plan.steps[0].oqb == Box((-INF, 0.0), (9.0, 1.0))
    assert plan.steps[0].expected_behaviour == (1, 0)
    assert [s.msg for s in plan.steps] == [first, second]  # region ids and expected steps kept


def test_a_malformed_box_is_an_invalid_box_error():
    bad = step('move_right', BoxMsg(lower=[2.0, 0.0], upper=[1.0, 1.0]), [1, 0], GOAL, 0)
    with pytest.raises(InvalidBoxError):
        steps_from_msgs([bad])


def test_an_event_message_carries_what_the_monitor_saw():
    msg = event_msg('premature_exit', step=12, plan_index=1, action='move_up',
                    configuration=(5, 1.4), message='step 1 (move_up) left its OQB')
    assert (msg.kind, msg.step, msg.plan_index) == ('premature_exit', 12, 1)
    assert msg.action == 'move_up'
    assert list(msg.configuration) == [5.0, 1.4] and msg.message.startswith('step 1')
