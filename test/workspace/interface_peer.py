"""One side of the interface round-trip test: `serve` answers every ginko_msgs service and the
NavigateToRegion action; `call` calls each of them once and prints one JSON line of results.

Run as a separate process so that the exchange crosses process boundaries over DDS.
"""
from __future__ import annotations

import json
import sys
import time

import rclpy
from rclpy.action import ActionClient, ActionServer, CancelResponse
from rclpy.node import Node

from ginko_msgs import srv
from ginko_msgs.action import NavigateToRegion
from ginko_msgs.msg import Box, CharacteristicRegion, Configuration, PlanStep, WorldObstacle

SERVICES = {
    'Plan': srv.Plan, 'Classify': srv.Classify, 'GetModel': srv.GetModel,
    'Relearn': srv.Relearn, 'Reset': srv.Reset, 'GetWorld': srv.GetWorld,
    'ExecuteAction': srv.ExecuteAction, 'Assist': srv.Assist,
}


def _answer(name: str, request, response):
    response.success = True
    response.message = f'{name} ok'
    if name == 'Plan':
        step = PlanStep(action='move_up', oqb=Box(lower=[-float('inf'), 0.0],
                                                   upper=[1.0, float('inf')]),
                        expected_behaviour=[0, 1], next_region=Box(
                            lower=list(request.goal_lower), upper=list(request.goal_upper)))
        response.steps = [step]
        response.start = list(request.start)
    elif name == 'Classify':
        response.region = CharacteristicRegion(action=request.action, id=3,
                                               behaviour=[1, 0], data_count=7, support=6,
                                               purity=6 / 7)
    elif name == 'GetModel':
        response.model.actions = ['move_right']
        response.model.regions = [CharacteristicRegion(action='move_right', behaviour=[1, 0])]
    elif name == 'Relearn':
        response.regions = 5
    elif name in ('Reset', 'ExecuteAction'):
        response.configuration = Configuration(step=1, names=['x', 'y'], values=[1.0, 1.0])
    elif name == 'GetWorld':
        response.obstacles = [WorldObstacle(name='A', box=Box(lower=[3.0, 0.0],
                                                              upper=[4.0, 6.0]))]
    return response


def serve() -> None:
    rclpy.init()
    node = Node('interface_server')
    for name, kind in SERVICES.items():
        node.create_service(kind, f'/test/{name}',
                            lambda req, resp, name=name: _answer(name, req, resp))

    def execute(goal_handle):
        fb = NavigateToRegion.Feedback(configuration=[1.0, 1.0], plan_index=0, phase='executing')
        goal_handle.publish_feedback(fb)
        goal_handle.succeed()
        return NavigateToRegion.Result(success=True, message='reached', steps_taken=3,
                                       final_configuration=list(goal_handle.request.goal_lower))

    ActionServer(node, NavigateToRegion, '/test/navigate', execute,
                 cancel_callback=lambda _: CancelResponse.ACCEPT)
    print('ready', flush=True)
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _wait(node: Node, future, timeout: float = 10.0):
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    if not future.done():
        raise TimeoutError('no answer')
    return future.result()


def call() -> None:
    rclpy.init()
    node = Node('interface_client')
    results = {}
    for name, kind in SERVICES.items():
        client = node.create_client(kind, f'/test/{name}')
        if not client.wait_for_service(timeout_sec=15.0):
            results[name] = 'no service'
            continue
        request = kind.Request()
        if name == 'Plan':
            request.goal_lower, request.goal_upper = [8.0, 8.0], [9.5, 9.5]
            request.start = [1.0, 1.0]
        elif name == 'Classify':
            request.action, request.configuration = 'move_right', [1.0, 2.0]
        response = _wait(node, client.call_async(request))
        results[name] = {'success': response.success, 'message': response.message}
        if name == 'Plan':
            results[name]['steps'] = [s.action for s in response.steps]
            results[name]['oqb_lower'] = list(response.steps[0].oqb.lower)
        if name == 'Classify':
            results[name]['purity'] = response.region.purity
    action = ActionClient(node, NavigateToRegion, '/test/navigate')
    feedback = []
    if action.wait_for_server(timeout_sec=15.0):
        goal = NavigateToRegion.Goal(goal_lower=[8.0, 8.0], goal_upper=[9.5, 9.5])
        handle = _wait(node, action.send_goal_async(
            goal, feedback_callback=lambda m: feedback.append(m.feedback.phase)))
        result = _wait(node, handle.get_result_async()).result
        results['NavigateToRegion'] = {'success': result.success, 'message': result.message,
                                       'steps_taken': result.steps_taken,
                                       'final': list(result.final_configuration),
                                       'feedback': feedback}
    print(json.dumps(results), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    {'serve': serve, 'call': call}[sys.argv[1]]()
