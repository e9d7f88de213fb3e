"""monitor_node: GINKO's plan monitors on the live configuration stream; it only reports.

Follows the plan being executed (latched /ginko/active_plan) with the reactive monitor of the
paper (``ginko_monitor.monitors.ReactiveMonitor``) on every configuration (/ginko/configuration):
it reports when the goal is reached, when the next region is entered and when the current OQB is
left prematurely. The patch plan for a premature exit is the executor's: the navigation action
runs the same pure monitors in-process (one round trip per step) and splices the patch in, and
its patched plan arrives here as the plan's next revision on /ginko/active_plan, reported as a
'patch_plan' event and followed from then on. This node plans nothing: a second patcher would
race the executor's and ask the planner twice for one exit. It also reports every datum the
learner found misclassified (/ginko/learner/misclassified). Events go to /ginko/monitor/events
(ginko_msgs/msg/MonitorEvent), one message each; messages become the monitors' types and back
in ``ginko_monitor.conversions`` only. It is the graph-level view of the monitors, for users,
tools and the bag.
"""
from __future__ import annotations

import sys
import time

import rclpy
from ginko_msgs.msg import ActivePlan, Configuration, Experience, MonitorEvent
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ginko_learner.errors import GinkoError
from ginko_monitor.conversions import event_msg, plan_from_msg
from ginko_monitor.monitors import MonitorEvent as Event
from ginko_monitor.monitors import MonitorResult, ReactiveMonitor
from ginko_ros import qos
from ginko_ros.cdr import CdrError, ConfigurationFields, decode_configuration
from ginko_ros.streams import UndecodableLog, take_queued

BATCH_PERIOD = 0.002  # s the spin loop pauses between wake-ups while a plan is monitored
#: ... and while none is: configurations are then only taken and dropped, and fewer, larger
#: batches halved the monitor's CPU during a 20,000-step wander (2.3 -> 1.1 s).
IDLE_BATCH_PERIOD = 0.010


class MonitorNode(Node):
    """Thin ROS wrapper of ReactiveMonitor: it reports, the executor patches."""

    def __init__(self) -> None:
        super().__init__('ginko_monitor')
        self._monitor: ReactiveMonitor | None = None  # of the active plan, while it runs
        self._plan_msg: ActivePlan | None = None  # its plan id, goal and revision
        self._events = self.create_publisher(MonitorEvent, 'ginko/monitor/events',
                                             qos.EVENTS)
        self.create_subscription(ActivePlan, 'ginko/active_plan', self._on_plan, qos.LATCHED)
        # Raw: while no plan is monitored (a wander) a configuration is taken and dropped
        # without being decoded at all; rclpy's conversion to a Python message was most of the
        # monitor's cost per step.
        self._undecodable = UndecodableLog(self.get_logger(), CdrError)
        self._configurations = self.create_subscription(
            Configuration, 'ginko/configuration', self._on_configuration_batch, qos.STREAM,
            raw=True)
        self.create_subscription(Experience, 'ginko/learner/misclassified',
                                 self._on_misclassified, qos.EVENTS)
        self._checked: tuple[int, int] | None = None  # (episode, step) last checked
        self.counts = {e.value: 0 for e in Event}
        self.counts['misclassified'] = 0

    @property
    def monitoring(self) -> bool:
        """Whether a plan is being monitored."""
        return self._monitor is not None and not self._monitor.finished

    def _emit(self, kind: str, step: int, configuration, message: str, action: str = '') -> None:
        index = self._monitor.index if self._monitor is not None else 0
        msg = event_msg(kind, step=step, plan_index=index, action=action,
                        configuration=configuration, message=message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._events.publish(msg)
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def _report(self, result: MonitorResult, step: int, configuration, action: str = '') -> None:
        """An event for what the monitor saw (nothing while the plan simply goes on)."""
        if result.event is not Event.CONTINUE:
            self._emit(result.event.value, step, configuration, result.message, action)

    def _on_plan(self, msg: ActivePlan) -> None:
        previous = self._plan_msg
        if not msg.active or not msg.steps:
            self._monitor = None
            return
        try:
            plan, goal = plan_from_msg(msg)
            # Deferred: a premature exit waits for the executor's patched revision.
            self._monitor = ReactiveMonitor(plan, goal, defer_patches=True)
        except GinkoError as err:
            self.get_logger().warning(f'ignoring a malformed active plan: {err}')
            self._monitor = None
            return
        self._plan_msg = msg
        self._checked = None
        if previous is not None and previous.plan_id == msg.plan_id and \
                msg.revision > previous.revision:
            self._emit('patch_plan', 0, (), f'the executor patched plan {msg.plan_id}: revision '
                       f'{msg.revision}, {len(msg.steps)} steps')

    def _on_configuration_batch(self, data: bytes) -> None:
        """This configuration and every one queued behind it (ginko_ros.streams)."""
        self._on_raw_configuration(data)
        take_queued(((self._configurations, self._on_raw_configuration),))

    def _on_raw_configuration(self, data: bytes) -> None:
        if self.monitoring:
            self._undecodable.handle(data, decode_configuration, '/ginko/configuration',
                                     self._on_configuration)

    def _on_configuration(self, msg: Configuration | ConfigurationFields) -> None:
        monitor = self._monitor
        if monitor is None or monitor.finished:
            return
        key = (msg.episode, msg.step)
        if key == self._checked:
            return  # the simulator's idle republish of the state checked last: no step
        self._checked = key
        steps = monitor.plan.steps
        action = steps[min(monitor.index, len(steps) - 1)].action if steps else ''
        try:
            result = monitor.check(msg.values)
        except GinkoError as err:
            self.get_logger().warning(f'configuration not monitored: {err}', once=True)
            return
        self._report(result, msg.step, msg.values, action)

    def _on_misclassified(self, msg: Experience) -> None:
        self._emit('misclassified', msg.after.step, msg.before.values,
                   f'{msg.action} showed {list(msg.behaviour)} where its region predicted '
                   'otherwise', msg.action)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = MonitorNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            # let configurations queue up: taken in batches
            time.sleep(BATCH_PERIOD if node.monitoring else IDLE_BATCH_PERIOD)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
