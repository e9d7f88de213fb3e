"""ginko_recorder: records every topic of the graph into a rosbag2 MCAP bag.

Like ``ros2 bag record -a`` (Jazzy): it polls the graph every ``poll_period`` seconds and
subscribes to each new topic that has publishers, with raw (serialized) subscriptions whose QoS
is adapted to the publishers' (reliable / transient local only when every publisher offers it,
so latched topics are received and recorded as transient local). The publishers' offered QoS
and the type hash go into the bag for playback. Hidden topics are left out unless
``include_hidden``; ``/rosout`` and ``/parameter_events`` are recorded, as ``-a`` does; the
recorder's own status topic never is.

Parameters:
    output (str, required): The bag folder to create; must not exist or be empty, unless
        ``append``.
    append (bool): Continue the bag already in ``output`` (a recorder restarted after SIGKILL):
        its files are repaired and recording goes on in the next split file ``<name>_<N>.mcap``;
        the final ``metadata.yaml`` lists every file (default false: refuse to touch it).
    topics (str[]): Record only these topics; empty (default) records all.
    exclude (str): Regular expression (``re.search``); matching topics are not recorded.
    include_hidden (bool): Also record hidden topics (``_``-prefixed names, action internals).
        In a namespace (``-r __ns:=/NAME``) only the topics under ``/NAME/`` are recorded:
        another graph on the domain, in another namespace, is not this one's.
    chunk_size (int): Chunk size in bytes (default 786432, rosbag2's).
    max_chunk_age (float): Seconds after which a partly filled chunk is written anyway, bounding
        what a SIGKILL can lose (0 disables; default 2.0).
    depth (int): Subscription history depth (default 10000, the learner's: the simulator's
        execute service publishes its steps in bursts, and a shallower reader loses what it
        has not taken when the machine is loaded).
    poll_period (float): Seconds between graph polls (default 0.5).
    batch_period (float): Pause of the spin loop between wake-ups (default 0.01).
    status_period (float): Seconds between status publications (default 1.0).
    state_topics (str[]): Topics whose publisher republishes its current state while idle
        (relative names resolve in the node's namespace; default ``[ginko/configuration]``,
        the simulator's ``idle_republish_period``): a message byte-identical to the one before
        it there (same stamp, step, episode) is that state again, not a new step: counted in
        the summary line, not written, so a bag holds each step once.

Log time is the receive time: the middleware's reception timestamp (system clock, what the node
clock reads without ``use_sim_time``; with it, the ROS time when the message is taken), publish
time the sender's source timestamp. The spin loop pauses ``batch_period`` between wake-ups and
each callback takes its subscription's whole queue, so at 1 kHz the recorder wakes ~200 times a
second instead of 1000. On SIGINT/SIGTERM it first records what is already queued.

Steps never recorded are counted too: the step numbers of successful ``/ginko/executed_action``
messages run on by one (``ginko_ros.streams.StepGaps``), so a jump is that many steps the bag
will not hold (``steps_unseen`` and ``step_gaps`` in the status, a line in the log).

Every failure is counted and reported: on the latched status topic ``/ginko/recorder/status``
(``std_msgs/String`` JSON, see ``status.RecorderStatus``), in the log, and in the final summary
line. SIGINT and SIGTERM close the bag (``metadata.yaml`` written) and
exit 0; SIGKILL leaves every finished chunk on disk for ``repair_bag``.
"""
from __future__ import annotations

import functools
import re
import signal
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.event_handler import (
    QoSMessageLostInfo, QoSRequestedIncompatibleQoSInfo, SubscriptionEventCallbacks)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from std_msgs.msg import String

from ginko_bag.conversions import (
    import_message_type, qos_from_rclpy, status_message, subscription_qos)
from ginko_bag.errors import BagError, RecorderConfigError
from ginko_bag.repair import continue_bag
from ginko_bag.schemas import message_definition
from ginko_bag.status import STATUS_TOPIC, RecorderStatus, TopicStatus
from ginko_bag.writer import DEFAULT_CHUNK_SIZE, BagWriter
from ginko_ros import qos
from ginko_ros.cdr import CdrError, decode_executed
from ginko_ros.streams import StepGaps

