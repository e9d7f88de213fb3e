"""planner_node: GINKO's OQB planner as a ROS 2 node.

Serves /ginko/plan (ginko_msgs/srv/Plan) on the newest model the learner latched on /ginko/model,
from a given start or the robot's current configuration (/ginko/configuration).
"""
from __future__ import annotations

import math
import sys
import time

import rclpy
from ginko_msgs.msg import Configuration
from ginko_msgs.msg import Model as ModelMsg
from ginko_msgs.srv import Plan as PlanSrv
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ginko_learner.conversions import model_from_msg
from ginko_learner.errors import GinkoError
from ginko_planner.conversions import plan_to_msgs
from ginko_planner.oqb import PlanningModel, goal_box, plan

LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
STREAM_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=100)
COSTS = ('steps', 'expected_steps')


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
            description='steps (fewest plan steps, the paper) or expected_steps '
                        '(fewest action steps, from the regions\' mean change)'))
        cost = self.get_parameter('cost').value
        if cost not in COSTS:
            raise GinkoError(f'parameter cost must be one of {COSTS}, got {cost!r}')
        self._model_msg: ModelMsg | None = None
        self._planning_model: PlanningModel | None = None
        self._configuration: list[float] | None = None
        self.create_subscription(ModelMsg, '/ginko/model', self._on_model, LATCHED_QOS)
        self.create_subscription(Configuration, '/ginko/configuration', self._on_configuration,
                                 STREAM_QOS)
        self.create_service(PlanSrv, '/ginko/plan', self._plan)

    def _on_model(self, msg: ModelMsg) -> None:
        self._model_msg = msg
        self._planning_model = None  # built on the next request: most models are never used

    def _on_configuration(self, msg: Configuration) -> None:
        self._configuration = list(msg.values)

    def planning_model(self) -> PlanningModel | None:
        if self._planning_model is None and self._model_msg is not None:
            self._planning_model = PlanningModel(model_from_msg(self._model_msg))
        return self._planning_model

    def _plan(self, request: PlanSrv.Request, response: PlanSrv.Response):
        start_time = time.perf_counter()
        try:
            response = self._answer(request, response)
        except GinkoError as err:
            response.success, response.message = False, str(err)
        except (TypeError, ValueError, OverflowError) as err:  # malformed numbers
            response.success, response.message = False, f'invalid request: {err}'
        response.planning_time_ms = (time.perf_counter() - start_time) * 1e3
        return response

    def _answer(self, request: PlanSrv.Request, response: PlanSrv.Response):
        pm = self.planning_model()
        if pm is None or self._model_msg is None:
            response.success = False
            response.message = 'no model yet: the learner has not published /ginko/model'
            return response
        dim = len(self._model_msg.sensor_names)
        if len(request.goal_lower) != dim or len(request.goal_upper) != dim:
            raise GinkoError(
                f'goal_lower and goal_upper need {dim} values, one per sensor '
                f'{list(self._model_msg.sensor_names)}; got {len(request.goal_lower)} and '
                f'{len(request.goal_upper)}')
        goal = goal_box(request.goal_lower, request.goal_upper)
        if request.start:
            start = list(request.start)
        elif self._configuration is not None:
            start = self._configuration
        else:
            raise GinkoError('empty start and no configuration received yet on '
                             '/ginko/configuration: give a start')
        if len(start) != dim:
            raise GinkoError(f'start needs {dim} values, one per sensor, got {len(start)}')
        if not all(math.isfinite(v) for v in start):
            raise GinkoError(f'start must be finite, got {start}')
        cost = request.cost or self.get_parameter('cost').value
        if cost not in COSTS:
            raise GinkoError(f'cost must be one of {COSTS} or empty, got {cost!r}')
        result = plan(pm, start, goal,
                      max_depth=request.max_depth or self.get_parameter('max_depth').value,
                      max_nodes=self.get_parameter('max_nodes').value, cost=cost)
        response.success = True
        response.message = result.reason
        response.steps = plan_to_msgs(result)
        response.start = [float(v) for v in start]
        response.nodes_expanded = int(result.nodes_expanded)
        return response


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except GinkoError as err:
        print(f'planner_node: {err}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
