"""Distinct-key floods: the simulator's tables stay bounded and its RSS with them (issue 17
item 2). The issue measured 81 -> 566 MB for 200 commands with distinct 1 MB sources."""
from __future__ import annotations

import subprocess

from ginko_msgs.msg import ActionCommand, ExecutedAction

from ginko_ros.qos import STREAM

#: MB the simulator may grow by between the first and the last of three rounds of 1,000
#: commands with new distinct sources. (1 MB names are refused, but not measured here: the
#: middleware's reader keeps buffers of the largest samples it received, ~1 MB each.)
RSS_GROWTH_MB = 10


def test_the_answer_table_keeps_the_most_recent_sources_only(ros_domain):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from ginko_ros.cdr import CommandFields
    from ginko_sim.sim_node import MAX_SOURCES, SimNode

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    node = SimNode(context=context,  # no rate limit: every command here runs
                   parameter_overrides=[Parameter('max_command_rate', value=0.0)])
    try:
        for i in range(3 * MAX_SOURCES):
            node._on_command(CommandFields(0, i, '', 'move_up', i + 1, f'peer-{i}'))
        assert len(node._answered) == MAX_SOURCES
        assert next(iter(node._answered)) == f'peer-{2 * MAX_SOURCES}'  # the oldest kept
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def _rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as status:
        for line in status:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    raise AssertionError('no VmRSS')


def test_distinct_sources_and_huge_names_leave_the_simulator_bounded(ros_env, python,
                                                                     tmp_path, graph):
    log = tmp_path / 'sim.log'
    with log.open('w') as out:
        sim = subprocess.Popen([python, '-m', 'ginko_sim.sim_node', '--ros-args',
                                '-p', 'publish_markers:=false'],
                               env=ros_env, stdout=out, stderr=subprocess.STDOUT)
    answers: list[ExecutedAction] = []
    graph.node.create_subscription(ExecutedAction, '/ginko/executed_action', answers.append,
                                   STREAM)
    commands = graph.node.create_publisher(ActionCommand, '/ginko/action_command', STREAM)
    try:
        graph.spin_until(lambda: commands.get_subscription_count() > 0, 30.0, 'the simulator')
        graph.spin_until(lambda: False, 1.0)
        rss, sent = [], 0
        for round_ in range(3):  # 1,000 new distinct sources every round
            for i in range(1000 * round_, 1000 * (round_ + 1)):
                commands.publish(ActionCommand(action='move_up', id=i + 1,
                                               source=f'peer-{i}-' + 'x' * 240))
                sent += 1
                if i % 50 == 0:
                    graph.spin_until(lambda: len(answers) >= sent - 500, 30.0, 'answers')
            graph.spin_until(lambda: len(answers) >= sent, 60.0, 'every command answered')
            rss.append(_rss_mb(sim.pid))
        assert rss[2] - rss[0] < RSS_GROWTH_MB, rss
        assert all(a.success or a.message.startswith('rate limit') for a in answers)
        for i in range(10):  # 1 MB names: refused, echoed cut
            commands.publish(ActionCommand(action='m' * (1 << 20), id=5000 + i,
                                           source='s' * (1 << 20)))
        graph.spin_until(lambda: len(answers) >= sent + 10, 60.0, 'the huge ones answered')
        too_long = [a for a in answers if 'at most 256 each' in a.message]
        assert len(too_long) == 10 and all(
            not a.success and len(a.source) == 256 and len(a.action) == 256 for a in too_long)
        assert sim.poll() is None
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    text = log.read_text()
    assert 'Traceback' not in text
    assert max(len(line) for line in text.splitlines()) < 2000
