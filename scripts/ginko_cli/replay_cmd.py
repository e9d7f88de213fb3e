"""`scripts/ginko replay BAG`: a bag's configurations and actions back onto a running graph.

Like `ros2 bag play`: the recorded CDR bytes are published unchanged (rclpy publishes bytes
as serialized messages) with the recorded QoS, in recorded (log-time) order, at recorded speed
times `--rate`, so a running learner learns the same stream again. Unlike `ros2 bag play` it
never outruns the learner: it waits for the learner to subscribe before the first message and
keeps what it sends within a window of the experiences the learner has acknowledged on
/ginko/learner/status (it knows how many experiences each prefix of the stream forms), so even
`--fast` loses nothing; at the end it waits for the learner to acknowledge everything. (DDS-level
acknowledgements, ``wait_for_all_acked``, arrive only with Fast DDS's 3 s heartbeats: they are
used only at the end, when no learner listens.)
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any, Optional, Sequence

from ginko_cli import CommandError
from ginko_cli.bag_cmd import resolve_bag

DEFAULT_TOPICS = ('/ginko/configuration', '/ginko/executed_action')
CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC = DEFAULT_TOPICS
LEARNER, RECORDER = 'ginko_learner', 'ginko_recorder'
BURST = 250
"""Messages between looks at the learner's acknowledgements."""
WINDOW = 2000
"""Most messages sent beyond the learner's acknowledged experiences (its queue holds 10000;
the acknowledgements come every publish_period, 0.1 s by default)."""
MAX_DEPTH = 1_000_000
"""Publisher history cap: reliable delivery retransmits only what the history still holds, and
DDS acknowledgements lag by a heartbeat (3 s), so the history keeps every message replayed."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, metavar='BAG',
                        help='a bag folder, an .mcap file, or a run folder holding bag/')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID of the graph (default: ROS_DOMAIN_ID or the newest '
                        'run\'s)')
    pace = parser.add_mutually_exclusive_group()
    pace.add_argument('--rate', type=float, default=1.0, metavar='R',
                      help='speed factor over the recorded timing (default 1: recorded speed)')
    pace.add_argument('--fast', action='store_true',
                      help='as fast as the learner acknowledges, without the recorded timing')
    parser.add_argument('--topics', nargs='+', default=list(DEFAULT_TOPICS), metavar='TOPIC',
                        help='topics to publish (default: %(default)s)')
    parser.add_argument('--salvage', action='store_true',
                        help='replay the readable part of a truncated bag')
    parser.add_argument('--wait', type=float, default=30.0, metavar='S',
                        help='seconds to wait for subscribers and acknowledgements')


def run(args: argparse.Namespace) -> int:
    from ginko_bag.errors import BagError
    from ginko_cli.graph import find_domain

    if not args.fast and not (args.rate > 0 and args.rate < float('inf')):
        raise CommandError(f'--rate must be a positive number, got {args.rate}')
    bag, _ = resolve_bag(args.bag)
    topics = [t if t.startswith('/') else f'/{t}' for t in args.topics]
    try:
        messages, types, qos = read_replay(bag, topics, salvage=args.salvage)
    except BagError as err:
        raise CommandError(str(err)) from err
    if not messages:
        raise CommandError(f'{bag} holds no messages of {", ".join(topics)}')
    domain = find_domain(args.domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    player = Player(domain, types, qos, wait=args.wait,
                    depth=max(1, min(len(messages), MAX_DEPTH)))
    try:
        stats = player.play(messages, rate=None if args.fast else args.rate)
    finally:
        player.close()
    counts = ', '.join(f'{t}: {n}' for t, n in stats['published'].items())
    line = (f'replayed {stats["messages"]} messages ({counts}) of {bag} onto domain {domain} in '
            f'{stats["seconds"]:.2f} s ({stats["messages"] / max(stats["seconds"], 1e-9):,.0f} '
            'messages/s)')
    if stats['expected'] is not None:
        line += (f'; the learner acknowledged {stats["acknowledged"]} of the '
                 f'{stats["expected"]} experiences the stream forms')
    print(line)
    if stats['expected'] is not None and stats['acknowledged'] < stats['expected']:
        raise CommandError(f'the learner acknowledged only {stats["acknowledged"]} of '
                           f'{stats["expected"]} experiences within {args.wait:.0f} s')
    return 0


def read_replay(bag: Path, topics: Sequence[str], *, salvage: bool = False
                ) -> tuple[list[Any], dict[str, str], dict[str, Any]]:
    """The topics' messages in log-time order (stable), their types and recorded QoS."""
    from ginko_bag.reader import BagReader

    reader = BagReader(bag, salvage=salvage)
    recorded = {t.name: t for t in reader.topics}
    missing = [t for t in topics if t not in recorded]
    if missing:
        raise CommandError(f'{bag} records no {", ".join(missing)}; it has '
                           f'{", ".join(sorted(recorded)) or "no topics"}')
    messages = list(reader.messages(topics=topics))
    if any(b.log_time < a.log_time for a, b in zip(messages, messages[1:])):
        messages.sort(key=lambda m: m.log_time)  # stable: equal times keep file order
    return (messages, {t: recorded[t].type for t in topics},
            {t: recorded[t].offered_qos_profiles for t in topics})


