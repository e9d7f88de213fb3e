"""A probe node on domain A, while another graph runs on domain B; prints one JSON line.

Usage: isolation_probe.py A_DOMAIN B_DOMAIN [--settle 5] [--steps 20]

On A it waits until A's nodes and topics are visible, waits --settle seconds more, and lists
every node, topic and service it sees. Then it drives B's simulator (through B's own
/ginko/sim/execute and /ginko/action_command, from a second context on domain B) while
counting what arrives on A's /ginko/configuration: nothing may. Last, a control: one step on
A's simulator must arrive. It also lists what a node on B sees, so the test knows what would
give B away on A.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from ginko_msgs.msg import ActionCommand, Configuration
from ginko_msgs.srv import ExecuteAction
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ginko_ros.qos import STREAM as STREAM_QOS

GRAPH_NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor')


class Side:
    """A context, node and executor on one domain."""

    def __init__(self, domain: int, name: str) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.configurations: list[tuple[int, int, list[float]]] = []
        self.node.create_subscription(Configuration, '/ginko/configuration', self._on_config,
                                      STREAM_QOS)
        self.execute = self.node.create_client(ExecuteAction, '/ginko/sim/execute')
        self.commands = self.node.create_publisher(ActionCommand, '/ginko/action_command',
                                                   STREAM_QOS)

    def _on_config(self, msg: Configuration) -> None:
        self.configurations.append((msg.episode, msg.step, list(msg.values)))

    def spin(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def graph(self) -> dict:
        nodes = sorted(f'{ns.rstrip("/")}/{name}'
                       for name, ns in self.node.get_node_names_and_namespaces())
        topics = sorted(name for name, _ in self.node.get_topic_names_and_types())
        services = sorted(name for name, _ in self.node.get_service_names_and_types())
        return {'nodes': nodes, 'topics': topics, 'services': services}

    def wait_for_graph(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            seen = self.graph()
            names = [n.rsplit('/', 1)[-1] for n in seen['nodes']]
            if all(n in names for n in GRAPH_NODES) and '/ginko/configuration' in \
                    seen['topics'] and self.execute.service_is_ready():
                return True
            self.spin(0.2)
        return False

    def call_execute(self, action: str, repeat: int, timeout: float = 20.0):
        if not self.execute.wait_for_service(timeout_sec=timeout):
            return None
        future = self.execute.call_async(ExecuteAction.Request(action=action, repeat=repeat))
        deadline = time.monotonic() + timeout
        while not future.done() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return future.result() if future.done() else None

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument('a', type=int)
    parser.add_argument('b', type=int)
    parser.add_argument('--settle', type=float, default=5.0)
    parser.add_argument('--steps', type=int, default=20)
    args = parser.parse_args()
    out: dict = {}
    a = Side(args.a, 'ginko_isolation_probe_a')
    b = Side(args.b, 'ginko_isolation_probe_b')
    try:
        out['a_ready'] = a.wait_for_graph(60.0)
        out['b_ready'] = b.wait_for_graph(60.0)
        a.spin(args.settle)
        out['a_sees'] = a.graph()
        out['b_sees'] = b.graph()

        # Drive B's simulator on B; A's stream must stay silent. A's idle simulator republishes
        # its last configuration (same episode and step) once a second: not a step, not B's.
        idle = {(c[0], c[1]) for c in a.configurations}
        a.configurations.clear()
        response = b.call_execute('move_right', args.steps)
        out['b_execute'] = None if response is None else {
            'success': response.success, 'message': response.message,
            'step': response.configuration.step}
        for i in range(args.steps):
            msg = ActionCommand(action='move_up', id=10_000 + i, source='isolation_probe')
            msg.header.stamp = b.node.get_clock().now().to_msg()
            b.commands.publish(msg)
            b.spin(0.05)
            a.spin(0.05)
        b.spin(1.0)
        a.spin(3.0)
        out['b_configurations_on_b'] = len(b.configurations)
        steps_on_a = [c for c in a.configurations if (c[0], c[1]) not in idle]
        out['configurations_on_a_while_b_moved'] = steps_on_a[:5]
        out['count_on_a_while_b_moved'] = len(steps_on_a)
        out['idle_republishes_on_a'] = len(a.configurations) - len(steps_on_a)

        # Control: A's own simulator is heard on A.
        response = a.call_execute('move_up', 1)
        a.spin(2.0)
        out['a_execute'] = None if response is None else {
            'success': response.success, 'message': response.message,
            'step': response.configuration.step}
        out['count_on_a_after_a_moved'] = len(a.configurations)
    finally:
        a.close()
        b.close()
    print(json.dumps(out), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
