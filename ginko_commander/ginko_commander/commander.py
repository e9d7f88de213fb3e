"""GinkoCommander: script GINKO experiments from Python, in the spirit of Nav2's Simple Commander.

Non-blocking navigation (`navigate`, then poll `is_task_complete`, read `get_feedback` and
`get_result`), plans, models, classification, relearning and simulator resets, each a plain
method on a client with its own rclpy context, so it coexists with any other rclpy use.

>>> commander = GinkoCommander(domain_id=42)              # doctest: +SKIP
>>> commander.navigate([8.0, 8.0], [9.5, 9.5])             # doctest: +SKIP
>>> while not commander.is_task_complete():                # doctest: +SKIP
...     print(commander.get_feedback())
>>> commander.get_result().success                         # doctest: +SKIP
"""
from __future__ import annotations

import time
from typing import Optional, Sequence

import rclpy
from ginko_msgs.action import NavigateToRegion
from ginko_msgs.msg import LearnerStatus
from ginko_msgs.srv import Classify, ExecuteAction, GetModel, GetWorld, Plan, Relearn, Reset
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ginko_commander.errors import CommanderError
from ginko_ros import qos
from ginko_ros.calls import call_again, spinning


#: The services a commander calls, by its name for them (relative: in the graph's namespace).
CLIENTS = {'plan': (Plan, 'ginko/plan'), 'classify': (Classify, 'ginko/classify'),
           'get_model': (GetModel, 'ginko/get_model'), 'relearn': (Relearn, 'ginko/relearn'),
           'reset': (Reset, 'ginko/sim/reset'), 'get_world': (GetWorld, 'ginko/sim/get_world'),
           'execute': (ExecuteAction, 'ginko/sim/execute')}


