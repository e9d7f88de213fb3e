"""The navigation thread's own link to the simulator and the learner, in lock-step.

A navigation executes thousands of one-step round trips. Served by the planner node's
MultiThreadedExecutor, every answer would be a callback handed from the executor's thread to a
worker and on to the waiting navigation thread; on two cores the executor thread spins for the
GIL meanwhile (rclpy 7.1 re-yields tasks that a worker has not started yet) and one step took
up to seconds. The link is a second, private node (``ginko_planner_lockstep``) with its own
SingleThreadedExecutor that only the navigation thread spins: a step is a publish and a spin
until the answer is there, with no thread hand-off.

Answers lost on the way (a reader still matching the simulator's writer, a loaded machine) are
asked for again: a command is resent with its id and stamp, which the simulator answers again
without stepping, and a lost configuration is read from /ginko/sim/get_world.
"""
from __future__ import annotations

import itertools
import time
from typing import Callable

import rclpy
from ginko_msgs.msg import ActionCommand, Configuration, ExecutedAction, LearnerStatus
from ginko_msgs.srv import GetModel, GetWorld
from rclpy.executors import SingleThreadedExecutor

from ginko_planner.errors import LinkError
from ginko_ros import qos
from ginko_ros.calls import call_again

NODE_NAME = 'ginko_planner_lockstep'
RESEND_AFTER = 0.5  # s without an answer before a command is resent
KEPT_CONFIGURATIONS = 64


class LockstepLink:
    """Commands, answers and service calls of one navigation thread (not thread-safe)."""

    def __init__(self, context=None, source: str = 'planner', namespace: str = '') -> None:
        # Private (no command-line remaps): the planner's namespace is passed in.
        self.node = rclpy.create_node(NODE_NAME, context=context, namespace=namespace,
                                      use_global_arguments=False,
                                      start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._source = source
        self._ids = itertools.count(1)
        self._answer: ExecutedAction | None = None
        self._configs: dict[int, list[float]] = {}
        self.learner_step = -1
        self.last_step = -1  # the newest step this link knows the world is at
        node = self.node
        self._command_pub = node.create_publisher(ActionCommand, 'ginko/action_command',
                                                  qos.LINK_STREAM)
        self._subs = [
            node.create_subscription(ExecutedAction, 'ginko/executed_action',
                                     self._on_executed, qos.LINK_STREAM),
            node.create_subscription(Configuration, 'ginko/configuration',
                                     self._on_configuration, qos.LINK_STREAM)]
        node.create_subscription(LearnerStatus, 'ginko/learner/status', self._on_status,
                                 qos.STATUS)
        self.get_model = node.create_client(GetModel, 'ginko/get_model')
        self.get_world = node.create_client(GetWorld, 'ginko/sim/get_world')

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=0.0)
        self.node.destroy_node()

    # -- callbacks (run by spin_until, in the calling thread) -----------------------------------
    def _on_executed(self, msg: ExecutedAction) -> None:
        if msg.source == self._source:
            self._answer = msg

    def _on_configuration(self, msg: Configuration) -> None:
        self._configs[msg.step] = list(msg.values)
        if len(self._configs) > KEPT_CONFIGURATIONS:
            self._configs.pop(min(self._configs))

    def _on_status(self, msg: LearnerStatus) -> None:
        self.learner_step = msg.last_step

    # -- waiting ------------------------------------------------------------------------------
    def spin_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Process answers until ``condition()`` holds (True) or ``timeout`` s pass (False)."""
        deadline = time.monotonic() + timeout
        while not condition():
            left = deadline - time.monotonic()
            if left <= 0 or not rclpy.ok(context=self.executor.context):
                return False
            self.executor.spin_once(timeout_sec=min(left, 0.05))
        return True

    def wait_for_world(self, timeout: float) -> bool:
        """Wait until the simulator's topics are matched both ways (commands and answers)."""
        return self.spin_until(lambda: self._command_pub.get_subscription_count() > 0 and all(
            sub.get_publisher_count() > 0 for sub in self._subs), timeout)

    def call(self, client, request, timeout: float):
        """An idempotent service call; asked again when an answer is lost."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise LinkError(f'{client.srv_name} is not available')
        response = call_again(client, request, timeout=timeout, retry_every=2.0,
                              wait=lambda future, seconds: self.spin_until(future.done, seconds),
                              least_wait=0.1)
        if response is None:
            raise LinkError(f'{client.srv_name} did not answer in {timeout:.0f} s')
        return response

    # -- one step -----------------------------------------------------------------------------
    def step(self, action: str, timeout: float) -> tuple[int, list[float]]:
        """Execute ``action`` for one step; (its step number, the configuration it produced)."""
        command = ActionCommand(action=action, id=next(self._ids), source=self._source)
        command.header.stamp = self.node.get_clock().now().to_msg()
        deadline = time.monotonic() + timeout

        def answered() -> bool:
            return self._answer is not None and self._answer.command_id == command.id

        self._command_pub.publish(command)
        while not self.spin_until(answered, min(RESEND_AFTER, deadline - time.monotonic())):
            if time.monotonic() >= deadline:
                raise LinkError(f'the simulator did not execute {action} in {timeout} s')
            self._command_pub.publish(command)  # answered again, not executed again
        answer = self._answer
        assert answer is not None  # answered() held
        if not answer.success:
            raise LinkError(f'the simulator rejected {action}: {answer.message}')
        step = answer.step
        if not self.spin_until(lambda: step in self._configs, min(RESEND_AFTER, timeout)):
            world = self.call(self.get_world, GetWorld.Request(), timeout)
            if world.configuration.step != step:
                raise LinkError(f'the configuration of step {step} was lost and the world '
                                f'has moved on to step {world.configuration.step}')
            self._configs[step] = list(world.configuration.values)
        self.last_step = step
        return step, list(self._configs[step])
