"""monitor_node: GINKO's plan monitors on the live configuration stream.

Follows the plan being executed (latched /ginko/active_plan) with the simple monitor of the paper
on every configuration (/ginko/configuration): it reports when the goal is reached, when the
next region is entered and when the current OQB is left prematurely; on a premature exit the
reactive monitor asks /ginko/plan for a patch plan from the current configuration to the next
OQB of the original plan and publishes it (/ginko/monitor/patch_plan); a request whose answer
does not come within PATCH_TIMEOUT is asked again (a plan request changes nothing), at most
PATCH_TRIES times, and a patch plan that cannot be had is reported as a 'plan_failed' event
saying why (no planner, no answer, or the planner's reason). It also reports every
datum the learner found misclassified (/ginko/learner/misclassified). Events go to
/ginko/monitor/events (ginko_msgs/msg/MonitorEvent), one message each.

The navigation action executes its plans with the same pure monitors in-process (one round
trip per step); this node is the graph-level view of them, for users, tools and the bag.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import rclpy
from ginko_msgs.msg import ActivePlan, Configuration, Experience, MonitorEvent
from ginko_msgs.srv import Plan as PlanSrv
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ginko_learner.box import Box
from ginko_learner.errors import GinkoError
from ginko_learner.relearn import CdrError, ConfigurationFields, decode_configuration
from ginko_learner.streams import UndecodableLog, take_queued
from ginko_monitor.monitors import MonitorEvent as Event
from ginko_monitor.monitors import SimpleMonitor

BATCH_PERIOD = 0.002  # s the spin loop pauses between wake-ups while a plan is monitored
#: ... and while none is: configurations are then only taken and dropped, and fewer, larger
#: batches halved the monitor's CPU during a 20,000-step wander (2.3 -> 1.1 s).
IDLE_BATCH_PERIOD = 0.010
STREAM_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=1000)
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
PATCH_TIMEOUT = 1.0  # s to wait for a patch plan before asking again (an answer can be lost)
PATCH_TRIES = 3  # most requests for one patch plan


@dataclass
class _PatchRequest:
    """A patch plan asked of /ginko/plan and not answered yet."""

    request: PlanSrv.Request
    base: ActivePlan  # the plan revision it patches
    index: int  # the step whose OQB was left
    step: int
    configuration: list[float]
    future: object = None
    sent: float = 0.0
    tries: int = 0


@dataclass(frozen=True)
class _Step:
    """A plan step as the monitors read it (ginko_monitor.monitors.StepLike)."""

    action: str
    oqb: Box
    next_region: Box
    expected_behaviour: tuple[int, ...]


@dataclass(frozen=True)
class _Plan:
    steps: tuple[_Step, ...]


def _box(msg) -> Box:
    return Box(tuple(msg.lower), tuple(msg.upper))


def plan_from_msg(msg: ActivePlan) -> tuple[_Plan, Box]:
    """The monitors' view of an ActivePlan message."""
    steps = tuple(_Step(action=s.action, oqb=_box(s.oqb), next_region=_box(s.next_region),
                        expected_behaviour=tuple(s.expected_behaviour)) for s in msg.steps)
    return _Plan(steps), _box(msg.goal)


