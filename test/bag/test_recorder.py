"""The recorder node over ROS: a real graph on a private domain, the node as a subprocess."""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Callable

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from ginko_bag.metadata import REQUIRED_FIELDS, parse_qos_profiles, read_metadata
from ginko_bag.reader import BagReader
from ginko_bag.repair import repair_bag
from ginko_bag.status import STATUS_TOPIC, RecorderStatus

pytestmark = pytest.mark.ros

CONFIG_TOPIC = '/ginko/configuration'
STEPS = 300


def _latched() -> Any:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _watch_status(graph: Any) -> list[RecorderStatus]:
    from std_msgs.msg import String

    statuses: list[RecorderStatus] = []
    graph.node.create_subscription(
        String, STATUS_TOPIC, lambda m: statuses.append(RecorderStatus.from_json(m.data)),
        _latched())
    return statuses


def _recorded(statuses: list[RecorderStatus], topic: str) -> int:
    if not statuses:
        return -1
    try:
        return statuses[-1].topic(topic).recorded
    except KeyError:
        return -1


def _publish_configurations(graph: Any, steps: int) -> Any:
    """Create the configuration publisher now (a topic appearing late) and publish ``steps``."""
    from rclpy.qos import QoSProfile

    from ginko_msgs.msg import Configuration

    publisher = graph.node.create_publisher(Configuration, CONFIG_TOPIC, QoSProfile(depth=1000))
    graph.spin_until(lambda: publisher.get_subscription_count() > 0, 15,
                     'the recorder to subscribe to the configuration topic')
    for step in range(steps):
        publisher.publish(Configuration(step=step, names=['x', 'y'],
                                        values=[float(step), 0.5], episode=2))
        if step % 50 == 0:
            graph.executor.spin_once(timeout_sec=0.001)
    return publisher


def test_recorded_bag_is_a_complete_rosbag2_bag_and_sigterm_closes_it(
        graph: Any, start_recorder: Callable[..., Any]) -> None:
    from rosbags.highlevel import AnyReader

    from ginko_msgs.msg import Model
    from visualization_msgs.msg import Marker, MarkerArray

    markers = graph.node.create_publisher(MarkerArray, '/ginko/markers', _latched())
    model = graph.node.create_publisher(Model, '/ginko/model', _latched())
    markers.publish(MarkerArray(markers=[Marker(ns='world', id=7)]))
    model.publish(Model(actions=['right', 'up'], version=3))  # both before the recorder starts
    statuses = _watch_status(graph)
    recorder = start_recorder()
    graph.spin_until(lambda: _recorded(statuses, '/ginko/markers') == 1 and
                     _recorded(statuses, '/ginko/model') == 1, 20, 'latched messages recorded')
    _publish_configurations(graph, STEPS)
    graph.spin_until(lambda: _recorded(statuses, CONFIG_TOPIC) == STEPS, 15,
                     f'{STEPS} configurations recorded')
    assert recorder.stop(signal.SIGTERM) == 0
    assert 'closed' in recorder.output_text()
    status = statuses[-1]
    assert status.lost == 0 and status.failed_writes == 0
    bag = recorder.output

    # metadata.yaml: version 9, every field, counts equal to the file's
    metadata = read_metadata(bag)
    raw = (bag / 'metadata.yaml').read_text()
    assert all(f'\n  {name}:' in raw for name in REQUIRED_FIELDS)
    assert metadata.version == 9 and metadata.relative_file_paths == ('run_0.mcap',)
    with open(bag / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
    counts = summary.statistics.channel_message_counts
    channels = {c.topic: c for c in summary.channels.values()}
    assert {t.name: t.message_count for t in metadata.topics} == {
        c.topic: counts.get(c.id, 0) for c in summary.channels.values()}
    assert metadata.message_count == summary.statistics.message_count

    # ros2msg schemas, cdr channels, the publishers' QoS: latched topics as transient_local
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    for topic, durability in (('/ginko/markers', 'transient_local'),
                              ('/ginko/model', 'transient_local'), (CONFIG_TOPIC, 'volatile')):
        channel = channels[topic]
        assert channel.message_encoding == 'cdr'
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        (offered,) = parse_qos_profiles(channel.metadata['offered_qos_profiles'])
        assert offered.durability == durability and offered.reliability == 'reliable'
        assert metadata.topic(topic).offered_qos_profiles == (offered,)

    # rosbags deserialises every message with the bag's own definitions
    with AnyReader([bag]) as any_reader:
        decoded = [(c.topic, any_reader.deserialize(raw_data, c.msgtype), t)
                   for c, t, raw_data in any_reader.messages()]
    assert len(decoded) == metadata.message_count
    configurations = [m for topic, m, _ in decoded if topic == CONFIG_TOPIC]
    assert [c.step for c in configurations] == list(range(STEPS))
    assert list(configurations[-1].values) == [STEPS - 1.0, 0.5]
    assert [m.markers[0].ns for topic, m, _ in decoded if topic == '/ginko/markers'] == ['world']
    assert [list(m.actions) for topic, m, _ in decoded if topic == '/ginko/model'] == [
        ['right', 'up']]

    # log time is the receive time, publish time the sender's
    messages = list(BagReader(bag).messages([CONFIG_TOPIC]))
    assert all(m.log_time >= m.publish_time > 0 for m in messages)
    assert [m.sequence for m in messages] == list(range(1, STEPS + 1))


def test_sigint_closes_the_bag_and_exits_0(graph: Any,
                                           start_recorder: Callable[..., Any]) -> None:
    statuses = _watch_status(graph)
    recorder = start_recorder()
    graph.spin_until(lambda: bool(statuses), 20, 'the recorder status')
    assert recorder.stop(signal.SIGINT) == 0
    assert read_metadata(recorder.output).version == 9
    assert BagReader(recorder.output).files[0].complete


def _stream_count(path: Path) -> dict[int, int]:
    """Messages per channel id that the mcap StreamReader reads before the file ends."""
    counts: dict[int, int] = {}
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True).records:
                inner = breakup_chunk(record) if isinstance(record, Chunk) else [record]
                for item in inner:
                    if isinstance(item, Message):
                        counts[item.channel_id] = counts.get(item.channel_id, 0) + 1
        except Exception:  # noqa: BLE001 - no footer: the stream just ends
            pass
    return counts


