"""explorer_node: the paper's experiment, a robot set to wander randomly, in lock-step.

Random actions held for random durations (seeded) are sent on /ginko/action_command; each next
command waits only for the simulator's ExecutedAction of the previous one (one round trip per
step). A refused command ends its hold: the next is a new random choice, so a wander that a
robot's geofence refuses to take further out turns back (ginko_adapter.safety). The learner
and the recorder follow the same topics asynchronously. With ``steps > 0`` the node wanders
that many steps, reports on /ginko/explorer/status and exits 0.
"""
from __future__ import annotations

import json
import os
import sys
import time

import rclpy
from ginko_msgs.msg import ActionCommand, ExecutedAction, LearnerStatus
from ginko_msgs.srv import GetWorld
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from ginko_monitor.explorer import Wanderer
from ginko_ros import qos
from ginko_ros.calls import call_idempotent
from ginko_ros.cdr import CdrError, CommandEncoder, ExecutedFields, decode_executed
from ginko_ros.streams import UndecodableLog

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # older rclpy
    EventsExecutor = None  # type: ignore[assignment]

RESEND_AFTER = 0.5  # s without an answer before a command is resent
# A learner that answers (its status arrives) but has not moved its last step for this long
# while the wander waits lost the steps in between (it was restarted while they went by):
# they are not its to acknowledge, and the wander goes on (flow control counts from here).
STALLED_AFTER = 3.0
# Seconds the wander waits for a learner that publishes no status at all: a restart (the
# journal restored) on a loaded machine, with room to spare.
LEARNER_GONE_AFTER = 120.0


