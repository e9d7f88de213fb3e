"""BagPlayer: a bag's messages back onto a running graph, never outrunning the learner.

Like ``ros2 bag play``: the recorded CDR bytes are published unchanged (rclpy publishes bytes
as serialized messages) with the recorded QoS, in recorded (log-time) order, at recorded speed
times a rate, so a running learner learns the same stream again. Unlike ``ros2 bag play`` it
never outruns the learner: it waits for the learner to subscribe before the first message and
keeps what it sends within a window of the experiences the learner has acknowledged on
/ginko/learner/status (it is told how many experiences each prefix of the stream forms), so
even the fastest replay loses nothing; at the end it waits for the learner to acknowledge
everything. (DDS-level acknowledgements, ``wait_for_all_acked``, arrive only with Fast DDS's
3 s heartbeats: they are used only at the end, when no learner listens.)
"""
from __future__ import annotations

import json
import time
from typing import Any, Callable, Optional, Sequence

from ginko_commander.errors import CommanderError

__all__ = ['BagPlayer', 'LEARNER_TOPICS']

LEARNER_TOPICS = ('/ginko/configuration', '/ginko/executed_action')
"""The topics the learner learns from (replay paces them by its acknowledgements)."""
LEARNER, RECORDER = 'ginko_learner', 'ginko_recorder'
BURST = 250
"""Messages between looks at the learner's acknowledgements."""
WINDOW = 2000
"""Most messages sent beyond the learner's acknowledged experiences (its queue holds 10000;
the acknowledgements come every publish_period, 0.1 s by default)."""


class BagPlayer:
    """An rclpy node of its own context that publishes raw messages with flow control.

    Args:
        domain: the graph's ROS_DOMAIN_ID.
        types: the message type of each topic to publish.
        qos: the offered QoS profiles recorded for each topic (ginko_bag's metadata).
        wait: seconds to wait for subscribers and acknowledgements.
        depth: the publishers' history.
        formed: after each message of a stream, how many experiences the learner forms from
            it, given the learner's sensor names (``ginko_lab.experiences.formed_counts``);
            without it nothing is paced by the learner.
        namespace: the graph's namespace: the bag's topics are published under it
            (``/ginko/configuration`` on ``/robot1/ginko/configuration``); '' for none.
    """

    def __init__(self, domain: int, types: dict[str, str], qos: dict[str, Any], *,
                 wait: float, depth: int = 1000,
                 formed: Optional[Callable[[Sequence[Any], Optional[list[str]]],
                                           list[int]]] = None,
                 namespace: str = '') -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from ginko_bag.conversions import import_message_type, subscription_qos
        from ginko_bag.errors import SchemaError
        from ginko_msgs.msg import LearnerStatus
        from ginko_ros.qos import LATCHED, STATUS, reliable

        self._rclpy = rclpy
        self.wait = wait
        self._formed = formed
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('ginko_replay', context=self.context,
                                      namespace=namespace or None)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publishers = {}
        for topic, type_name in types.items():
            try:
                cls = import_message_type(type_name)
            except SchemaError as err:
                raise CommanderError(str(err)) from err
            if qos[topic]:  # as recorded: reliable / transient local only if all offered it
                profile = subscription_qos(tuple(qos[topic]), depth)
            else:  # nothing recorded: ROS's default, reliable and volatile
                profile = reliable(depth)
            self.publishers[topic] = self.node.create_publisher(cls, f'{namespace}{topic}',
                                                                profile)
        self.status: Optional[Any] = None
        self.sensor_names: Optional[list[str]] = None
        self.node.create_subscription(LearnerStatus, 'ginko/learner/status', self._on_status,
                                      STATUS)
        self.node.create_subscription(String, 'ginko/learner/parameters', self._on_params,
                                      LATCHED)

    def _on_status(self, msg: Any) -> None:
        self.status = msg

    def _on_params(self, msg: Any) -> None:
        try:
            self.sensor_names = list(json.loads(msg.data)['sensor_names'])
        except (ValueError, KeyError, TypeError):
            pass

    def spin_until(self, condition, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def _learner_subscribed(self) -> bool:
        """Every topic has subscribers (the learner among them for the learner's topics, and
        the graph's recorder, which discovers topics by polling) and this node's publisher has
        matched all of them: nothing sent from now on is lost."""
        recorder = RECORDER in self.node.get_node_names()
        for topic, publisher in self.publishers.items():
            infos = self.node.get_subscriptions_info_by_topic(publisher.topic_name)
            if not infos or publisher.get_subscription_count() < len(infos):
                return False
            names = {i.node_name for i in infos}
            if topic in LEARNER_TOPICS and LEARNER not in names:
                return False
            if recorder and RECORDER not in names:
                return False
        return True

    def _acked(self) -> int:
        return 0 if self.status is None else int(self.status.experiences)

    def play(self, messages: Sequence[Any], *, rate: Optional[float]) -> dict[str, Any]:
        """Publish every message; rate None is as fast as acknowledgements allow."""
        if not self.spin_until(self._learner_subscribed, self.wait):
            raise CommanderError(
                f'no learner subscribed to {", ".join(self.publishers)} within {self.wait:.0f} s'
                ' (is `scripts/ginko up` running on this domain?)')
        learner = any(t in LEARNER_TOPICS for t in self.publishers)
        if learner:
            self.spin_until(lambda: self.status is not None and self.sensor_names is not None,
                            min(self.wait, 5.0))
        paced = learner and self.status is not None and self._formed is not None
        baseline = self._acked()
        formed = (self._formed(messages, self.sensor_names)
                  if paced and self._formed is not None else [])
        published = dict.fromkeys(self.publishers, 0)
        start = time.monotonic()
        t0 = messages[0].log_time
        for i, message in enumerate(messages):
            if rate is not None:
                due = start + (message.log_time - t0) / 1e9 / rate
                while time.monotonic() < due:
                    self.executor.spin_once(timeout_sec=min(max(due - time.monotonic(), 0), 0.01))
            self.publishers[message.topic].publish(message.data)
            published[message.topic] += 1
            if paced and (i + 1) % BURST == 0 and i >= WINDOW:
                self._wait_learner(baseline + formed[i - WINDOW], formed[-1])
        if not paced:
            self._all_acked()  # at least every reliable subscriber has received everything
        seconds = time.monotonic() - start
        acknowledged = None
        if paced:
            self._wait_learner(baseline + formed[-1], formed[-1], final=True)
            acknowledged = self._acked() - baseline
        return {'messages': len(messages), 'published': published, 'seconds': seconds,
                'expected': formed[-1] if paced else None, 'acknowledged': acknowledged}

    def _all_acked(self) -> None:
        from rclpy.duration import Duration
        for publisher in self.publishers.values():
            publisher.wait_for_all_acked(Duration(seconds=self.wait))

    def _wait_learner(self, target: int, total: int, final: bool = False) -> None:
        """Spin until the learner acknowledged ``target`` experiences; error when it stalls."""
        last, since = self._acked(), time.monotonic()
        while self._acked() < target:
            self.executor.spin_once(timeout_sec=0.01)
            if self._acked() != last:
                last, since = self._acked(), time.monotonic()
            elif time.monotonic() - since > self.wait:
                if final:
                    return
                raise CommanderError(f'the learner stopped acknowledging experiences (at '
                                   f'{last} for {self.wait:.0f} s; {total} to replay)')

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