def test_sigkill_mid_run_then_repair_saves_every_message_of_complete_chunks(
        graph: Any, start_recorder: Callable[..., Any]) -> None:
    statuses = _watch_status(graph)
    recorder = start_recorder(chunk_size=2048, max_chunk_age=0.0,
                              exclude='^/(rosout|parameter_events)$')
    graph.spin_until(lambda: bool(statuses), 20, 'the recorder status')
    steps = 307  # not a multiple of the ~20 messages a 2 KiB chunk holds: one stays pending
    _publish_configurations(graph, steps)
    graph.spin_until(lambda: _recorded(statuses, CONFIG_TOPIC) == steps, 15,
                     f'{steps} configurations recorded')
    pending = statuses[-1].pending
    assert recorder.stop(signal.SIGKILL) == -signal.SIGKILL
    file = recorder.output / 'run_0.mcap'
    assert not (recorder.output / 'metadata.yaml').exists()

    expected = sum(_stream_count(file).values())
    report = repair_bag(recorder.output)
    assert report.messages_saved == expected == steps - pending
    assert 0 < expected < steps
    assert set(report.topics) == {CONFIG_TOPIC}
    repaired = BagReader(recorder.output)
    assert [repaired.deserialize(m).step for m in repaired.messages()] == list(range(expected))
    assert read_metadata(recorder.output).message_count == expected


