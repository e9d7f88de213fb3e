"""The recorder's status report survives its JSON round trip (what scripts/ginko parses)."""
from __future__ import annotations

import json

import pytest

from ginko_bag.status import STATUS_TOPIC, RecorderStatus, TopicStatus


def test_status_round_trips_through_json() -> None:
    status = RecorderStatus(
        output='/runs/a/bag', state='recording', recorded=12, lost=1, failed_writes=0,
        pending=3, topics=(TopicStatus('/ginko/model', 'ginko_msgs/msg/Model', 'transient_local',
                                       'reliable', 2, 1, 1),),
        failures=('/ginko/model: 1 message(s) lost before reaching the recorder',))
    text = status.to_json()
    assert json.loads(text)['topics'][0]['durability'] == 'transient_local'
    assert RecorderStatus.from_json(text) == status
    assert status.topic('/ginko/model').recorded == 2
    with pytest.raises(KeyError):
        status.topic('/nope')


def test_status_topic_is_under_ginko_recorder() -> None:
    assert STATUS_TOPIC == '/ginko/recorder/status'
