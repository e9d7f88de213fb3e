"""The hostile-peer phases of ``bench/reliability.py`` (issue 17).

Each phase runs against a graph started by ``scripts/ginko up`` (``bench/reliability.py``'s
``Up``) and returns its figures:

* ``false_experiences``: a second node publishes fake steps (steps from the future, repeats of
  the simulator's newest step, +-1e308 values) beside the simulator; learned = experiences the
  learner gained while no real step was taken (must be 0).
* ``flood``: ``ActionCommand`` as fast as one process publishes them (the issue's 10 kHz), each
  with a distinct ``source`` (one in a thousand of 1 MB); the largest RSS of any node process
  while it lasts, and the steps the simulator took that the learner neither learned, refused
  nor reported unseen (``gaps_unreported``).
* ``corrupt_chunks``: a bag written by our writer with bits flipped in some chunks; detected =
  chunks ``BagReader(salvage=True)`` skipped for their CRC.
* ``hung_nodes``: each node SIGSTOPped in turn; restarted = ``up`` killed and restarted it.
"""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder')


def rss_mb(pid: int) -> float:
    """Resident set size of a process in MB (0 if it is gone)."""
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return 0.0


def _settled(c, timeout: float = 60.0):
    """The learner's status once it stopped changing for a second."""
    last, since = None, time.monotonic()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        c.spin(0.2)
        status = c.learner_status()
        if status is None:
            continue  # not matched yet
        key = (status.experiences, status.refused, status.steps_unseen)
        if key != last:
            last, since = key, time.monotonic()
        elif time.monotonic() - since > 1.5:
            return status
    return c.learner_status()


def false_experiences(domain: int, fakes: int = 300) -> dict:
    import rclpy
    from ginko_msgs.msg import Configuration, ExecutedAction

    from ginko_commander import GinkoCommander
    from ginko_ros import qos

    with GinkoCommander(domain_id=domain, timeout=30.0) as c:
        assert c.execute('move_up', 5).success
        before = _settled(c)
        world = c.get_world().configuration
        peer = rclpy.create_node('hostile_peer', context=c.context)
        configs = peer.create_publisher(Configuration, '/ginko/configuration', qos.STREAM)
        executed = peer.create_publisher(ExecutedAction, '/ginko/executed_action', qos.STREAM)
        c.executor.add_node(peer)
        deadline = time.monotonic() + 10
        while (configs.get_subscription_count() == 0 or executed.get_subscription_count() == 0) \
                and time.monotonic() < deadline:
            c.spin(0.1)
        c.spin(1.0)
        names = list(world.names)
        for i in range(fakes):
            kind = i % 3
            step = world.step + 1000 + i if kind == 0 else world.step
            x = (1e308, -1e308)[i % 2] if kind == 2 else 1.0 + 0.01 * i
            for s, v in ((step - 1, x * 0.5 if kind != 2 else -x), (step, x)):
                configs.publish(Configuration(step=s, names=names, values=[v, 1.0],
                                              episode=world.episode))
            executed.publish(ExecutedAction(step=step, episode=world.episode, action='move_up',
                                            success=True, source='hostile', command_id=i + 1))
            if i % 50 == 0:
                c.spin(0.01)
        c.spin(2.0)
        c.executor.remove_node(peer)
        peer.destroy_node()
        after = _settled(c)
    return {'false_experiences_sent': fakes,
            'false_experiences_learned': after.experiences - before.experiences,
            'false_experiences_refused': after.refused - before.refused}