def test_bad_parameters_exit_2_with_one_line(ros_env: dict[str, str], python: str,
                                             tmp_path: Path) -> None:
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'x').write_text('x')
    for args, expected in (([], 'parameter output'),
                           (['-p', f'output:={tmp_path / "taken"}'], 'already exists'),
                           (['-p', f'output:={tmp_path / "new"}', '-p', 'exclude:=('],
                            'not a regular expression')):
        done = subprocess.run([python, '-m', 'ginko_bag.recorder_node', '--ros-args', *args],
                              env=ros_env, capture_output=True, text=True, timeout=30)
        assert done.returncode == 2, done.stderr
        lines = [line for line in done.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and expected in lines[0], done.stderr


def test_recorder_restarted_with_append_continues_the_killed_bag(
        graph: Any, start_recorder: Callable[..., Any]) -> None:
    statuses = _watch_status(graph)
    first = start_recorder(chunk_size=2048, exclude='^/(rosout|parameter_events)$')
    graph.spin_until(lambda: bool(statuses), 20, 'the first recorder status')
    publisher = _publish_configurations(graph, 100)
    graph.spin_until(lambda: _recorded(statuses, CONFIG_TOPIC) == 100, 15, '100 recorded')
    assert first.stop(signal.SIGKILL) == -signal.SIGKILL
    saved = sum(_stream_count(first.output / 'run_0.mcap').values())

    statuses.clear()
    second = start_recorder(append='true', exclude='^/(rosout|parameter_events)$')
    graph.spin_until(lambda: _recorded(statuses, CONFIG_TOPIC) == 0, 20,
                     'the restarted recorder to subscribe')
    from ginko_msgs.msg import Configuration

    # The new subscription matches the publisher some time after it exists (and the killed one
    # may still count as matched until its lease ends): publish until the first one arrives.
    step = 100
    while _recorded(statuses, CONFIG_TOPIC) < 1:
        assert step < 1000, 'the restarted recorder received nothing'
        publisher.publish(Configuration(step=step, names=['x', 'y'], values=[0.0, 0.0]))
        step += 1
        graph.executor.spin_once(timeout_sec=0.01)
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:  # let the loop's last messages land
        graph.executor.spin_once(timeout_sec=0.01)
    received = _recorded(statuses, CONFIG_TOPIC)
    last = max(step, 150)
    for rest in range(step, last):
        publisher.publish(Configuration(step=rest, names=['x', 'y'], values=[0.0, 0.0]))
    graph.spin_until(lambda: _recorded(statuses, CONFIG_TOPIC) >= received + last - step, 15,
                     'the rest of the configurations recorded')
    assert second.stop(signal.SIGTERM) == 0

    metadata = read_metadata(second.output)
    assert metadata.relative_file_paths == ('run_0.mcap', 'run_1.mcap')
    reader = BagReader(second.output)
    steps = [reader.deserialize(m).step for m in reader.messages([CONFIG_TOPIC])]
    resumed = steps[saved]
    assert 100 <= resumed < last
    assert steps == list(range(saved)) + list(range(resumed, last))
    assert metadata.topic(CONFIG_TOPIC).message_count == len(steps)


def test_steps_that_never_reached_the_recorder_are_counted_and_logged(
        graph: Any, start_recorder: Callable[..., Any]) -> None:
    """Issue 17 item 3: a jump in the executed actions' step numbers is that many steps the bag
    will not hold; the status, the log and the summary line say so."""
    from rclpy.qos import QoSProfile

    from ginko_msgs.msg import ExecutedAction

    statuses = _watch_status(graph)
    recorder = start_recorder()
    publisher = graph.node.create_publisher(ExecutedAction, '/ginko/executed_action',
                                            QoSProfile(depth=1000))
    graph.spin_until(lambda: publisher.get_subscription_count() > 0, 15, 'the recorder')
    graph.spin_until(lambda: False, 0.5)
    for step, success in ((1, True), (2, True), (2, False), (6, True), (6, True), (7, True),
                          (10, True), (0, True), (1, True)):  # 0, 1: a restarted simulator
        publisher.publish(ExecutedAction(step=step, action='move_up', success=success))
    graph.spin_until(lambda: _recorded(statuses, '/ginko/executed_action') == 9, 15,
                     'nine actions recorded')
    graph.spin_until(lambda: statuses[-1].steps_unseen == 3 + 2, 15, 'the gaps counted')
    assert statuses[-1].step_gaps == 2
    assert recorder.stop() == 0
    text = recorder.output_text()
    assert '3 step(s) before step 6 never reached the recorder' in text
    assert '5 steps never recorded' in text
