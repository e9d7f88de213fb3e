"""monitor_node: GINKO's plan monitors on the live configuration stream.

Follows the plan being executed (latched /ginko/active_plan) with the reactive monitor of the
paper (``ginko_monitor.monitors.ReactiveMonitor``) on every configuration (/ginko/configuration):
it reports when the goal is reached, when the next region is entered and when the current OQB is
left prematurely; on a premature exit it asks /ginko/plan for the patch plan the monitor needs,
from the current configuration to the next OQB of the original plan, splices it in and publishes
the patched plan as the plan's next revision (/ginko/monitor/patch_plan), which it follows from
then on. A request whose answer does not come within PATCH_TIMEOUT is asked again (a plan
request changes nothing), at most PATCH_TRIES times, and a patch plan that cannot be had fails
the plan with a 'plan_failed' event saying why (no planner, no answer, or the planner's
reason). It also reports every datum the learner found misclassified
(/ginko/learner/misclassified). Events go to /ginko/monitor/events
(ginko_msgs/msg/MonitorEvent), one message each; messages become the monitors' types and back
in ``ginko_monitor.conversions`` only.

The navigation action executes its plans with the same pure monitors in-process (one round
trip per step); this node is the graph-level view of them, for users, tools and the bag.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import cast

import rclpy
from ginko_msgs.msg import ActivePlan, Configuration, Experience, MonitorEvent
from ginko_msgs.srv import Plan as PlanSrv
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from ginko_learner.errors import GinkoError
from ginko_monitor.conversions import (
    event_msg, patch_request, plan_from_msg, plan_to_msg, steps_from_msgs)
from ginko_monitor.monitors import MonitorEvent as Event
from ginko_monitor.monitors import MonitoredPlan, MonitorResult, ReactiveMonitor
from ginko_ros import qos
from ginko_ros.calls import AskAgain
from ginko_ros.cdr import CdrError, ConfigurationFields, decode_configuration
from ginko_ros.streams import UndecodableLog, take_queued

BATCH_PERIOD = 0.002  # s the spin loop pauses between wake-ups while a plan is monitored
#: ... and while none is: configurations are then only taken and dropped, and fewer, larger
#: batches halved the monitor's CPU during a 20,000-step wander (2.3 -> 1.1 s).
IDLE_BATCH_PERIOD = 0.010
PATCH_TIMEOUT = 1.0  # s to wait for a patch plan before asking again (an answer can be lost)
PATCH_TRIES = 3  # most requests for one patch plan


@dataclass
class _Asked:
    """A patch plan asked of /ginko/plan for the monitor's pending patch, not answered yet."""

    monitor: ReactiveMonitor  # the plan revision's monitor that waits for it
    ask: AskAgain  # the /ginko/plan request, asked again when its answer is overdue
    step: int
    configuration: tuple[float, ...]


