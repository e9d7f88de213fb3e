"""Namespaces (issue #21 item 4): two graphs side by side on one domain, without crosstalk."""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[2]
NODES = {'ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder'}


def test_two_namespaced_graphs_share_a_domain_and_each_learns_only_its_own_steps(
        ginko_up_on, ros_domain, ros_env, graph):
    from ginko_bag.reader import BagReader
    from ginko_lab.relearn import relearn_bag
    from ginko_msgs.msg import ActionCommand, LearnerStatus
    from ginko_ros import qos

    ups = {ns: ginko_up_on(ros_domain, ns, ros_env, '--namespace', ns) for ns in ('a', 'b')}
    for up in ups.values():
        up.wait_ready()
    assert any(line.startswith(f'GINKO is up on ROS_DOMAIN_ID={ros_domain} in namespace /a ')
               for line in ups['a'].lines), ups['a'].lines
    assert any('ros2 service call /a/ginko/plan' in line for line in ups['a'].lines)
    assert ups['b'].session()['namespace'] == '/b'

    def names() -> set:
        return set(graph.node.get_node_names_and_namespaces())
    expected = {(n, ns) for n in NODES for ns in ('/a', '/b')}
    graph.spin_until(lambda: expected <= names(), 30.0, 'every node of both graphs discovered')
    assert not [t for t, _ in graph.node.get_topic_names_and_types()
                if t.startswith('/ginko/')]  # nothing left in the root namespace

    # Both at once: a takes 3 steps, b 5, interleaved.
    pubs = {ns: graph.node.create_publisher(ActionCommand, f'/{ns}/ginko/action_command',
                                            qos.STREAM) for ns in ups}
    status: dict[str, LearnerStatus] = {}
    for ns in ups:
        graph.node.create_subscription(LearnerStatus, f'/{ns}/ginko/learner/status',
                                       lambda m, ns=ns: status.__setitem__(ns, m), qos.STATUS)
    graph.spin_until(lambda: all(p.get_subscription_count() for p in pubs.values()), 10.0,
                     'both simulators')
    # Each learner takes the stream only once it follows its simulator (and has said so).
    graph.spin_until(lambda: len(status) == 2 and all(
        graph.node.count_subscribers(f'/{ns}/ginko/configuration') >= 3 for ns in ups), 30.0,
        'both learners following their simulators')
    for k in range(1, 6):
        for ns, steps in (('a', 3), ('b', 5)):
            if k <= steps:
                command = ActionCommand(action='move_right', id=k, source='test')
                command.header.stamp = graph.node.get_clock().now().to_msg()
                pubs[ns].publish(command)
    graph.spin_until(lambda: status.get('a') and status['a'].experiences >= 3 and
                     status.get('b') and status['b'].experiences >= 5, 60.0, 'both learners')
    graph.spin_until(lambda: False, 1.0)  # nothing more arrives
    assert (status['a'].experiences, status['b'].experiences) == (3, 5)

    # The CLI clients find each graph by its namespace; a third `up` in namespace a is refused.
    for ns in ('a', 'b'):
        out = subprocess.run([str(REPO / 'scripts' / 'ginko'), 'plan', '--domain',
                              str(ros_domain), '--namespace', ns, '--goal', '8', '8', '9.5',
                              '9.5', '--start', '1', '1', '--json'], env=ros_env,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
    third = ginko_up_on(ros_domain, 'a2', ros_env, '--namespace', 'a')
    assert third.proc.wait(timeout=120) == 2
    assert any(f'domain {ros_domain} (--domain) is held by another GINKO graph on this '
               f'machine in namespace /a' in line for line in third.lines), third.lines

    for ns, up in ups.items():
        assert up.stop() == 0
        with BagReader(up.out / 'bag') as bag:
            topics = {t.name for t in bag.topics}
        assert f'/{ns}/ginko/configuration' in topics
        assert all(t.startswith(f'/{ns}/') for t in topics), topics
        # ... and relearns as a bag of the root namespace does (ginko_lab reads it by the
        # lab's names): exactly the steps this graph took.
        result, opened, _ = relearn_bag(up.out / 'bag')
        assert opened.namespace == f'/{ns}'
        assert result.experiences == {'a': 3, 'b': 5}[ns]


@pytest.mark.parametrize('name', ['1robot', 'robot-1', 'a//b', 'a__b'])
def test_up_refuses_a_namespace_ros_cannot_name(name, tmp_path, ros_env):
    out = subprocess.run([str(REPO / 'scripts' / 'ginko'), 'up', '--namespace', name, '--out',
                          str(tmp_path / 'run')], env=ros_env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert out.stderr.startswith(f'ginko up: namespace {name!r} is not a ROS 2 namespace'), \
        out.stderr
    assert 'Traceback' not in out.stdout + out.stderr
    assert not (tmp_path / 'run' / 'logs').exists()


def test_the_session_names_every_process_into_its_namespace_and_serves_foxglove_as_asked(
        tmp_path):
    from ginko_commander.session import GinkoSession

    session = GinkoSession(out=tmp_path / 'run', namespace='robot1/arm', foxglove=9000,
                           localhost_only=False, record=False)
    assert session.namespace == '/robot1/arm'
    assert session.name('/ginko/plan') == '/robot1/arm/ginko/plan'
    for node in session.nodes:
        command = session._command(node)
        assert command[command.index('--ros-args'):][:5] == [
            '--ros-args', '-r', f'__node:={node.name}', '-r', '__ns:=/robot1/arm']
    assert session.node('ginko_foxglove').parameters == {'port': 9000, 'host': '0.0.0.0'}
    plain = GinkoSession(out=tmp_path / 'plain', record=False)
    assert plain.name('/ginko/plan') == '/ginko/plan' and plain.ros_args() == []
    assert all('__ns:=' not in ' '.join(plain._command(n)) for n in plain.nodes)