EXECUTED_ACTION_TOPIC = '/ginko/executed_action'
NODE_NAME = 'ginko_recorder'
_MAX_FAILURES = 100  # failure lines kept for the status (counts are never capped)


@dataclass
class _Topic:
    """Mutable per-topic bookkeeping of the node (not exported)."""

    name: str
    msgtype: str
    durability: str
    reliability: str
    publishers: int
    recorded: int = 0
    lost: int = 0
    last_sequence: int | None = None
    subscription: Any = field(default=None, repr=False)
    state: bool = False  # a state topic: skip byte-identical republishes
    republished: int = 0
    last_data: bytes = field(default=b'', repr=False)

    def status(self) -> TopicStatus:
        return TopicStatus(self.name, self.msgtype, self.durability, self.reliability,
                           self.recorded, self.lost, self.publishers)


def _descriptor(description: str, **kwargs: Any) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, **kwargs)


class RecorderNode(Node):
    """Records the graph's topics into one bag; ``close()`` finalises it."""

    def __init__(self, **kwargs: Any) -> None:
        """Read parameters, create the bag and start discovering topics.

        Raises:
            RecorderConfigError: A parameter is missing or invalid.
            BagError: The output folder cannot be created (exists, not writable).
        """
        super().__init__(NODE_NAME, **kwargs)
        self._read_parameters()
        open_bag = continue_bag if self._append else BagWriter  # append: repair, then go on
        self._writer = open_bag(self._output, chunk_size=self._chunk_size,
                                custom_data={'recorder': NODE_NAME})
        self._topics: dict[str, _Topic] = {}
        self._skipped: set[str] = set()
        self._failures: list[str] = []
        self._failure_count = 0
        self._failed_writes = 0
        self._steps = StepGaps()  # steps of /ginko/executed_action never recorded
        self._closed = False
        self._draining = False
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._status_publisher = self.create_publisher(String, STATUS_TOPIC.lstrip('/'),
                                                       qos.LATCHED)
        self._status_topic = self._status_publisher.topic_name
        self._discover()
        self._publish_status()
        self.create_timer(self._poll_period, self._discover)
        self.create_timer(self._status_period, self._publish_status)
        if self._max_chunk_age > 0:
            self.create_timer(min(self._max_chunk_age, 0.5), self._flush_old_chunk)
        self.get_logger().info(f'recording to {self._writer.file_path}')

    # -- parameters -------------------------------------------------------------------------

    def _read_parameters(self) -> None:
        self.declare_parameter('output', Parameter.Type.STRING, _descriptor(
            'Bag folder to create (required; must not exist or be empty).'))
        self.declare_parameter('append', False, _descriptor(
            'Continue an existing bag in output (a restart after a crash): repair it, then '
            'record into its next split file <output>_<N>.mcap.'))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, _descriptor(
            'Topics to record; unset or empty records every topic.'))
        self.declare_parameter('exclude', '', _descriptor(
            'Regular expression (re.search); matching topics are not recorded.'))
        self.declare_parameter('include_hidden', False, _descriptor(
            'Also record hidden topics (names with a token starting with "_").'))
        self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, _descriptor(
            'MCAP chunk size in bytes; each finished chunk is fsynced.',
            integer_range=[IntegerRange(from_value=1, to_value=2**31 - 1, step=1)]))
        self.declare_parameter('max_chunk_age', 2.0, _descriptor(
            'Seconds after which a partly filled chunk is written anyway (0: never).',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0)]))
        self.declare_parameter('depth', 10_000, _descriptor(
            'History depth of the recording subscriptions.',
            integer_range=[IntegerRange(from_value=1, to_value=100000, step=1)]))
        self.declare_parameter('poll_period', 0.5, _descriptor(
            'Seconds between graph polls for new topics.',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)]))
        self.declare_parameter('batch_period', 0.010, _descriptor(
            'Seconds the spin loop pauses between wake-ups so messages arrive in batches and '
            'are taken together (0: wake per message, ~3x the CPU at 1 kHz).',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=0.1)]))
        self.declare_parameter('state_topics', ['ginko/configuration'], _descriptor(
            'Topics republished while idle: a message byte-identical to the one before it '
            'there is the same state again, counted and not written.'))
        self.declare_parameter('status_period', 1.0, _descriptor(
            'Seconds between status publications on /ginko/recorder/status.',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=60.0)]))
        try:
            self._output = str(self.get_parameter('output').value)
        except ParameterUninitializedException as err:
            raise RecorderConfigError(
                'parameter output (the bag folder to create) is required: '
                '--ros-args -p output:=PATH') from err
        if not self._output.strip():
            raise RecorderConfigError('parameter output must be a folder path, got ""')
        self._append = bool(self.get_parameter('append').value)
        try:
            topics = self.get_parameter('topics').value or []
        except ParameterUninitializedException:
            topics = []
        self._only = frozenset(t if t.startswith('/') else f'/{t}' for t in topics if t)
        pattern = str(self.get_parameter('exclude').value)
        try:
            self._exclude = re.compile(pattern) if pattern else None
        except re.error as err:
            raise RecorderConfigError(
                f'parameter exclude is not a regular expression: {err}') from err
        self._include_hidden = bool(self.get_parameter('include_hidden').value)
        namespace = self._namespace = self.get_namespace().rstrip('/')
        self._state_topics = frozenset(
            t if t.startswith('/') else f'{namespace}/{t}'
            for t in self.get_parameter('state_topics').value or [] if t)
        self._chunk_size = int(self.get_parameter('chunk_size').value)
        self._max_chunk_age = float(self.get_parameter('max_chunk_age').value)
        self._depth = int(self.get_parameter('depth').value)
        self._poll_period = float(self.get_parameter('poll_period').value)
        self._status_period = float(self.get_parameter('status_period').value)
        self.batch_period = float(self.get_parameter('batch_period').value)

    # -- discovery --------------------------------------------------------------------------

    def _wanted(self, name: str) -> bool:
        if name == self._status_topic or name in self._skipped:
            return False
        if self._namespace and not name.startswith(self._namespace + '/'):
            return False  # another graph's (another namespace on this domain)
        if self._only and name not in self._only:
            return False
        if not self._include_hidden and topic_or_service_is_hidden(name):
            return False
        return self._exclude is None or not self._exclude.search(name)

    def _discover(self) -> None:
        """Subscribe to new topics that have publishers; refresh publisher counts."""
        if self._closed or self._draining:
            return
        for name, types in self.get_topic_names_and_types():
            topic = self._topics.get(name)
            if topic is not None:
                count = self.count_publishers(name)
                if count != topic.publishers:
                    topic.publishers = count
                    topic.last_sequence = None  # sequence numbers are per publisher
                continue
            if not self._wanted(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if publishers:
                self._subscribe(name, types, publishers)

    def _subscribe(self, name: str, types: list[str], publishers: list[Any]) -> None:
        msgtype = types[0]
        if len(types) > 1:
            self._fail(f'{name} has several types {types}: recording {msgtype} only')
        try:
            msg_class = import_message_type(msgtype)
            definition = message_definition(msgtype)
        except BagError as err:
            self._skipped.add(name)
            self._fail(f'{name} not recorded: {err}')
            return
        offered = [qos_from_rclpy(p.qos_profile) for p in publishers if p.topic_type == msgtype]
        for publisher in publishers:
            offered_hash = str(publisher.topic_type_hash)
            if definition.type_hash and offered_hash.startswith('RIHS01_') and \
                    offered_hash != definition.type_hash:
                self._fail(f'{name}: publisher {publisher.node_name} has type hash '
                           f'{offered_hash}, the installed {msgtype} {definition.type_hash}')
        qos = subscription_qos(offered, self._depth)
        try:
            self._writer.add_topic(name, msgtype, offered_qos_profiles=offered,
                                   definition=definition)
        except BagError as err:
            self._skipped.add(name)
            self._fail(f'{name} not recorded: {err}')
            return
        topic = _Topic(name, msgtype, qos.durability.name.lower(), qos.reliability.name.lower(),
                       len(publishers), state=name in self._state_topics)
        events = SubscriptionEventCallbacks(
            message_lost=functools.partial(self._on_message_lost, topic),
            incompatible_qos=functools.partial(self._on_incompatible_qos, topic))
        topic.subscription = self.create_subscription(
            msg_class, name, self._callback(topic), qos, raw=True, event_callbacks=events)
        self._topics[name] = topic
        self.get_logger().info(
            f'recording {name} [{msgtype}] {topic.reliability} {topic.durability} '
            f'from {len(publishers)} publisher(s)')

    # -- callbacks --------------------------------------------------------------------------

    def _callback(self, topic: _Topic) -> Any:
        """The subscription callback: record the message, then every one already queued.

        Taking the queue empty in one callback (as the executor's own ``_take_subscription``
        takes one message) costs ~25 us a message instead of a full executor wake-up (~350 us
        on these machines), which is what lets the recorder keep up at several kHz.
        """
        write = self._writer.write
        name = topic.name
        executed = name.endswith(EXECUTED_ACTION_TOPIC)  # in the graph's namespace too
        clock = self.get_clock()
        sim_time = self._sim_time

        def record(data: bytes, info: dict[str, Any]) -> None:
            if sim_time:
                log_time = clock.now().nanoseconds
            else:
                log_time = info.get('received_timestamp') or time.time_ns()
            sequence = info.get('publication_sequence_number') or 0
            last = topic.last_sequence
            if sequence and topic.publishers == 1:
                if last is not None and sequence > last + 1:
                    self._on_gap(topic, sequence - last - 1)
                topic.last_sequence = sequence
            if topic.state:
                if data == topic.last_data:  # the idle state again: no step
                    topic.republished += 1
                    return
                topic.last_data = bytes(data)
            try:
                write(name, data, log_time, info.get('source_timestamp') or log_time, sequence)
            except BagError as err:
                self._on_write_error(topic, err)
                return
            topic.recorded += 1
            if executed:
                self._see_step(data)

        def on_message(data: bytes, info: dict[str, Any]) -> None:
            record(data, info)
            subscription = topic.subscription
            handle = getattr(subscription, 'handle', None)
            if handle is None:
                return
            for _ in range(self._depth):
                with handle:
                    taken = handle.take_message(subscription.msg_type, True)
                if taken is None:
                    return
                record(*taken)

        return on_message

    def _see_step(self, data: bytes) -> None:
        try:
            executed = decode_executed(data)
        except CdrError:
            return  # recorded as it came; the learner and relearn say what is wrong with it
        if not executed.success:
            return
        missing = self._steps.see(executed.step)
        if missing:
            self._fail(f'{EXECUTED_ACTION_TOPIC}: {missing} step(s) before step '
                       f'{executed.step} never reached the recorder ({self._steps.unseen} '
                       f'in {self._steps.gaps} gaps so far)')

    def _on_gap(self, topic: _Topic, missing: int) -> None:
        topic.lost += missing
        self._fail(f'{topic.name}: {missing} message(s) lost before reaching the recorder '
                   '(publisher sequence gap)')

    def _on_message_lost(self, topic: _Topic, info: QoSMessageLostInfo) -> None:
        topic.lost += int(info.total_count_change)
        self._fail(f'{topic.name}: DDS reports {info.total_count_change} message(s) lost')

    def _on_incompatible_qos(self, topic: _Topic, info: QoSRequestedIncompatibleQoSInfo) -> None:
        self._fail(f'{topic.name}: a publisher offers QoS incompatible with the recorder '
                   f'(policy {info.last_policy_kind}); its messages are not recorded')

    def _on_write_error(self, topic: _Topic, err: BagError) -> None:
        self._failed_writes += 1 + err.lost
        self._fail(f'{topic.name}: write failed: {err}')

    def _fail(self, line: str) -> None:
        """Count and report a problem; the first lines are kept for the status."""
        self._failure_count += 1
        if len(self._failures) < _MAX_FAILURES:
            self._failures.append(line)
        if self._failure_count <= _MAX_FAILURES or self._failure_count % 1000 == 0:
            self.get_logger().warning(f'{line} [failure {self._failure_count}]')

    def _flush_old_chunk(self) -> None:
        if self._closed or self._writer.chunk_age < self._max_chunk_age:
            return
        try:
            self._writer.flush()
        except BagError as err:
            self._failed_writes += err.lost
            self._fail(f'flushing a chunk failed: {err}')

    # -- status -----------------------------------------------------------------------------

    def status(self) -> RecorderStatus:
        """What has been recorded and lost so far."""
        topics = tuple(t.status() for t in self._topics.values())
        return RecorderStatus(
            output=str(self._output),
            state='closed' if self._closed else 'recording',
            recorded=sum(t.recorded for t in topics),
            lost=sum(t.lost for t in topics) + self._failed_writes,
            failed_writes=self._failed_writes,
            pending=0 if self._closed else self._writer.pending_messages,
            topics=topics,
            failures=tuple(self._failures),
            steps_unseen=self._steps.unseen,
            step_gaps=self._steps.gaps,
        )

    def _publish_status(self) -> None:
        if self.context.ok():
            self._status_publisher.publish(status_message(self.status()))

    def summary_line(self) -> str:
        """The final one-line report."""
        status = self.status()
        per_topic = ', '.join(f'{t.name}: {t.recorded}' for t in status.topics) or 'no topics'
        republished = ', '.join(f'{t.name}: {t.republished}' for t in self._topics.values()
                                if t.republished)
        return (f'{status.state} {status.output}: recorded {status.recorded} messages on '
                f'{len(status.topics)} topics ({per_topic}); lost {status.lost}; '
                f'{status.steps_unseen} steps never recorded; '
                f'{self._failure_count} failure(s)'
                + (f'; idle republishes not written ({republished})' if republished else ''))

    def drain(self, executor: Any, timeout: float = 2.0) -> None:
        """Record what is already queued before closing, so a stop drops nothing received."""
        self._draining = True
        deadline = time.monotonic() + timeout
        idle = 0
        while idle < 3 and time.monotonic() < deadline and self.context.ok():
            before = self._writer.message_count + self._failed_writes
            executor.spin_once(timeout_sec=0.02)
            idle = idle + 1 if self._writer.message_count + self._failed_writes == before else 0

    def close(self) -> None:
        """Finish the bag (last chunk, summary, metadata.yaml) and report; idempotent."""
        if self._closed:
            return
        for topic in self._topics.values():
            if topic.subscription is not None:
                self.destroy_subscription(topic.subscription)
                topic.subscription = None
        try:
            self._writer.close()
        except BagError as err:
            self._failed_writes += err.lost
            self._fail(f'closing the bag failed: {err}')
        self._closed = True
        try:
            self._publish_status()
        except Exception:  # noqa: BLE001 - the context may be shutting down; the log still has it
            pass
        self.get_logger().info(self.summary_line())


class _Stop:
    """SIGINT/SIGTERM set this; the spin loop checks it between waits (at most 0.1 s apart).

    rclpy's own handlers would shut the context down first, and then the final status could not
    be published nor the summary reach /rosout; handling the signals here closes the bag while
    the node still works. Setting SIGINT explicitly also undoes the SIG_IGN a background process
    inherits from a non-interactive shell.
    """

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, _frame: Any) -> None:
        self.signal = signum


def main(args: list[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM; exit 0 after closing the bag, 2 on bad setup."""
    stop = _Stop()
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: RecorderNode | None = None
    code = 0
    try:
        node = RecorderNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while stop.signal is None and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            if node.batch_period:
                time.sleep(node.batch_period)
        node.drain(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BagError as err:  # RecorderConfigError among them
        print(f'{NODE_NAME}: {err}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.close()
            if node.status().failed_writes:
                code = code or 1
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


if __name__ == '__main__':
    sys.exit(main())
