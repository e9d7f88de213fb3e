"""planner_node: GINKO's OQB planner and performance element as a ROS 2 node.

Serves /ginko/plan (ginko_msgs/srv/Plan) on the newest model the learner latched on /ginko/model,
from a given start or the robot's current configuration (/ginko/sim/get_world), and the action
/ginko/navigate (ginko_msgs/action/NavigateToRegion): plan, execute monitored actions in
lock-step through the simulator, patch plans reactively, explore (or ask for assistance on
/ginko/assistance/request, answered through /ginko/assist) when planning fails, and plan again
on what the learner learned meanwhile. Plans being executed are latched on /ginko/active_plan.
Navigation talks to the world through a private node, ginko_planner_lockstep
(ginko_planner.lockstep), that only the navigation thread spins; /ginko/plan is served by a
second private node, ginko_planner_plan, on a single-threaded executor of its own thread.
"""
from __future__ import annotations

import itertools
import sys
import threading
import time
from dataclasses import fields
from typing import Sequence

import rclpy
from ginko_msgs.action import NavigateToRegion
from ginko_msgs.msg import ActivePlan, AssistanceRequest
from ginko_msgs.msg import Model as ModelMsg
from ginko_msgs.srv import Assist, GetModel, GetWorld
from ginko_msgs.srv import Plan as PlanSrv
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from ginko_learner.box import Box
from ginko_learner.conversions import box_to_msg, model_from_msg
from ginko_learner.errors import GinkoError
from ginko_planner.conversions import plan_markers, plan_to_msgs
from ginko_planner.errors import LinkError, NavigationAborted, NoPlanError
from ginko_planner.extremes import goal_note, start_note
from ginko_planner.lockstep import LockstepLink
from ginko_planner.navigation import NavigationLimits, Navigator
from ginko_planner.parameters import NavigationParameters
from ginko_planner.oqb import (COMPILED_SEARCH, COSTS, ROBUST_CLEARANCE_STEPS, PlanningModel,
                               goal_box, nominal_behaviours, plan, step_length)
from ginko_ros import qos
from ginko_ros.calls import answered_elsewhere, call_again

PLAN_NODE_NAME = 'ginko_planner_plan'
_REFUSED = (GinkoError, NavigationAborted, TypeError, ValueError, OverflowError)


def _refusal(err: Exception, what: str) -> str:
    """The message of a request refused with ``err`` (one of ``_REFUSED``): the core's error
    (``oqb.plan`` and ``Navigator`` check what they are given), or what was malformed."""
    if isinstance(err, (GinkoError, NavigationAborted)):
        return str(err)
    return f'invalid {what}: {err}'  # malformed numbers