def expected_experiences(messages: Sequence[Any], sensor_names: Optional[Sequence[str]]
                         ) -> list[int]:
    """After each message, how many experiences the live learner has formed from the stream."""
    from ginko_learner.experience import ExperienceBuilder
    from ginko_learner.relearn import decode_configuration, decode_executed_action

    builder = ExperienceBuilder()
    names = tuple(sensor_names) if sensor_names is not None else None
    out = []
    formed = 0
    for m in messages:
        if m.topic == CONFIGURATION_TOPIC:
            c = decode_configuration(m.data)
            if names is None or c.names == names:
                formed += len(builder.add_configuration(c.episode, c.step, c.values))
        elif m.topic == EXECUTED_ACTION_TOPIC:
            a = decode_executed_action(m.data)
            if a.success:
                formed += len(builder.add_action(a.episode, a.step, a.action))
        out.append(formed)
    return out


class Player:
    """An rclpy node of its own context that publishes raw messages with flow control."""

    def __init__(self, domain: int, types: dict[str, str], qos: dict[str, Any], *,
                 wait: float, depth: int = 1000) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import String

        from ginko_bag.conversions import import_message_type, subscription_qos
        from ginko_bag.errors import SchemaError
        from ginko_msgs.msg import LearnerStatus

        self._rclpy = rclpy
        self.wait = wait
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('ginko_replay', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.publishers = {}
        for topic, type_name in types.items():
            try:
                cls = import_message_type(type_name)
            except SchemaError as err:
                raise CommandError(str(err)) from err
            if qos[topic]:  # as recorded: reliable / transient local only if all offered it
                profile = subscription_qos(tuple(qos[topic]), depth)
            else:  # nothing recorded: ROS's default, reliable and volatile
                profile = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, depth=depth,
                                     history=HistoryPolicy.KEEP_LAST,
                                     durability=DurabilityPolicy.VOLATILE)
            self.publishers[topic] = self.node.create_publisher(cls, topic, profile)
        self.status: Optional[Any] = None
        self.sensor_names: Optional[list[str]] = None
        self.node.create_subscription(LearnerStatus, '/ginko/learner/status', self._on_status,
                                      10)
        latched = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, depth=1,
                             history=HistoryPolicy.KEEP_LAST,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, '/ginko/learner/parameters', self._on_params,
                                      latched)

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
            infos = self.node.get_subscriptions_info_by_topic(topic)
            if not infos or publisher.get_subscription_count() < len(infos):
                return False
            names = {i.node_name for i in infos}
            if topic in DEFAULT_TOPICS and LEARNER not in names:
                return False
            if recorder and RECORDER not in names:
                return False
        return True

    def _acked(self) -> int:
        return 0 if self.status is None else int(self.status.experiences)

    def play(self, messages: Sequence[Any], *, rate: Optional[float]) -> dict[str, Any]:
        """Publish every message; rate None is as fast as acknowledgements allow."""
        if not self.spin_until(self._learner_subscribed, self.wait):
            raise CommandError(
                f'no learner subscribed to {", ".join(self.publishers)} within {self.wait:.0f} s'
                ' (is `scripts/ginko up` running on this domain?)')
        learner = any(t in DEFAULT_TOPICS for t in self.publishers)
        if learner:
            self.spin_until(lambda: self.status is not None and self.sensor_names is not None,
                            min(self.wait, 5.0))
        paced = learner and self.status is not None
        baseline = self._acked()
        formed = expected_experiences(messages, self.sensor_names) if paced else []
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
                raise CommandError(f'the learner stopped acknowledging experiences (at '
                                   f'{last} for {self.wait:.0f} s; {total} to replay)')

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