class MonitorNode(Node):
    """Thin ROS wrapper of ReactiveMonitor, whose patch plans it asks of /ginko/plan."""

    def __init__(self) -> None:
        super().__init__('ginko_monitor')
        self._monitor: ReactiveMonitor | None = None  # of the active plan, while it runs
        self._plan_msg: ActivePlan | None = None  # its plan id, goal and revision
        self._events = self.create_publisher(MonitorEvent, 'ginko/monitor/events',
                                             qos.EVENTS)
        self._patch_pub = self.create_publisher(ActivePlan, 'ginko/monitor/patch_plan',
                                                qos.LATCHED)
        self._plan_client = self.create_client(PlanSrv, 'ginko/plan')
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
        self._asked: _Asked | None = None
        self._checked: tuple[int, int] | None = None  # (episode, step) last checked
        self.create_timer(PATCH_TIMEOUT / 10, self._check_patch)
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
        self._asked = None  # a patch for an earlier revision is no use now
        if not msg.active or not msg.steps:
            self._monitor = None
            return
        try:
            plan, goal = plan_from_msg(msg)
            self._monitor = ReactiveMonitor(plan, goal, defer_patches=True)
        except GinkoError as err:
            self.get_logger().warning(f'ignoring a malformed active plan: {err}')
            self._monitor = None
            return
        self._plan_msg = msg
        self._checked = None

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
        if result.event is Event.PREMATURE_EXIT:  # the reactive monitor asks for a patch
            self._request_patch(monitor, msg.step)

    def _request_patch(self, monitor: ReactiveMonitor, step: int) -> None:
        """The patch plan the monitor waits for: from where the OQB was left to its target."""
        pending = monitor.pending_patch
        assert pending is not None  # a premature exit left one
        if not self._plan_client.service_is_ready():
            self._report(monitor.no_patch(f'{self._plan_client.srv_name} is not available'),
                         step, pending.configuration)
            return
        ask = AskAgain(self._plan_client, patch_request(pending), retry_every=PATCH_TIMEOUT,
                       tries=PATCH_TRIES)
        self._asked = _Asked(monitor, ask, step, pending.configuration)
        self._listen(self._asked, ask.send())

    def _listen(self, asked: _Asked, future) -> None:
        future.add_done_callback(lambda done: self._on_patch(asked, done))

    def _check_patch(self) -> None:
        """Ask again for a patch plan whose answer is overdue; give up after PATCH_TRIES."""
        asked = self._asked
        if asked is None or asked.ask.future.done() or not asked.ask.overdue():
            return
        if asked.ask.again():
            self._listen(asked, asked.ask.future)
            return
        self._asked = None
        self._answered(asked, None, f'{self._plan_client.srv_name} did not answer '
                                    f'{asked.ask.tries} requests in {PATCH_TIMEOUT:g} s each')

    def _on_patch(self, asked: _Asked, future) -> None:
        if asked is not self._asked:
            return  # superseded by a newer plan revision, or given up
        self._asked = None
        response = future.result()
        if response is None or not response.success:
            self._answered(asked, None, response.message if response is not None else
                           'no answer')
            return
        try:
            patch = steps_from_msgs(response.steps)
        except GinkoError as err:
            self._answered(asked, None, f'the planner\'s patch plan is malformed: {err}')
            return
        self._answered(asked, patch, '')

    def _answered(self, asked: _Asked, patch: MonitoredPlan | None, why: str) -> None:
        """The monitor's patch plan (spliced in, the patched plan published), or why there is
        none (the plan fails)."""
        monitor = asked.monitor
        if monitor is not self._monitor or monitor.finished:
            return  # the plan ended meanwhile
        if patch is not None:
            try:
                result = monitor.patch(patch)
            except GinkoError as err:  # it does not end in the region asked for
                why = f'the planner\'s patch plan is unusable: {err}'
            else:
                self._publish_patched(asked, len(patch.steps), result)
                return
        self._report(monitor.no_patch(why), asked.step, asked.configuration)

    def _publish_patched(self, asked: _Asked, patch_steps: int, result: MonitorResult) -> None:
        """The plan with the patch spliced in, as the next revision of the plan it patches."""
        base = self._plan_msg
        assert base is not None  # the plan the patch is for
        plan = cast(MonitoredPlan, asked.monitor.plan)  # the monitor follows MonitoredPlans
        msg = plan_to_msg(plan, plan_id=base.plan_id, revision=base.revision + 1,
                          goal=base.goal)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._patch_pub.publish(msg)
        self._plan_msg = msg  # the monitor follows the patched plan now
        self._emit('patch_plan', asked.step, asked.configuration,
                   f'patch plan of {patch_steps} steps to the next OQB'
                   + (f' (asked {asked.ask.tries} times)' if asked.ask.tries > 1 else ''))
        if result.event is not Event.PATCH_PLAN:  # an empty patched plan is checked at once
            self._report(result, asked.step, asked.configuration)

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
