"""Hostile peers on the learner's streams: nothing false is learned (issue 17 item 1).

A live learner process; the test's node is its executor (it publishes both streams, as the
simulator does), and a second node on the domain is the hostile peer.
"""
from __future__ import annotations

import rclpy
from ginko_msgs.msg import Configuration, ExecutedAction, LearnerStatus

from ginko_ros.qos import LEARNER_STREAM as STREAM_QOS
from helpers.processes import start_learner


class _Executor:
    """Publishes configurations and executed actions of one node, step by step."""

    def __init__(self, node) -> None:
        self.configs = node.create_publisher(Configuration, '/ginko/configuration', STREAM_QOS)
        self.executed = node.create_publisher(ExecutedAction, '/ginko/executed_action',
                                              STREAM_QOS)

    def step(self, step: int, x: float, *, episode: int = 0, y: float = 1.0) -> None:
        self.configs.publish(Configuration(step=step, names=['x', 'y'], values=[x, y],
                                           episode=episode))
        if step:
            self.executed.publish(ExecutedAction(step=step, episode=episode, action='move_right',
                                                 success=True, source='test',
                                                 command_id=step))


def test_duplicates_extreme_values_and_a_second_publisher_are_refused_and_counted(
        ros_env, python, tmp_path, graph):
    log = tmp_path / 'learner.log'
    learner = start_learner(ros_env, python, log)
    statuses: list[LearnerStatus] = []
    graph.node.create_subscription(LearnerStatus, '/ginko/learner/status', statuses.append, 10)
    real = _Executor(graph.node)
    try:
        graph.spin_until(lambda: real.configs.get_subscription_count() > 0
                         and real.executed.get_subscription_count() > 0 and statuses, 20.0,
                         'the learner')
        for step in range(4):  # three real steps
            real.step(step, 1.0 + 0.2 * step)
        graph.spin_until(lambda: statuses[-1].experiences == 3, 20.0, 'three experiences')
        for n in (1, 2, 3):  # the same steps again: duplicates (one round at a time: the
            for step in (2, 3):  # two topics' messages may be taken in any order)
                real.step(step, 1.0 + 0.2 * step)
            assert graph.spin_until(lambda: statuses[-1].duplicates == n, 20.0), statuses[-1]
        real.step(4, 1e308)  # extreme values: step 4 and step 5 (which starts at 1e308)
        real.step(5, -1e308)
        real.step(6, 2.4)  # from -1e308: an infinite change
        real.step(7, 2.6)
        # a repeat of steps 2 and 3 forms step 3 again (step 2's 'before' was used up): three
        # duplicates; steps 4, 5 and 6 touch +-1e308: three implausible
        assert graph.spin_until(lambda: statuses[-1].experiences == 4
                                and statuses[-1].refused == 6, 20.0), statuses[-1]
        assert statuses[-1].duplicates == 3
        # A second node publishes a step from the future: the learner stops trusting the
        # streams while it is there, and the fake step takes no key.
        peer = rclpy.create_node('hostile_peer', context=graph.context)
        graph.executor.add_node(peer)
        fake = _Executor(peer)
        graph.spin_until(lambda: real.configs.get_subscription_count() > 0
                         and fake.executed.get_subscription_count() > 0, 20.0, 'the match')
        graph.spin_until(lambda: False, 0.5)
        fake.step(999, 5.0)
        fake.step(1000, 5.2)
        graph.spin_until(lambda: statuses[-1].refused == 7, 20.0, 'the fake refused')
        graph.executor.remove_node(peer)
        peer.destroy_node()
        graph.spin_until(lambda: False, 1.0)  # the peer's endpoints leave the graph
        real.step(8, 2.8)
        graph.spin_until(lambda: statuses[-1].experiences == 5, 20.0, 'step 8 learned')
        last = statuses[-1]
        assert (last.experiences, last.refused, last.duplicates, last.last_step) == \
            (5, 7, 3, 8)
        assert last.steps_unseen == 0
        assert learner.poll() is None
    finally:
        learner.terminate()
        learner.wait(timeout=10)
    text = log.read_text()
    assert 'Traceback' not in text
    assert '/ginko/executed_action: refused the experience of episode 0 step 3: duplicate' \
        in text
    assert 'value out of bounds' in text
    assert 'has publishers' in text and 'hostile_peer' in text
    assert max(len(line) for line in text.splitlines()) < 2000
