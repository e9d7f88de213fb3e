"""explorer_node over ROS: it asks the simulator for its world again when the answer is lost,
then wanders in lock-step with it."""
from __future__ import annotations

import subprocess
import time

import rclpy
from ginko_msgs.msg import ActionCommand, ExecutedAction
from ginko_msgs.srv import GetWorld
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future

from ginko_monitor.explorer_node import STREAM_QOS


def test_a_lost_world_answer_is_asked_again_and_the_wander_runs(ros_env, python, tmp_path):
    log = tmp_path / 'explorer.log'
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('explorer_node_test', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    asked: list[float] = []
    commands: list[ActionCommand] = []

    async def get_world(request, response):
        asked.append(time.monotonic())
        if len(asked) == 1:
            await Future()  # the first answer is lost
        response.success = True
        response.actions = ['move_left', 'move_right']
        return response

    answers = node.create_publisher(ExecutedAction, '/ginko/executed_action', STREAM_QOS)

    def on_command(msg: ActionCommand) -> None:  # a simulator that always succeeds
        commands.append(msg)
        answers.publish(ExecutedAction(step=int(msg.id), action=msg.action, success=True,
                                       source=msg.source, command_id=msg.id))

    node.create_service(GetWorld, '/ginko/sim/get_world', get_world,
                        callback_group=ReentrantCallbackGroup())
    node.create_subscription(ActionCommand, '/ginko/action_command', on_command, STREAM_QOS)
    with log.open('w') as out:
        explorer = subprocess.Popen([python, '-m', 'ginko_monitor.explorer_node', '--ros-args',
                                     '-p', 'steps:=5'],
                                    env=ros_env, stdout=out, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60.0
        while explorer.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert explorer.poll() == 0, log.read_text()
    finally:
        if explorer.poll() is None:
            explorer.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert len(asked) == 2 and asked[1] - asked[0] >= 1.0
    assert sorted({c.id for c in commands}) == [1, 2, 3, 4, 5]
    assert {c.action for c in commands} <= {'move_left', 'move_right'}
    text = log.read_text()
    assert 'wandered 5 steps' in text and 'Traceback' not in text
