#!/usr/bin/env python3
"""Benchmark the GINKO recorder: a 1 kHz configuration stream recorded with nothing lost.

Two measurements in one run:

1. Live: this process publishes ``ginko_msgs/msg/Configuration`` on ``/ginko/configuration``
   at ``--rate`` Hz for ``--seconds`` s (reliable, depth 1000, paced by a deadline loop) into
   ``ginko_recorder`` running in another process; the recorder is stopped with SIGTERM by PID and
   the bag read back: recorded = distinct configuration steps in the bag, lost = published -
   recorded.
2. Offline: raw write rate of ``BagWriter.write`` against rosbags'
   ``Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)`` on the same serialized bytes,
   including open and close, alternating, median of ``--repeats``.

Prints a table; the last line is one JSON object with ``published``, ``recorded``, ``lost``,
``write_per_s``, ``rosbags_write_per_s`` (and a few more figures).

Usage: ``python bench/recorder.py [--seconds 60] [--rate 1000] [--domain 210]`` with
``ginko_bag`` and ``ginko_msgs`` importable (a sourced workspace, or ``PYTHONPATH``).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TOPIC = '/ginko/configuration'
CONFIGURATION = 'ginko_msgs/msg/Configuration'


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0,
                        help='duration of the live stream (default 60)')
    parser.add_argument('--rate', type=float, default=1000.0, help='publish rate in Hz')
    parser.add_argument('--domain', type=int, default=210, help='ROS_DOMAIN_ID to use')
    parser.add_argument('--offline-messages', type=int, default=200_000,
                        help='messages per offline write run')
    parser.add_argument('--repeats', type=int, default=3, help='offline runs per writer')
    parser.add_argument('--keep', type=Path, default=None,
                        help='copy the recorded bag to this folder')
    return parser.parse_args(argv)


def _configuration_bytes(step: int) -> bytes:
    from rclpy.serialization import serialize_message

    from ginko_msgs.msg import Configuration

    return serialize_message(Configuration(step=step, names=['x', 'y'],
                                           values=[0.25 * step, -0.5], episode=1))


# -- offline -------------------------------------------------------------------------------


def _ginko_write(folder: Path, data: bytes, count: int) -> float:
    from ginko_bag.writer import BagWriter

    start = time.perf_counter()
    writer = BagWriter(folder)
    writer.add_topic(TOPIC, CONFIGURATION)
    write = writer.write
    for i in range(count):
        write(TOPIC, data, i, i)
    writer.close()
    return count / (time.perf_counter() - start)


def _rosbags_write(folder: Path, data: bytes, count: int) -> float:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from ginko_bag.schemas import message_definition

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(message_definition(CONFIGURATION).text, CONFIGURATION))
    start = time.perf_counter()
    with Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection(TOPIC, CONFIGURATION, typestore=store)
        write = writer.write
        for i in range(count):
            write(connection, i, data)
    return count / (time.perf_counter() - start)


def offline(count: int, repeats: int, work: Path) -> dict[str, float]:
    """Median messages/s of both writers on identical bytes, alternating to share the noise."""
    data = _configuration_bytes(1)
    ours, theirs = [], []
    for run in range(repeats):
        for name, func, rates in (('ginko', _ginko_write, ours),
                                  ('rosbags', _rosbags_write, theirs)):
            folder = work / f'offline_{name}_{run}'
            rates.append(func(folder, data, count))
            shutil.rmtree(folder)
    return {'write_per_s': statistics.median(ours),
            'rosbags_write_per_s': statistics.median(theirs),
            'message_bytes': len(data)}


# -- live ----------------------------------------------------------------------------------


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (Linux /proc), 0 if unavailable."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return 0.0


def live(seconds: float, rate: float, domain: int, work: Path,
         keep: Path | None) -> dict[str, Any]:
    """Publish the stream into a recorder process and count what the bag holds."""
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from ginko_bag.reader import BagReader
    from ginko_bag.status import STATUS_TOPIC, RecorderStatus
    from ginko_msgs.msg import Configuration

    output = work / 'live'
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    recorder = subprocess.Popen(
        [sys.executable, '-m', 'ginko_bag.recorder_node', '--ros-args', '-p',
         f'output:={output}', '-p', 'status_period:=0.2'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init(domain_id=domain)
    node = rclpy.create_node('ginko_bench_recorder_publisher')
    statuses: list[RecorderStatus] = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, STATUS_TOPIC,
                             lambda m: statuses.append(RecorderStatus.from_json(m.data)), latched)
    publisher = node.create_publisher(Configuration, TOPIC, QoSProfile(depth=1000))
    try:
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline or recorder.poll() is not None:
                raise RuntimeError('the recorder did not subscribe within 30 s')
            rclpy.spin_once(node, timeout_sec=0.05)
        cpu_before = _cpu_seconds(recorder.pid)
        period = 1.0 / rate
        total = int(round(seconds * rate))
        message = Configuration(names=['x', 'y'], values=[0.0, -0.5], episode=1)
        start = time.perf_counter()
        next_time = start
        for step in range(total):
            message.step = step
            message.values[0] = 0.25 * step
            publisher.publish(message)
            next_time += period
            delay = next_time - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        elapsed = time.perf_counter() - start
        cpu = _cpu_seconds(recorder.pid) - cpu_before
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
            if statuses and _topic_recorded(statuses[-1], TOPIC) >= total:
                break
        reported = statuses[-1] if statuses else None
    finally:
        if recorder.poll() is None:
            os.kill(recorder.pid, signal.SIGTERM)
        exit_code = recorder.wait(timeout=30)
        log = recorder.stdout.read() if recorder.stdout else ''
        node.destroy_node()
        rclpy.shutdown()
    steps = set()
    recorded_messages = 0
    reader = BagReader(output)
    for bag_message in reader.messages([TOPIC]):
        steps.add(reader.deserialize(bag_message).step)
        recorded_messages += 1
    if keep is not None:
        shutil.copytree(output, keep, dirs_exist_ok=True)
    return {
        'published': total,
        'recorded': len(steps),
        'duplicates': recorded_messages - len(steps),
        'lost': total - len(steps),
        'recorder_reported_lost': reported.lost if reported else None,
        'publish_rate_hz': total / elapsed,
        'recorder_cpu_percent': 100.0 * cpu / elapsed if elapsed else 0.0,
        'recorder_exit_code': exit_code,
        'recorder_summary': next((line for line in reversed(log.splitlines())
                                  if 'recorded' in line), ''),
    }


def _topic_recorded(status: Any, topic: str) -> int:
    try:
        return status.topic(topic).recorded
    except KeyError:
        return 0


def main(argv: list[str] | None = None) -> int:
    """Run both measurements, print the table and the JSON line."""
    args = _parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='ginko_bench_recorder_') as tmp:
        work = Path(tmp)
        writes = offline(args.offline_messages, args.repeats, work)
        stream = live(args.seconds, args.rate, args.domain, work, args.keep)
    rows = [
        ('live: published', f'{stream["published"]}',
         f'{args.seconds:g} s at {stream["publish_rate_hz"]:.1f} Hz achieved'),
        ('live: recorded (distinct steps in bag)', f'{stream["recorded"]}',
         f'{stream["duplicates"]} duplicates'),
        ('live: lost = published - recorded', f'{stream["lost"]}',
         f'recorder itself reported {stream["recorder_reported_lost"]}'),
        ('live: recorder CPU', f'{stream["recorder_cpu_percent"]:.1f} %',
         f'exit code {stream["recorder_exit_code"]} after SIGTERM'),
        ('offline: BagWriter.write', f'{writes["write_per_s"]:,.0f} msg/s',
         f'{args.offline_messages} x {writes["message_bytes"]} B, median of {args.repeats}'),
        ('offline: rosbags Writer.write (v9, MCAP)', f'{writes["rosbags_write_per_s"]:,.0f} msg/s',
         'same bytes, same run'),
        ('offline: ratio ours / rosbags',
         f'{writes["write_per_s"] / writes["rosbags_write_per_s"]:.2f}', ''),
    ]
    width = max(len(r[0]) for r in rows)
    value_width = max(len(r[1]) for r in rows)
    print(f'{"measure":<{width}}  {"value":>{value_width}}  note')
    print(f'{"-" * width}  {"-" * value_width}  ----')
    for name, value, note in rows:
        print(f'{name:<{width}}  {value:>{value_width}}  {note}')
    if stream['recorder_summary']:
        print(f'recorder: {stream["recorder_summary"]}')
    result = {
        'published': stream['published'],
        'recorded': stream['recorded'],
        'lost': stream['lost'],
        'write_per_s': round(writes['write_per_s']),
        'rosbags_write_per_s': round(writes['rosbags_write_per_s']),
        'recorder_reported_lost': stream['recorder_reported_lost'],
        'publish_rate_hz': round(stream['publish_rate_hz'], 1),
        'recorder_cpu_percent': round(stream['recorder_cpu_percent'], 1),
        'seconds': args.seconds,
    }
    print(json.dumps(result))
    return 0 if stream['lost'] == 0 and stream['recorder_exit_code'] == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
