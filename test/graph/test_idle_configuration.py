"""Sensors that stream (issue #21 item 7): the current configuration on an idle graph, as a
robot's topics show it, and never mistaken for a step by the learner, recorder or replay."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from ginko_lab.experiences import formed_counts
from ginko_lab.topics import CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC
from ginko_ros.cdr import ConfigurationEncoder, ExecutedActionEncoder, decode_configuration

pytestmark = [pytest.mark.ros, pytest.mark.slow]

IDLE = 0.25  # s: the simulator's idle republish period in these tests


def test_an_idle_graph_streams_its_state_to_a_default_qos_subscriber_and_learns_no_step(
        ginko_up, graph):
    from ginko_bag.reader import read_messages
    from ginko_msgs.msg import ActionCommand, Configuration, LearnerStatus
    from ginko_ros import qos

    up = ginko_up('--set', f'ginko_sim.idle_republish_period={IDLE}')
    seen: list[Configuration] = []
    raw: list[bytes] = []
    # As `ros2 topic echo` subscribes: reliable, volatile, depth 10 (rclpy's default).
    graph.node.create_subscription(Configuration, '/ginko/configuration', seen.append, 10)
    graph.node.create_subscription(Configuration, '/ginko/configuration', raw.append, 10,
                                   raw=True)
    statuses: list[LearnerStatus] = []
    graph.node.create_subscription(LearnerStatus, '/ginko/learner/status', statuses.append,
                                   qos.STATUS)
    graph.spin_until(lambda: len(seen) >= 4 and len(raw) >= 4, 10.0,
                     'four idle configurations')
    first = seen[0]
    assert list(first.names) == ['x', 'y'] and first.step == 0
    assert list(first.values) == pytest.approx([1.0, 1.0], abs=0.2)
    assert {(m.episode, m.step, m.header.stamp.sec, m.header.stamp.nanosec,
             tuple(m.values)) for m in seen} == {
        (first.episode, 0, first.header.stamp.sec, first.header.stamp.nanosec,
         tuple(first.values))}
    assert len(set(raw)) == 1  # byte for byte the same message again

    # Three steps, then idle again: the learner learns three, not one per republish.
    command_pub = graph.node.create_publisher(ActionCommand, '/ginko/action_command',
                                              qos.STREAM)
    graph.spin_until(lambda: command_pub.get_subscription_count() > 0, 10.0, 'the simulator')
    for k in (1, 2, 3):
        command = ActionCommand(action='move_right', id=k, source='test')
        command.header.stamp = graph.node.get_clock().now().to_msg()
        command_pub.publish(command)
        graph.spin_until(lambda: any(m.step == k for m in seen), 10.0, f'step {k}')
    seen.clear()
    graph.spin_until(lambda: len(seen) >= 6, 10.0, 'six idle configurations after step 3')
    assert {(m.episode, m.step) for m in seen} == {(first.episode, 3)}
    statuses.clear()
    graph.spin_until(lambda: len(statuses) >= 3, 10.0, 'learner status')
    assert statuses[-1].experiences == 3 and statuses[-1].last_step == 3
    assert up.stop() == 0

    configurations = [decode_configuration(m.data) for m in
                      read_messages(up.out / 'bag', topics=[CONFIGURATION_TOPIC])]
    keys = [(c.episode, c.step) for c in configurations]
    assert keys[-4:] == [(first.episode, s) for s in (0, 1, 2, 3)]
    assert len(keys) == len(set(keys)), keys  # each step once, no republish written
    recorder_log = (up.out / 'logs' / 'ginko_recorder.log').read_text()
    assert f'idle republishes not written ({CONFIGURATION_TOPIC}: ' in recorder_log


def test_replay_paces_by_steps_not_by_republished_configurations():
    """A bag recorded elsewhere (``ros2 bag record``) holds the republishes: the player's count
    of the experiences each prefix forms is that of the bag without them."""
    configs = ConfigurationEncoder(('x', 'y'), 'world')
    executed = ExecutedActionEncoder('world')

    def config(step: int) -> SimpleNamespace:
        return SimpleNamespace(topic=CONFIGURATION_TOPIC, data=configs.encode(
            step=step, values=(float(step), 1.0), episode=7, nanoseconds=step * 1000))

    def action(step: int) -> SimpleNamespace:
        return SimpleNamespace(topic=EXECUTED_ACTION_TOPIC, data=executed.encode(
            step=step, episode=7, action='move_right', command_id=step, source='explorer',
            success=True, message='', nanoseconds=step * 1000))

    plain = [config(0), config(1), action(1), config(2), action(2)]
    idle = [config(0), config(0), config(0), config(1), action(1), config(1), config(1),
            config(2), action(2), config(2)]
    assert formed_counts(plain, ['x', 'y']) == [0, 0, 1, 1, 2]
    assert formed_counts(idle, ['x', 'y']) == [0, 0, 0, 0, 1, 1, 1, 1, 2, 2]