def flood(up, domain: int, seconds: float = 10.0) -> dict:
    """Distinct-source commands as fast as they go; RSS of every node and the gaps."""
    import rclpy
    from ginko_msgs.msg import ActionCommand

    from ginko_commander import GinkoCommander
    from ginko_ros import qos

    pids = {name: node['pid'] for name, node in up.session()['nodes'].items()}
    rss = {name: rss_mb(pid) for name, pid in pids.items()}
    with GinkoCommander(domain_id=domain, timeout=30.0) as c:
        before = _settled(c)
        first = c.get_world().configuration.step
        peer = rclpy.create_node('flooder', context=c.context)
        commands = peer.create_publisher(ActionCommand, '/ginko/action_command', qos.STREAM)
        c.executor.add_node(peer)
        while commands.get_subscription_count() == 0:
            c.spin(0.1)
        big = 'x' * (1 << 20)
        sent, start, sampled = 0, time.monotonic(), 0.0
        actions = ('move_up', 'move_down', 'move_left', 'move_right')
        while time.monotonic() - start < seconds:
            source = big + str(sent) if sent % 1000 == 0 else f'flood-{sent}'
            commands.publish(ActionCommand(action=actions[sent % 4], id=sent + 1,
                                           source=source))
            sent += 1
            if time.monotonic() - sampled > 0.5:
                sampled = time.monotonic()
                for name, pid in pids.items():
                    rss[name] = max(rss[name], rss_mb(pid))
        rate = sent / (time.monotonic() - start)
        c.executor.remove_node(peer)
        peer.destroy_node()
        after = _settled(c, 120.0)
        for name, pid in pids.items():
            rss[name] = max(rss[name], rss_mb(pid))
        steps = c.get_world().configuration.step - first
    accounted = (after.experiences - before.experiences) + (after.refused - before.refused) \
        + (after.steps_unseen - before.steps_unseen)
    return {'flood_commands': sent, 'flood_rate_hz': round(rate), 'flood_steps': steps,
            'flood_steps_unseen': after.steps_unseen - before.steps_unseen,
            'gaps_unreported': max(0, steps - accounted),
            'max_node_rss_mb': round(max(rss.values()), 1),
            'node_rss_mb': {k: round(v, 1) for k, v in rss.items()}}


def corrupt_chunks(work: Path, chunks: int = 5) -> dict:
    """Flip one bit in each of ``chunks`` chunks of a written bag; how many the reader finds."""
    from mcap.reader import make_reader

    from ginko_bag.reader import BagReader
    from ginko_bag.writer import BagWriter

    bag = work / 'flipped'
    with BagWriter(bag, chunk_size=4096) as writer:
        writer.add_topic('/data', 'std_msgs/msg/String')
        for i in range(2000):
            text = f'message {i}'.encode()
            payload = b'\x00\x01\x00\x00' + (len(text) + 1).to_bytes(4, 'little') + text + b'\0'
            writer.write('/data', payload, 10 + i)
    file = next(bag.glob('*.mcap'))
    with open(file, 'rb') as stream:
        indexes = sorted(make_reader(stream).get_summary().chunk_indexes,
                         key=lambda c: c.chunk_start_offset)
    data = bytearray(file.read_bytes())
    picked = indexes[1::max(1, len(indexes) // chunks)][:chunks]
    for index in picked:
        data[index.chunk_start_offset + index.chunk_length // 2] ^= 0x04
    file.write_bytes(bytes(data))
    reader = BagReader(bag, salvage=True)
    sum(1 for _ in reader.messages())
    return {'corrupt_chunks_injected': len(picked),
            'corrupt_chunks_detected': reader.corrupt_chunks}


def hung_nodes(up, timeout: float = 30.0) -> dict:
    """SIGSTOP each node in turn; restarted when ``up`` killed and restarted it."""
    restarted, seconds = 0, {}
    for name in NODES:
        pid = up.session()['nodes'][name]['pid']
        os.kill(pid, signal.SIGSTOP)
        start = time.monotonic()
        while time.monotonic() - start < timeout:
            node = up.session()['nodes'][name]
            if node.get('hung', 0) >= 1 and node['pid'] != pid:
                restarted += 1
                seconds[name] = round(time.monotonic() - start, 1)
                break
            time.sleep(0.1)
        else:
            os.kill(pid, signal.SIGCONT)
        time.sleep(3.0)  # the restarted node's readers and writers match
    return {'hung_nodes_injected': len(NODES), 'hung_nodes_restarted': restarted,
            'hung_noticed_s': seconds}
