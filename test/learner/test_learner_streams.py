"""learner_node takes its two streams raw and decodes them: garbage is logged and dropped."""
from __future__ import annotations

from ginko_msgs.msg import Configuration, ExecutedAction, LearnerStatus

from ginko_ros.qos import LEARNER_STREAM as STREAM_QOS
from helpers.processes import start_learner


def test_undecodable_stream_messages_are_logged_and_the_rest_is_learned(ros_env, python,
                                                                         tmp_path, graph):
    log = tmp_path / 'learner.log'
    learner = start_learner(ros_env, python, log)
    statuses, configs, executed = _learner_topics(graph)
    try:
        assert graph.spin_until(lambda: configs.get_subscription_count() > 0
                                and executed.get_subscription_count() > 0 and statuses, 20.0)
        for garbage in (b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + b'\xff' * 40, b'\x07' * 64):
            configs.publish(garbage)
            executed.publish(garbage)
        x = 1.0
        for step in range(1, 6):  # five steps of move_right after the configuration of step 0
            if step == 1:
                configs.publish(Configuration(step=0, names=['x', 'y'], values=[x, 1.0]))
            x += 0.2
            configs.publish(Configuration(step=step, names=['x', 'y'], values=[x, 1.0]))
            executed.publish(ExecutedAction(step=step, action='move_right', success=True,
                                            source='test', command_id=step))
        assert graph.spin_until(lambda: statuses and statuses[-1].experiences == 5, 20.0), \
            statuses[-1] if statuses else 'no status'
        assert learner.poll() is None
    finally:
        learner.terminate()
        learner.wait(timeout=10)
    text = log.read_text()
    assert 'undecodable messages on /ginko/configuration' in text
    assert 'undecodable messages on /ginko/executed_action' in text
    assert 'Traceback' not in text


def _learner_topics(graph):
    """The learner's status as it comes, and publishers of its two streams."""
    statuses: list[LearnerStatus] = []
    graph.node.create_subscription(LearnerStatus, '/ginko/learner/status', statuses.append, 10)
    configs = graph.node.create_publisher(Configuration, '/ginko/configuration', STREAM_QOS)
    executed = graph.node.create_publisher(ExecutedAction, '/ginko/executed_action', STREAM_QOS)
    return statuses, configs, executed


def test_a_lost_seeding_answer_is_asked_again(ros_env, python, tmp_path, graph):
    """The learner asks the simulator for its configuration at start (the stream's first one may
    precede the match); when that answer is lost it asks again, and learns the first step."""
    from ginko_msgs.srv import GetWorld

    def world(request, response):
        response.success = True
        response.sensor_names = ['x', 'y']
        response.configuration = Configuration(step=0, names=['x', 'y'], values=[1.0, 1.0])
        return response

    asked = graph.lossy_service(GetWorld, '/ginko/sim/get_world', world)
    statuses, configs, executed = _learner_topics(graph)
    log = tmp_path / 'learner.log'
    learner = start_learner(ros_env, python, log)
    try:
        assert graph.spin_until(lambda: len(asked) >= 2, 20.0), asked
        assert asked[1][0] - asked[0][0] >= 1.0  # asked again after waiting, not at once
        assert graph.spin_until(lambda: configs.get_subscription_count() > 0
                                and executed.get_subscription_count() > 0, 20.0)
        graph.spin_until(lambda: False, 0.5)  # the second answer reaches the learner
        # only step 1 is streamed: its experience needs the seeded configuration of step 0
        configs.publish(Configuration(step=1, names=['x', 'y'], values=[1.2, 1.0]))
        executed.publish(ExecutedAction(step=1, action='move_right', success=True,
                                        source='test', command_id=1))
        assert graph.spin_until(lambda: statuses and statuses[-1].experiences == 1, 20.0), \
            statuses[-1] if statuses else 'no status'
        assert len(asked) == 2
    finally:
        learner.terminate()
        learner.wait(timeout=10)
    assert 'Traceback' not in log.read_text()
