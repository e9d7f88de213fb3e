"""Plans from unseen places (#21 item 8) and goals beyond everything seen (#17 item 7), on a
graph started by `scripts/ginko up`."""
from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

UNSEEN_BUDGET = 30


def _wait(graph, future, timeout: float, what: str):
    graph.spin_until(future.done, timeout, what)
    return future.result()


def test_unseen_starts_plan_with_a_note_and_unseen_goals_get_the_smaller_budget(ginko_up,
                                                                               graph):
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    from ginko_msgs.action import NavigateToRegion
    from ginko_msgs.msg import ActionCommand, LearnerStatus
    from ginko_msgs.srv import GetModel, Plan
    from ginko_ros import qos

    ginko_up('--no-record', '--set', f'ginko_planner.max_steps_unseen={UNSEEN_BUDGET}')
    status: list[LearnerStatus] = []
    graph.node.create_subscription(LearnerStatus, '/ginko/learner/status', status.append,
                                   qos.STATUS)
    get_model = graph.node.create_client(GetModel, '/ginko/get_model')

    def model():
        assert get_model.wait_for_service(timeout_sec=10.0)
        return _wait(graph, get_model.call_async(GetModel.Request()), 20.0, 'the model').model
    commands = graph.node.create_publisher(ActionCommand, '/ginko/action_command', qos.STREAM)
    graph.spin_until(lambda: commands.get_subscription_count() > 0, 10.0, 'the simulator')
    for k in (1, 2, 3):
        command = ActionCommand(action='move_right', id=k, source='test')
        command.header.stamp = graph.node.get_clock().now().to_msg()
        commands.publish(command)
    graph.spin_until(lambda: status and status[-1].experiences >= 3, 20.0, 'three experiences')
    learned = model()
    lower, upper = list(learned.known_lower), list(learned.known_upper)
    assert lower[0] < upper[0] < 5.0 and upper[1] < 5.0, (lower, upper)

    plans = graph.node.create_client(Plan, '/ginko/plan')
    assert plans.wait_for_service(timeout_sec=10.0)
    seen = _wait(graph, plans.call_async(Plan.Request(
        goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], start=lower)), 20.0, 'a plan')
    assert seen.success, seen.message
    assert 'outside the sensor extremes' not in seen.message
    unseen = _wait(graph, plans.call_async(Plan.Request(
        goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5], start=[5.0, 5.0])), 20.0, 'a plan')
    assert unseen.success, unseen.message
    assert unseen.steps
    note = (f'; the start lies outside the sensor extremes seen so far (x 5 > {upper[0]:g}, '
            f'y 5 > {upper[1]:g}): the region bounds there are extrapolated')
    assert unseen.message.count(note) == 1, unseen.message
    assert unseen.message.endswith(note) or '; search: ' in unseen.message.split(note)[1]

    navigate = ActionClient(graph.node, NavigateToRegion, '/ginko/navigate')
    assert navigate.wait_for_server(timeout_sec=10.0)
    for max_steps, budget in ((0, UNSEEN_BUDGET), (12, 12)):
        handle = _wait(graph, navigate.send_goal_async(NavigateToRegion.Goal(
            goal_lower=[50.0, 50.0], goal_upper=[51.0, 51.0], max_steps=max_steps)), 20.0,
            'the goal accepted')
        assert handle.accepted
        answer = _wait(graph, handle.get_result_async(), 300.0, 'the navigation result')
        result = answer.result
        assert answer.status == GoalStatus.STATUS_ABORTED and not result.success
        assert result.step_budget == budget
        assert result.steps_taken <= budget
        assert 'the goal lies outside every configuration seen so far (x [50, 51] > ' in \
            result.message
        assert result.message.endswith(f'accepted with a step budget of {budget}'), \
            result.message
    now = model()  # with the explored steps
    around = ([v - 1.0 for v in now.known_lower],
              [v + 1.0 for v in now.known_upper])  # where the robot stands: seen
    home = _wait(graph, navigate.send_goal_async(NavigateToRegion.Goal(
        goal_lower=around[0], goal_upper=around[1])), 20.0, 'a seen goal accepted')
    answer = _wait(graph, home.get_result_async(), 300.0, 'the navigation home')
    assert answer.result.step_budget == 4000  # the planner's max_steps: nothing unseen
    assert 'outside every configuration' not in answer.result.message
