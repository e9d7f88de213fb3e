"""The recorder's status report: a value type, JSON on ``/ginko/recorder/status``.

Pure (no rclpy) so that ``scripts/ginko`` and tests can parse what the node publishes.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

STATUS_TOPIC = '/ginko/recorder/status'


@dataclass(frozen=True)
class TopicStatus:
    """One recorded topic.

    Attributes:
        name: Topic name.
        type: ``pkg/msg/Type``.
        durability: Durability subscribed (and recorded) with.
        reliability: Reliability subscribed with.
        recorded: Messages written to the bag.
        lost: Messages known not to have reached the recorder (DDS ``message_lost`` events and
            gaps in the publisher's sequence numbers, checked while the topic has one publisher).
        publishers: Publishers at the last graph poll.
    """

    name: str
    type: str
    durability: str
    reliability: str
    recorded: int = 0
    lost: int = 0
    publishers: int = 0


@dataclass(frozen=True)
class RecorderStatus:
    """What the recorder has done so far; ``state`` is ``recording`` or ``closed``.

    Attributes:
        output: The bag folder.
        state: ``recording`` or ``closed``.
        recorded: Messages written (all topics).
        lost: Messages lost before or while recording (sum of topic losses and failed writes).
        failed_writes: Messages received but not written (I/O errors).
        pending: Messages in the chunk not yet on disk.
        topics: Per-topic figures.
        failures: One line per problem (unknown type, incompatible QoS, write error...).
        steps_unseen: Executor steps never recorded (gaps in /ginko/executed_action's steps).
        step_gaps: How many such gaps.
    """

    output: str
    state: str
    recorded: int = 0
    lost: int = 0
    failed_writes: int = 0
    pending: int = 0
    topics: tuple[TopicStatus, ...] = ()
    failures: tuple[str, ...] = field(default_factory=tuple)
    steps_unseen: int = 0
    step_gaps: int = 0

    def to_json(self) -> str:
        """Compact JSON, topics as a list in recording order."""
        return json.dumps(asdict(self), separators=(',', ':'))

    @classmethod
    def from_json(cls, text: str) -> RecorderStatus:
        """Parse what ``to_json`` wrote."""
        data = json.loads(text)
        data['topics'] = tuple(TopicStatus(**t) for t in data.get('topics', ()))
        data['failures'] = tuple(data.get('failures', ()))
        return cls(**data)

    def topic(self, name: str) -> TopicStatus:
        """The status of one topic."""
        for topic in self.topics:
            if topic.name == name:
                return topic
        raise KeyError(name)