class MonitorNode(Node):
    """Thin ROS wrapper of SimpleMonitor (and the reactive monitor's patch request)."""

    def __init__(self) -> None:
        super().__init__('ginko_monitor')
        self._monitor = SimpleMonitor()
        self._plan: _Plan | None = None
        self._goal: Box | None = None
        self._plan_msg: ActivePlan | None = None
        self._index = 0
        self._exited = False
        self._events = self.create_publisher(MonitorEvent, '/ginko/monitor/events',
                                             QoSProfile(depth=100))
        self._patch_pub = self.create_publisher(ActivePlan, '/ginko/monitor/patch_plan',
                                                LATCHED_QOS)
        self._plan_client = self.create_client(PlanSrv, '/ginko/plan')
        self.create_subscription(ActivePlan, '/ginko/active_plan', self._on_plan, LATCHED_QOS)
        # Raw: while no plan is monitored (a wander) a configuration is taken and dropped
        # without being decoded at all; rclpy's conversion to a Python message was most of the
        # monitor's cost per step.
        self._undecodable = UndecodableLog(self.get_logger(), CdrError)
        self._configurations = self.create_subscription(
            Configuration, '/ginko/configuration', self._on_configuration_batch, STREAM_QOS,
            raw=True)
        self.create_subscription(Experience, '/ginko/learner/misclassified',
                                 self._on_misclassified, QoSProfile(depth=100))
        self._patch: _PatchRequest | None = None
        self.create_timer(PATCH_TIMEOUT / 10, self._check_patch)
        self.counts = {e.value: 0 for e in Event}
        self.counts['misclassified'] = 0

    @property
    def monitoring(self) -> bool:
        """Whether a plan is being monitored."""
        return self._plan is not None

    def _emit(self, kind: str, step: int, configuration, message: str, action: str = '') -> None:
        msg = MonitorEvent(kind=kind, step=step, plan_index=self._index, action=action,
                           configuration=[float(v) for v in configuration], message=message)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._events.publish(msg)
        self.counts[kind] = self.counts.get(kind, 0) + 1

    def _on_plan(self, msg: ActivePlan) -> None:
        if not msg.active or not msg.steps:
            self._plan = self._goal = None
            return
        try:
            self._plan, self._goal = plan_from_msg(msg)
        except GinkoError as err:
            self.get_logger().warning(f'ignoring a malformed active plan: {err}')
            self._plan = self._goal = None
            return
        self._plan_msg = msg
        self._index = 0
        self._exited = False
        self._patch = None  # a patch of an earlier revision is no use now

    def _on_configuration_batch(self, data: bytes) -> None:
        """This configuration and every one queued behind it (ginko_learner.streams)."""
        self._on_raw_configuration(data)
        take_queued(((self._configurations, self._on_raw_configuration),))

    def _on_raw_configuration(self, data: bytes) -> None:
        if self._plan is None or self._goal is None:
            return
        self._undecodable.handle(data, decode_configuration, '/ginko/configuration',
                                 self._on_configuration)

    def _on_configuration(self, msg: Configuration | ConfigurationFields) -> None:
        if self._plan is None or self._goal is None:
            return
        try:
            result = self._monitor.check(self._plan, self._goal, self._index, msg.values)
        except GinkoError as err:
            self.get_logger().warning(f'configuration not monitored: {err}', once=True)
            return
        steps = self._plan.steps
        action = steps[min(self._index, len(steps) - 1)].action
        if result.event is Event.GOAL_REACHED:
            self._emit('goal_reached', msg.step, msg.values, result.message, action)
            self._plan = None
        elif result.event is Event.NEXT_REGION:
            self._index = result.index
            self._emit('next_region', msg.step, msg.values, result.message, action)
        elif result.event is Event.PREMATURE_EXIT and not self._exited:
            self._exited = True  # once per plan revision: the planner patches or replans
            self._emit('premature_exit', msg.step, msg.values, result.message, action)
            self._request_patch(list(msg.values), msg.step)

    def _request_patch(self, configuration: list[float], step: int) -> None:
        """The reactive monitor: a patch plan to the next OQB of the original plan."""
        steps = self._plan.steps
        nxt = steps[self._index + 1].oqb if self._index + 1 < len(steps) else self._goal
        if not self._plan_client.service_is_ready():
            self._emit('plan_failed', step, configuration,
                       f'no patch plan: {self._plan_client.srv_name} is not available')
            return
        self._patch = _PatchRequest(
            request=PlanSrv.Request(goal_lower=list(nxt.lower), goal_upper=list(nxt.upper),
                                    start=configuration),
            base=self._plan_msg, index=self._index, step=step, configuration=configuration)
        self._send_patch(self._patch)

    def _send_patch(self, patch: _PatchRequest) -> None:
        patch.tries += 1
        patch.sent = time.monotonic()
        patch.future = self._plan_client.call_async(patch.request)
        patch.future.add_done_callback(lambda future: self._on_patch(patch, future))

    def _check_patch(self) -> None:
        """Ask again for a patch plan whose answer is overdue; give up after PATCH_TRIES."""
        patch = self._patch
        if patch is None or patch.future.done() or \
                time.monotonic() - patch.sent < PATCH_TIMEOUT:
            return
        self._plan_client.remove_pending_request(patch.future)
        if patch.tries < PATCH_TRIES:
            self._send_patch(patch)
            return
        self._patch = None
        self._emit('plan_failed', patch.step, patch.configuration,
                   f'no patch plan: {self._plan_client.srv_name} did not answer '
                   f'{patch.tries} requests in {PATCH_TIMEOUT:g} s each')

    def _on_patch(self, patch: _PatchRequest, future) -> None:
        if patch is not self._patch:
            return  # superseded by a newer plan revision, or given up
        self._patch = None
        response = future.result()
        if response is None or not response.success:
            why = response.message if response is not None else 'no answer'
            self._emit('plan_failed', patch.step, patch.configuration, f'no patch plan: {why}')
            return
        base = patch.base
        result = ActivePlan(plan_id=base.plan_id, revision=base.revision + 1,
                            goal=base.goal, index=0, active=True,
                            steps=list(response.steps) + list(base.steps[patch.index + 1:]))
        result.header.stamp = self.get_clock().now().to_msg()
        self._patch_pub.publish(result)
        self._emit('patch_plan', patch.step, patch.configuration,
                   f'patch plan of {len(response.steps)} steps to the next OQB'
                   + (f' (asked {patch.tries} times)' if patch.tries > 1 else ''))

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