class ExplorerNode(Node):
    """Drives the simulator with a seeded random wander."""

    def __init__(self) -> None:
        super().__init__('ginko_explorer')
        self.declare_parameter('steps', 0, ParameterDescriptor(
            description='steps to wander, then exit; 0: wait for nothing and exit at once',
            integer_range=[IntegerRange(from_value=0, to_value=100_000_000, step=1)]))
        self.declare_parameter('seed', 0, ParameterDescriptor(description='wander seed'))
        self.declare_parameter('max_hold', 10, ParameterDescriptor(
            description='most steps an action is held',
            integer_range=[IntegerRange(from_value=1, to_value=100_000, step=1)]))
        self.declare_parameter('timeout', 60.0, ParameterDescriptor(
            description='seconds to wait for the simulator to answer one command (the '
                        'command is resent meanwhile: long enough for a killed simulator to '
                        'be restarted and answer)'))
        self.declare_parameter('max_ahead', 500, ParameterDescriptor(
            description='most steps the wander may run ahead of the learner\'s acknowledgements '
                        '(flow control: reliable keep-last queues drop what a slow reader has '
                        'not taken); 0: no flow control',
            integer_range=[IntegerRange(from_value=0, to_value=100_000_000, step=1)]))
        self._pub = self.create_publisher(ActionCommand, 'ginko/action_command', qos.STREAM)
        self._sim_step = 0
        self._learner_step: int | None = None
        self._status_at = 0.0  # monotonic time of the newest learner status
        self._moved_at = 0.0  # ... of the newest status whose last step moved
        self._skipped_to = 0  # the simulator's step when the learner was found stalled
        self.skipped = 0  # times the wander went on past steps the learner lost
        self.create_subscription(LearnerStatus, 'ginko/learner/status', self._on_status,
                                 qos.STATUS)
        self._status = self.create_publisher(String, 'ginko/explorer/status', qos.LATCHED)
        # Both lock-step topics as bytes (ginko_ros.cdr): rclpy's message conversions were
        # most of the explorer's own time per step.
        self.create_subscription(ExecutedAction, 'ginko/executed_action', self._on_raw_executed,
                                 qos.STREAM, raw=True)
        self.commands = CommandEncoder('explorer')
        self._undecodable = UndecodableLog(self.get_logger(), CdrError)
        self._world = self.create_client(GetWorld, 'ginko/sim/get_world')
        self._answered: int | None = None
        self.rejected = 0
        self.refused = 0  # the newest command refused (a robot's geofence, say)

    def _on_status(self, msg: LearnerStatus) -> None:
        now = time.monotonic()
        if msg.last_step != self._learner_step:
            self._moved_at = now
        self._learner_step = msg.last_step
        self._status_at = now

    def behind(self, max_ahead: int) -> bool:
        """Whether the learner lags more than ``max_ahead`` steps behind the simulator."""
        return (max_ahead > 0 and self._learner_step is not None
                and self._sim_step - max(self._learner_step, self._skipped_to) > max_ahead)

    def wait_for_learner(self, executor, max_ahead: int) -> bool:
        """Wait until the learner is at most ``max_ahead // 2`` behind; False when it sent
        no status for ``LEARNER_GONE_AFTER`` s. A learner that answers without moving for
        ``STALLED_AFTER`` s missed the steps in between (restarted): they are skipped."""
        def caught_up() -> bool:
            if not self.behind(max_ahead // 2):
                return True
            now = time.monotonic()
            if now - self._status_at < 1.0 and now - self._moved_at > STALLED_AFTER:
                self.get_logger().warning(
                    f'the learner answers but stays at step {self._learner_step} while the '
                    f'simulator is at {self._sim_step}: it missed those steps (restarted?); '
                    f'going on')
                self._skipped_to = self._sim_step
                self.skipped += 1
                return True
            return False

        while not _spin_until(executor, caught_up, 1.0):
            if not rclpy.ok() or time.monotonic() - self._status_at > LEARNER_GONE_AFTER:
                return False
        return True

    def _on_raw_executed(self, data: bytes) -> None:
        self._undecodable.handle(data, decode_executed, '/ginko/executed_action',
                                 self._on_executed)

    def _on_executed(self, msg: ExecutedFields) -> None:
        if msg.source == 'explorer' and msg.command_id > (self._answered or 0):  # not a resend's
            self._answered = msg.command_id
            self._sim_step = msg.step
            if not msg.success:
                self.rejected += 1
                self.refused = msg.command_id

    def publish_status(self, **fields) -> None:
        self._status.publish(String(data=json.dumps(fields)))


def _spin_until(executor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline or not rclpy.ok():
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def wander(node: ExplorerNode, executor, steps: int) -> int:
    """Wander ``steps`` lock-step steps; return 0, or 1 when the simulator stopped answering."""
    timeout = node.get_parameter('timeout').value  # also covers a simulator being restarted
    if not node._world.wait_for_service(timeout_sec=max(timeout, 30.0)):
        node.get_logger().error('no simulator: /ginko/sim/get_world does not answer')
        return 1
    world = call_idempotent(executor, node._world, GetWorld.Request(), max(timeout, 30.0),
                            retry_every=2.0)
    if world is None or not world.success:
        node.get_logger().error('the simulator did not describe its world')
        return 1
    actions = list(world.actions)
    wanderer = Wanderer(actions, seed=node.get_parameter('seed').value,
                        max_hold=node.get_parameter('max_hold').value)
    # Wait until the simulator's subscription matched ours, so no first command is lost.
    _spin_until(executor, lambda: node._pub.get_subscription_count() > 0, 30.0)
    max_ahead = node.get_parameter('max_ahead').value
    _spin_until(executor, lambda: node._learner_step is not None, 2.0)  # is a learner there?
    start = time.monotonic()
    report = max(steps // 20, 1)
    for i in range(1, steps + 1):
        if node.behind(max_ahead) and not node.wait_for_learner(executor, max_ahead):
            node.get_logger().error('the learner stopped acknowledging experiences')
            node.publish_status(steps=i - 1, done=False, error='learner stopped acknowledging')
            return 1
        # the stamp tells a resend from a new command with the same id
        sec, nanosec = divmod(time.time_ns(), 1_000_000_000)
        command = node.commands.encode(action=wanderer.next_action(), command_id=i, sec=sec,
                                       nanosec=nanosec)
        node._pub.publish(command)
        waited = 0.0
        while not _spin_until(executor, lambda: node._answered == i,
                              min(RESEND_AFTER, timeout - waited)):
            waited += RESEND_AFTER
            if waited >= timeout:
                node.get_logger().error(
                    f'the simulator did not answer command {i} in {timeout} s')
                node.publish_status(steps=i - 1, done=False, error='simulator stopped answering')
                return 1
            node._pub.publish(command)  # a lost answer: the simulator answers a resend again
        if node.refused == i:
            wanderer.interrupt()  # refused (ginko_adapter's geofence): try another action
        if i % report == 0 or i == steps:
            rate = i / max(time.monotonic() - start, 1e-9)
            node.publish_status(steps=i, total=steps, steps_per_s=round(rate, 1),
                                rejected=node.rejected, skipped=node.skipped, done=i == steps)
    elapsed = time.monotonic() - start
    node.get_logger().info(f'wandered {steps} steps in {elapsed:.2f} s '
                           f'({steps / max(elapsed, 1e-9):.0f} steps/s)')
    return 0


def make_executor():
    """rclpy's EventsExecutor where there is one, else the single-threaded executor.

    The explorer is half of the lock-step loop: its executor's work is on the critical path of
    every step (``bench/graph_rate.py``). ``GINKO_EXPLORER_EXECUTOR=single`` picks the other.
    """
    if EventsExecutor is not None and os.environ.get('GINKO_EXPLORER_EXECUTOR', '') != 'single':
        return EventsExecutor()
    return SingleThreadedExecutor()


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    rc = 0
    try:
        node = ExplorerNode()
        executor = make_executor()
        executor.add_node(node)
        steps = node.get_parameter('steps').value
        if steps > 0:
            rc = wander(node, executor, steps)
        else:
            while rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