class PlannerNode(Node):
    """Thin ROS wrapper of the OQB planner."""

    def __init__(self) -> None:
        super().__init__('ginko_planner')
        self.declare_parameter('max_depth', 24, ParameterDescriptor(
            description='most plan steps when a request says 0',
            integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]))
        self.declare_parameter('max_nodes', 20000, ParameterDescriptor(
            description='most subgoal regions one search expands',
            integer_range=[IntegerRange(from_value=1, to_value=10_000_000, step=1)]))
        self.declare_parameter('cost', 'steps', ParameterDescriptor(
            description='steps (fewest plan steps; ours, the paper names no cost) or '
                        'expected_steps (fewest action steps, from the regions\' mean change)'))
        for f in fields(NavigationParameters):  # their defaults and descriptions: written once
            about = f.metadata
            descriptor = ParameterDescriptor(description=about['description'])
            if about['floating_point_range'] is not None:
                lo, hi = about['floating_point_range']
                descriptor.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
            if about['integer_range'] is not None:
                lo, hi = about['integer_range']
                descriptor.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
            self.declare_parameter(f.name, f.default, descriptor)
        self.declare_parameter('max_steps', 4000, ParameterDescriptor(
            description='most action steps of one navigation when the goal says 0',
            integer_range=[IntegerRange(from_value=1, to_value=100_000_000, step=1)]))
        self.declare_parameter('max_steps_unseen', 500, ParameterDescriptor(
            description='most action steps of a navigation whose goal lies outside every '
                        'configuration seen so far, when the goal says 0 (its result says so)',
            integer_range=[IntegerRange(from_value=1, to_value=100_000_000, step=1)]))
        self.declare_parameter('max_replans', 400, ParameterDescriptor(
            description='most plans and patch plans of one navigation when the goal says 0',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]))
        self.declare_parameter('max_explore_steps', 150, ParameterDescriptor(
            description='most steps of one exploration when the goal says 0',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]))
        self.declare_parameter('seed', 0, ParameterDescriptor(description='exploration seed'))
        self.declare_parameter('frame_id', 'world', ParameterDescriptor(
            description='frame of the plan markers (ginko/plan_markers), as the regions\''))
        self.declare_parameter('step_timeout', 5.0, ParameterDescriptor(
            description='seconds to wait for the simulator to execute one action',
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=3600.0)]))
        self.declare_parameter('assistance_timeout', 60.0, ParameterDescriptor(
            description='seconds to wait for a human answer on /ginko/assist',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=86400.0)]))
        cost = self.get_parameter('cost').value
        if cost not in COSTS:
            raise GinkoError(f'parameter cost must be one of {COSTS}, got {cost!r}')
        self.navigation = NavigationParameters.from_mapping(
            {f.name: self.get_parameter(f.name).value for f in fields(NavigationParameters)})
        self._model_msg: ModelMsg | None = None
        self._planning_model: PlanningModel | None = None
        self._plan_readings: tuple[PlanningModel, dict, float] | None = None
        self._model_lock = threading.Lock()  # the model is swapped and read on three threads
        self._configuration: list[float] | None = None
        self.create_subscription(ModelMsg, 'ginko/model', self._on_model, qos.LATCHED)
        # /ginko/plan on a private node that main() spins on a SingleThreadedExecutor in a
        # thread of its own: served through this node's MultiThreadedExecutor (which the
        # navigation action needs) a request took ~0.6 ms more outside the callback and its
        # planning ~0.5 ms more, the executor's threads contending for the GIL
        # (bench/plan_latency.py). The name is resolved here, so remapping it still works.
        self.plan_node = rclpy.create_node(PLAN_NODE_NAME, context=self.context,
                                           use_global_arguments=False,
                                           start_parameter_services=False)
        self.plan_node.create_service(PlanSrv, self.resolve_service_name('ginko/plan'),
                                      self._plan, qos_profile=qos.PLAN_SERVICE)

        # Navigation: the action's execute callback blocks its own thread for the whole task and
        # talks to the world through its own LockstepLink (see ginko_planner.lockstep).
        self._assist_group = MutuallyExclusiveCallbackGroup()
        self._client_group = MutuallyExclusiveCallbackGroup()
        self._nav_lock = threading.Lock()
        self._link: LockstepLink | None = None
        self._nav_step = -1
        self._get_world = self.create_client(GetWorld, 'ginko/sim/get_world',
                                             callback_group=self._client_group)
        self._active_plan_pub = self.create_publisher(ActivePlan, 'ginko/active_plan',
                                                      qos.LATCHED)
        # The active plan's OQBs for RViz and Foxglove, beside ginko/region_markers.
        self._plan_markers_pub = self.create_publisher(MarkerArray, 'ginko/plan_markers',
                                                       qos.LATCHED)
        self._assist_pub = self.create_publisher(AssistanceRequest,
                                                 'ginko/assistance/request', qos.LATCHED)
        self.create_service(Assist, 'ginko/assist', self._on_assist,
                            callback_group=self._assist_group)
        self._assist_answer: list[str] | None = None
        self._assist_event = threading.Event()
        self._assist_id = 0
        self._plan_ids = itertools.count(1)
        self._search_said = ''  # the search the log last said /ginko/plan runs
        self._action_server = ActionServer(
            self, NavigateToRegion, 'ginko/navigate', self._navigate,
            goal_callback=self._accept_goal, cancel_callback=lambda _: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())
        if not COMPILED_SEARCH:
            self.get_logger().warning(
                'the compiled OQB search (ginko_planner/src/oqb_native.c) is not built: plans '
                'are the same, about 15x slower. Install a C compiler and python3-dev and '
                'rebuild ginko_planner.')

    def _on_model(self, msg: ModelMsg) -> None:
        self._set_model(msg)

    def _set_model(self, msg: ModelMsg) -> None:
        with self._model_lock:
            self._model_msg = msg
            self._planning_model = None  # built on the next request: most are never used

    def planning_model(self) -> PlanningModel | None:
        return self._model()[1]

    def _model(self) -> tuple[ModelMsg | None, PlanningModel | None]:
        """The newest model message and its PlanningModel, as one consistent pair."""
        with self._model_lock:
            if self._planning_model is None and self._model_msg is not None:
                self._planning_model = PlanningModel(model_from_msg(self._model_msg))
            return self._model_msg, self._planning_model

    def _plan(self, request: PlanSrv.Request, response: PlanSrv.Response):
        """/ginko/plan: the one place where the core's errors become ``success=False``."""
        start_time = time.perf_counter()
        try:
            response = self._answer(request, response)
        except _REFUSED as err:
            response.success, response.message = False, _refusal(err, 'request')
        response.planning_time_ms = (time.perf_counter() - start_time) * 1e3
        return response

    def _answer(self, request: PlanSrv.Request, response: PlanSrv.Response):
        """Plan as asked; ``plan`` checks the goal, start and cost and raises what is wrong."""
        msg, pm = self._model()
        if pm is None:
            raise GinkoError('no model yet: the learner has not published /ginko/model')
        assert msg is not None  # published with the planning model
        goal = goal_box(request.goal_lower, request.goal_upper)
        start = list(request.start) if request.start else self.current_configuration()
        # Optimistic: where the model has no evidence its exceptions are not trusted and the
        # actions' nominal behaviours hold (the plan's message then begins 'optimistic:');
        # clearance: plans pass obstructions with a few steps of room (see ginko_planner.oqb).
        optimistic = self.navigation.optimistic
        # The nominal behaviours and the step length are read off the model once per
        # PlanningModel: what plan() computes from them when given None, which took ~3 ms of
        # every request on a 500-region model (bench/plan_latency.py).
        readings = self._plan_readings
        if readings is None or readings[0] is not pm:
            nominal = nominal_behaviours(pm.model)
            readings = self._plan_readings = (pm, nominal, step_length(pm.model, nominal))
        _, nominal, margin = readings
        unseen = start_note(start, msg.known_lower, msg.known_upper, msg.sensor_names)
        try:
            result = plan(pm, start, goal,
                          max_depth=request.max_depth or self.get_parameter('max_depth').value,
                          max_nodes=self.get_parameter('max_nodes').value,
                          cost=request.cost or self.get_parameter('cost').value,
                          oqb=self.navigation.oqb,  # type: ignore[arg-type]  # an OqbMode
                          optimistic=optimistic, nominal=nominal,
                          margin=margin,
                          clearance=ROBUST_CLEARANCE_STEPS * margin if optimistic else 0.0)
        except NoPlanError as err:
            if not unseen:
                raise
            raise NoPlanError(f'{err.reason}; {unseen}',
                              nodes_expanded=err.nodes_expanded) from None
        response.success = True
        response.message = f'{result.reason}; {unseen}' if unseen else result.reason
        if result.search:  # last: which search made the plan, and why
            response.message += f'; search: {result.search}'
        if result.search and result.search != self._search_said:
            self._search_said = result.search  # said once, and again when it changes
            self.get_logger().info(f'planning with the {result.search}')
        response.steps = plan_to_msgs(result)
        response.start = [float(v) for v in start]
        response.nodes_expanded = int(result.nodes_expanded)
        return response

    # --- navigation ---------------------------------------------------------------------------
    def current_configuration(self) -> list[float]:
        """The robot's configuration now, from the simulator (the stream may not be followed)."""
        try:
            world = self._call(self._get_world, GetWorld.Request(), timeout=5.0)
        except NavigationAborted as err:
            raise GinkoError(
                f'empty start and no current configuration: {err}; give a start') from err
        return list(world.configuration.values)

    def _open_link(self) -> LockstepLink:
        """The navigation thread's link (made at the first navigation, kept: its topics stay
        matched, and a planner that never navigates costs the lock-step wander nothing)."""
        if self._link is None:
            self._link = LockstepLink(self.context, namespace=self.get_namespace())
            if not self._link.wait_for_world(10.0):
                raise NavigationAborted('the simulator\'s topics did not match in 10 s')
        link = self._link
        link.spin_until(lambda: False, 0.0)  # take what queued up since the last task
        return link

    def _accept_goal(self, goal) -> GoalResponse:
        # Goals are validated in the task itself, so a bad one ends with a message saying why.
        if self._nav_lock.locked():
            self.get_logger().warning('navigation goal rejected: another one is running')
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _call(self, client, request, timeout: float = 10.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise NavigationAborted(f'{client.srv_name} is not available')
        # Only idempotent calls come here: ask again when an answer is lost (Fast DDS can drop
        # the first answers of a server that was just restarted). The node's executor, spun by
        # another thread, completes the future.
        response = call_again(client, request, timeout=timeout, retry_every=2.0,
                              wait=answered_elsewhere, least_wait=0.1)
        if response is None:
            raise NavigationAborted(f'{client.srv_name} did not answer in {timeout:.0f} s')
        return response

    def world_step(self, action: str) -> list[float]:
        """Execute one action in lock-step through the navigation thread's own link."""
        assert self._link is not None  # opened before the task
        try:
            step, values = self._link.step(action, self.get_parameter('step_timeout').value)
        except LinkError as err:
            raise NavigationAborted(str(err)) from None
        self._nav_step = step
        return values

    def model_for_navigation(self):
        """The learner's model once it learned every step this task took (one service call)."""
        link, step = self._link, self._nav_step
        assert link is not None  # opened before the task
        link.spin_until(lambda: link.learner_step >= step, 2.0)
        try:
            response = link.call(link.get_model, GetModel.Request(), 10.0)
        except LinkError as err:
            raise NavigationAborted(str(err)) from None
        if not response.success:
            raise NavigationAborted(f'the learner gave no model: {response.message}')
        self._set_model(response.model)
        self.navigation_model_version = response.model.version
        return model_from_msg(response.model)

    def _publish_plan(self, result, target, goal: Box, revision: int) -> None:
        msg = ActivePlan(plan_id=self._plan_id, revision=revision, goal=box_to_msg(goal),
                         steps=plan_to_msgs(result), index=0, active=True)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._active_plan_pub.publish(msg)
        self._publish_plan_markers(msg)

    def _publish_plan_markers(self, active: ActivePlan) -> None:
        with self._model_lock:
            model = self._model_msg
        known = (model.known_lower, model.known_upper) if model is not None else ([], [])
        self._plan_markers_pub.publish(plan_markers(
            active.steps if active.active else [], active.goal, known_lower=known[0],
            known_upper=known[1], frame_id=self.get_parameter('frame_id').value,
            stamp=active.header.stamp))

    def _on_assist(self, request: Assist.Request, response: Assist.Response):
        if self._assist_id == 0:
            response.success, response.message = False, 'no assistance request is open'
            return response
        if request.request_id not in (0, self._assist_id):
            response.success = False
            response.message = f'request {request.request_id} is not open; {self._assist_id} is'
            return response
        if request.repeats and len(request.repeats) != len(request.actions):
            response.success = False
            response.message = (f'repeats needs one count per action: {len(request.actions)} '
                                f'actions, {len(request.repeats)} repeats')
            return response
        unknown = [a for a in request.actions if a not in self._actions]
        if unknown:
            response.success = False
            response.message = f'unknown actions {unknown}; actions are {self._actions}'
            return response
        repeats = list(request.repeats) or [1] * len(request.actions)
        self._assist_answer = [a for a, n in zip(request.actions, repeats) for _ in range(n)]
        self._assist_event.set()
        response.success = True
        response.message = f'{len(self._assist_answer)} steps to try'
        return response

    def _ask_assistance(self, request) -> list[str] | None:
        timeout = self.get_parameter('assistance_timeout').value
        self._assist_id += 1
        self._assist_answer = None
        self._assist_event.clear()
        msg = AssistanceRequest(request_id=self._assist_id,
                                configuration=list(request.configuration),
                                goal_lower=list(request.goal.lower),
                                goal_upper=list(request.goal.upper),
                                actions=list(request.actions), reason=request.reason)
        msg.header.stamp = self.get_clock().now().to_msg()
        self._assist_pub.publish(msg)
        self.get_logger().info(f'asked for assistance (request {self._assist_id}): '
                               f'{request.reason}')
        self._assist_event.wait(timeout)
        return self._assist_answer

    def _navigate(self, goal_handle):
        request = goal_handle.request
        result = NavigateToRegion.Result()
        with self._nav_lock:
            try:
                link = self._open_link()
                return self._run_navigation(goal_handle, request, result, link)
            except _REFUSED as err:
                result.success, result.message = False, _refusal(err, 'goal')
            finally:
                if self.context.ok():  # not when the node is shutting down under the task
                    self._plan_id = getattr(self, '_plan_id', 0)
                    done = ActivePlan(plan_id=self._plan_id, active=False)
                    done.header.stamp = self.get_clock().now().to_msg()
                    self._active_plan_pub.publish(done)
                    self._publish_plan_markers(done)
            if self.context.ok():
                goal_handle.abort()
            return result

    def _run_navigation(self, goal_handle, request, result, link: LockstepLink):
        try:
            world = link.call(link.get_world, GetWorld.Request(), 10.0)
        except LinkError as err:
            raise NavigationAborted(str(err)) from None
        self._nav_step = world.configuration.step
        self._actions = list(world.actions)
        goal = goal_box(request.goal_lower, request.goal_upper)
        start = list(world.configuration.values)
        p = self.get_parameter
        budget = request.max_steps or p('max_steps').value
        with self._model_lock:
            msg = self._model_msg
        known: tuple[Sequence[float], Sequence[float], Sequence[str]] = (
            (msg.known_lower, msg.known_upper, msg.sensor_names) if msg else ([], [], []))
        if not request.max_steps and goal_note(request.goal_lower, request.goal_upper, *known,
                                               budget):
            budget = min(budget, p('max_steps_unseen').value)
        unseen = goal_note(request.goal_lower, request.goal_upper, *known, budget)
        if unseen:
            self.get_logger().warning(f'navigation goal accepted: {unseen}')
        result.step_budget = budget
        limits = NavigationLimits(
            max_steps=budget,
            max_replans=request.max_replans or p('max_replans').value,
            max_explore_steps=request.max_explore_steps or p('max_explore_steps').value)
        self._plan_id = next(self._plan_ids)
        revisions = itertools.count()
        feedback = NavigateToRegion.Feedback()

        def on_feedback(fb) -> None:
            feedback.configuration = list(fb.configuration)
            feedback.plan_index = fb.plan_index
            feedback.plan_length = fb.plan_length
            feedback.action = fb.action
            feedback.steps_taken = fb.steps_taken
            feedback.patch_plans = fb.patch_plans
            feedback.phase = fb.phase.value
            goal_handle.publish_feedback(feedback)

        learner = _RemoteLearner(self)
        navigator = Navigator(
            self.world_step, learner, limits=limits, cost=p('cost').value,
            **self.navigation.navigator_options(),
            max_depth=p('max_depth').value, seed=p('seed').value + self._plan_id,
            ask_assistance=self._ask_assistance if request.ask_for_assistance else None,
            feedback=on_feedback, cancelled=lambda: goal_handle.is_cancel_requested,
            on_plan=lambda plan_, target: self._publish_plan(plan_, target, goal,
                                                             next(revisions)))
        outcome = navigator.navigate(start, goal)
        result.success = outcome.success
        result.message = f'{outcome.message}; {unseen}' if unseen else outcome.message
        result.steps_taken = outcome.steps_taken
        result.patch_plans = outcome.patch_plans
        result.relearns = outcome.relearns
        result.replans = outcome.replans
        result.explore_steps = outcome.explore_steps
        result.final_configuration = [float(v) for v in outcome.final_configuration]
        if goal_handle.is_cancel_requested:
            goal_handle.canceled()
        elif outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result


class _RemoteLearner:
    """The learner node as navigation sees it: it learns from the topics by itself, so
    ``observe`` has nothing to do; ``model`` fetches the model that includes every step."""

    def __init__(self, node: PlannerNode) -> None:
        self._node = node
        self.version = None

    def observe(self, before, action, after) -> None:
        return None

    def model(self):
        model = self._node.model_for_navigation()
        self.version = self._node.navigation_model_version
        return model


def _serve_plans(plan_node: Node, stop: threading.Event) -> None:
    """The /ginko/plan thread: its node on a single-threaded executor until shutdown."""
    executor = SingleThreadedExecutor(context=plan_node.context)
    executor.add_node(plan_node)
    try:
        while not stop.is_set() and plan_node.context.ok():
            executor.spin_once(timeout_sec=0.1)
    except ExternalShutdownException:
        pass
    finally:
        executor.remove_node(plan_node)


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    plan_thread = None
    stop_plans = threading.Event()
    try:
        node = PlannerNode()
        plan_thread = threading.Thread(target=_serve_plans, args=(node.plan_node, stop_plans),
                                       name='plan_service', daemon=True)
        plan_thread.start()
        executor = MultiThreadedExecutor(num_threads=4)
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except GinkoError as err:
        print(f'planner_node: {err}', file=sys.stderr)
        return 2
    finally:
        stop_plans.set()
        if plan_thread is not None:
            plan_thread.join(timeout=2.0)  # before its node goes
        if node is not None:
            node.plan_node.destroy_node()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
