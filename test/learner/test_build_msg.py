"""build_msg: a message built without its generated constructor equals the constructor's."""
from __future__ import annotations

import math
import os
import subprocess
import sys

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from ginko_learner.box import Box
from ginko_learner.conversions import build_msg, region_to_msg
from ginko_learner.regions import CharacteristicRegion
from ginko_msgs.msg import Box as BoxMsg
from ginko_msgs.msg import CharacteristicRegion as RegionMsg
from ginko_msgs.msg import PlanStep as PlanStepMsg

BOUNDS = st.lists(st.floats(allow_nan=False), min_size=0, max_size=4)
TEXT = st.text(st.characters(blacklist_characters='\x00'), max_size=12)  # ROS strings end at NUL


@settings(max_examples=100, deadline=None)
@given(BOUNDS, BOUNDS, TEXT, st.lists(st.integers(-1, 1), max_size=4),
       st.integers(0, 2 ** 32 - 1), st.floats(allow_nan=False))
def test_built_messages_equal_and_serialise_as_the_constructors(lower, upper, action,
                                                                behaviour, region_id, steps):
    fast = build_msg(PlanStepMsg, action=action, oqb=build_msg(BoxMsg, lower=lower, upper=upper),
                     expected_behaviour=behaviour, next_region=build_msg(BoxMsg, lower=upper,
                                                                         upper=lower),
                     region_id=region_id, expected_steps=steps)
    slow = PlanStepMsg(action=action, oqb=BoxMsg(lower=lower, upper=upper),
                       expected_behaviour=behaviour, next_region=BoxMsg(lower=upper, upper=lower),
                       region_id=region_id, expected_steps=steps)
    assert fast == slow
    # (the bytes themselves may differ: CDR padding is not cleared)
    assert deserialize_message(serialize_message(fast), PlanStepMsg) == slow


def test_a_region_message_equals_the_constructors():
    region = CharacteristicRegion('move_up', 3, Box((-math.inf, 0.0), (1.0, 2.0)), (0, 1),
                                  data_count=4, support=3, change_mean=(0.0, 0.2),
                                  change_std=(0.0, 0.01), data_box=Box((0.0, 0.5), (1.0, 1.5)))
    msg = region_to_msg(region)
    assert type(msg) is RegionMsg
    assert deserialize_message(serialize_message(msg), RegionMsg) == (RegionMsg(
        action='move_up', id=3, box=BoxMsg(lower=[-math.inf, 0.0], upper=[1.0, 2.0]),
        behaviour=[0, 1], data_count=4, support=3, purity=region.purity,
        marked_incorrect=False, change_mean=[0.0, 0.2], change_std=[0.0, 0.01],
        data_box=BoxMsg(lower=[0.0, 0.5], upper=[1.0, 1.5])))


def test_missing_fields_and_other_classes_go_through_the_constructor():
    partial = build_msg(PlanStepMsg, action='move_up')
    assert partial == PlanStepMsg(action='move_up')

    class Plain:
        def __init__(self, **kwargs):
            self.kwargs = kwargs

    assert build_msg(Plain, a=1).kwargs == {'a': 1}


def test_checked_fields_still_refuse_bad_values():
    """ROS_PYTHON_CHECK_FIELDS=1 builds through the constructor, which checks every field."""
    code = ('from ginko_learner.conversions import build_msg\n'
            'from ginko_msgs.msg import Box\n'
            'try:\n'
            "    build_msg(Box, lower=['x'], upper=[])\n"
            'except (AssertionError, TypeError):\n'
            "    print('refused')\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         env={**os.environ, 'ROS_PYTHON_CHECK_FIELDS': '1'}, check=True)
    assert out.stdout.strip() == 'refused'