class GinkoCommander:
    """A client of a running GINKO graph.

    Args:
        domain_id: the graph's ROS_DOMAIN_ID (None: the environment's).
        node_name: name of this client's node.
        timeout: default seconds to wait for a server or an answer.
        namespace: the graph's namespace (``/robot1``: its names are ``/robot1/ginko/...``);
            '' for none.
    """

    def __init__(self, *, domain_id: Optional[int] = None, node_name: str = 'ginko_commander',
                 timeout: float = 30.0, namespace: str = '') -> None:
        self.timeout = timeout
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        # Relative names below: in the graph's namespace when the node is in it.
        self.node = rclpy.create_node(node_name, context=self.context,
                                      namespace=namespace or None)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        deep = qos.SERVICE_CLIENT  # many may share a service with this client
        self._clients = {name: self.node.create_client(kind, service, qos_profile=deep)
                         for name, (kind, service) in CLIENTS.items()}
        self._navigate = ActionClient(self.node, NavigateToRegion, 'ginko/navigate')
        self._learner_status: Optional[LearnerStatus] = None
        self.node.create_subscription(LearnerStatus, 'ginko/learner/status',
                                      self._on_learner_status, qos.STATUS)
        self._goal_handle = None
        self._result_future = None
        self._feedback: Optional[NavigateToRegion.Feedback] = None
        self._result: Optional[NavigateToRegion.Result] = None
        self._status: Optional[int] = None

    # --- plumbing -------------------------------------------------------------------------
    def _wait(self, future, timeout: Optional[float] = None):
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while not future.done():
            if time.monotonic() > deadline:
                raise CommanderError('no answer within '
                                     f'{self.timeout if timeout is None else timeout:.1f} s')
            self.executor.spin_once(timeout_sec=0.01)
        return future.result()

    IDEMPOTENT = {'plan', 'classify', 'get_model', 'get_world'}

    def _call(self, name: str, request, timeout: Optional[float] = None):
        """Call a service; idempotent calls are sent again when an answer is lost.

        Fast DDS can drop the first answer of a server that (re)appeared a moment ago, e.g. a
        node the session restarted; asking again is safe for calls that change nothing.
        """
        client = self._clients[name]
        timeout = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + timeout
        if not client.wait_for_service(timeout_sec=timeout):
            raise CommanderError(f'service {client.srv_name} is not available')
        if name not in self.IDEMPOTENT:
            return self._wait(client.call_async(request), max(deadline - time.monotonic(), 0.1))
        response = call_again(client, request, timeout=max(deadline - time.monotonic(), 0.0),
                              retry_every=2.0, wait=spinning(self.executor, 0.01),
                              least_wait=0.1)
        if response is None:
            raise CommanderError(f'{client.srv_name} did not answer within {timeout:.1f} s')
        return response

    def _on_learner_status(self, msg: LearnerStatus) -> None:
        self._learner_status = msg

    def learner_status(self, timeout: float = 0.0) -> Optional[LearnerStatus]:
        """The newest /ginko/learner/status (experiences acknowledged, regions, ...)."""
        deadline = time.monotonic() + timeout
        self.executor.spin_once(timeout_sec=0.0)
        while self._learner_status is None and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return self._learner_status

    def spin(self, seconds: float) -> None:
        """Process callbacks for a while (feedback, status)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.02, max(deadline - time.monotonic(), 0)))

    # --- services ---------------------------------------------------------------------------
    def plan(self, goal_lower: Sequence[float], goal_upper: Sequence[float],
             start: Sequence[float] = (), *, max_depth: int = 0,
             cost: str = '') -> Plan.Response:
        """Plan with OQBs on the current model (start empty: the robot's configuration)."""
        return self._call('plan', Plan.Request(
            goal_lower=[float(v) for v in goal_lower], goal_upper=[float(v) for v in goal_upper],
            start=[float(v) for v in start], max_depth=max_depth, cost=cost))

    def get_model(self, action: str = '') -> GetModel.Response:
        return self._call('get_model', GetModel.Request(action=action))

    def classify(self, action: str, configuration: Sequence[float]) -> Classify.Response:
        return self._call('classify', Classify.Request(
            action=action, configuration=[float(v) for v in configuration]))

    def relearn(self, *, repartitioning: str = '', consistency: str = '', boundary: str = '',
                action: str = '') -> Relearn.Response:
        return self._call('relearn', Relearn.Request(
            repartitioning=repartitioning, consistency=consistency, boundary=boundary,
            action=action))

    def reset(self, configuration: Sequence[float] = ()) -> Reset.Response:
        """Put the simulated robot at a configuration (empty: the world's start)."""
        return self._call('reset', Reset.Request(
            configuration=[float(v) for v in configuration]))

    def get_world(self) -> GetWorld.Response:
        return self._call('get_world', GetWorld.Request())

    def execute(self, action: str, repeat: int = 1) -> ExecuteAction.Response:
        return self._call('execute', ExecuteAction.Request(action=action, repeat=repeat))

    # --- navigation -------------------------------------------------------------------------
    def navigate(self, goal_lower: Sequence[float], goal_upper: Sequence[float], *,
                 max_steps: int = 0, max_replans: int = 0, max_explore_steps: int = 0,
                 ask_for_assistance: bool = False) -> bool:
        """Send a NavigateToRegion goal without waiting for its end; True when accepted."""
        if not self._navigate.wait_for_server(timeout_sec=self.timeout):
            raise CommanderError('action /ginko/navigate is not available')
        goal = NavigateToRegion.Goal(
            goal_lower=[float(v) for v in goal_lower], goal_upper=[float(v) for v in goal_upper],
            max_steps=max_steps, max_replans=max_replans, max_explore_steps=max_explore_steps,
            ask_for_assistance=ask_for_assistance)
        self._feedback = self._result = None
        self._status = None
        handle = self._wait(self._navigate.send_goal_async(goal, self._on_feedback))
        if not handle.accepted:
            self._goal_handle = None
            return False
        self._goal_handle = handle
        self._result_future = handle.get_result_async()
        return True

    def _on_feedback(self, msg) -> None:
        self._feedback = msg.feedback

    def is_task_complete(self, timeout: float = 0.05) -> bool:
        """Spin a little; True once the navigation goal ended (or none was sent)."""
        if self._result_future is None:
            return True
        deadline = time.monotonic() + timeout
        while not self._result_future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)
        if self._result_future.done():
            wrapped = self._result_future.result()
            self._result, self._status = wrapped.result, wrapped.status
            return True
        return False

    def wait_for_task(self, timeout: Optional[float] = None) -> NavigateToRegion.Result:
        """Block until the navigation goal ends; return its result."""
        deadline = time.monotonic() + (timeout or float('inf'))
        while not self.is_task_complete(0.1):
            if time.monotonic() > deadline:
                raise CommanderError('navigation did not end in time')
        if self._result is None:
            raise CommanderError('no navigation goal was sent')
        return self._result

    def get_feedback(self) -> Optional[NavigateToRegion.Feedback]:
        return self._feedback

    def get_result(self) -> Optional[NavigateToRegion.Result]:
        return self._result

    def get_status(self) -> Optional[int]:
        """The goal's final action_msgs/GoalStatus code (4 succeeded, 5 canceled, 6 aborted)."""
        return self._status

    def cancel_task(self) -> bool:
        if self._goal_handle is None:
            return False
        response = self._wait(self._goal_handle.cancel_goal_async())
        return bool(response.goals_canceling)

    def destroy(self) -> None:
        self._navigate.destroy()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> GinkoCommander:
        return self

    def __exit__(self, *exc) -> None:
        self.destroy()
