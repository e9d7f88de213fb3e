"""ginko_foxglove: the graph's topics live over the Foxglove WebSocket protocol.

What ``foxglove_bridge`` does for a ROS install, with the Foxglove SDK (``foxglove-sdk``, the
protocol's maintained library) and no C++ build: it polls the graph as the recorder does and,
for every topic with publishers (in its namespace, when it has one), subscribes raw with the
QoS adapted to the publishers' (``subscription_qos``: latched topics arrive as latched) and
advertises a channel of ``cdr`` messages with the type's ``ros2msg`` schema, the very text the
MCAP recorder stores (``ginko_bag.schemas``). The Foxglove app then shows the world
(``ginko/world_markers``), the robot, the learned regions (``ginko/region_markers``), the active
plan's OQBs (``ginko/plan_markers``) and every stream, live. Messages go out unchanged, so a
client decodes them as it decodes a bag's.

Parameters:
    host (str): Interface to listen on; ``127.0.0.1`` (the default) serves this machine only,
        ``0.0.0.0`` every interface (``scripts/ginko up --foxglove --all-interfaces``).
    port (int): TCP port (default 8765, Foxglove's; 0: any free one, logged).
    poll_period (float): Seconds between graph polls for new topics (default 0.5).
    depth (int): History depth of the subscriptions (default 10).
    include_hidden (bool): Also serve hidden topics (default false).

Exit codes: 0 on SIGINT or SIGTERM, 2 when the server cannot start (port in use, bad host).
"""
from __future__ import annotations

import sys
import time
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from ginko_bag.conversions import import_message_type, qos_from_rclpy, subscription_qos
from ginko_bag.errors import BagError
from ginko_bag.schemas import message_definition

NODE_NAME = 'ginko_foxglove'
SERVER_NAME = 'ginko'


class FoxgloveNode(Node):
    """Serves every topic of the graph (of its namespace) to Foxglove clients."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        import foxglove  # a pinned dependency (scripts/requirements.txt)
        self._foxglove = foxglove
        p = self._declare()
        self._depth = p['depth']
        self._include_hidden = p['include_hidden']
        self._namespace = self.get_namespace().rstrip('/')
        self._channels: dict[str, Any] = {}
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=p['host'],
                                                port=p['port'])
        except Exception as err:  # the SDK raises its own RuntimeError-like errors
            raise BagError(f'the Foxglove server cannot listen on {p["host"]}:{p["port"]}: '
                           f'{" ".join(str(err).split())}') from err
        self.port = self.server.port
        self.get_logger().info(f'Foxglove WebSocket server on ws://{p["host"]}:{self.port} '
                               f'(open it in the Foxglove app: Open connection, Foxglove '
                               f'WebSocket)')
        self._discover()
        self.create_timer(p['poll_period'], self._discover)

    def _declare(self) -> dict[str, Any]:
        d = ParameterDescriptor
        values = {
            'host': self.declare_parameter('host', '127.0.0.1', d(
                description='interface to listen on; 0.0.0.0: every interface')).value,
            'port': self.declare_parameter('port', 8765, d(
                description='TCP port of the WebSocket server; 0: any free one',
                integer_range=[IntegerRange(from_value=0, to_value=65535, step=1)])).value,
            'poll_period': self.declare_parameter('poll_period', 0.5, d(
                description='seconds between graph polls for new topics',
                floating_point_range=[FloatingPointRange(from_value=0.01,
                                                         to_value=60.0)])).value,
            'depth': self.declare_parameter('depth', 10, d(
                description='history depth of the subscriptions',
                integer_range=[IntegerRange(from_value=1, to_value=10000, step=1)])).value,
            'include_hidden': self.declare_parameter('include_hidden', False, d(
                description='also serve hidden topics')).value,
        }
        return values

    def _wanted(self, name: str) -> bool:
        if name in self._channels or name in self._skipped:
            return False
        if self._namespace and not name.startswith(self._namespace + '/'):
            return False  # another graph's
        return self._include_hidden or not topic_or_service_is_hidden(name)

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if not self._wanted(name):
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if publishers:
                self._serve(name, types[0], publishers)

    def _serve(self, name: str, msgtype: str, publishers: list[Any]) -> None:
        try:
            msg_class = import_message_type(msgtype)
            definition = message_definition(msgtype)
        except BagError as err:
            self._skipped.add(name)
            self.get_logger().warning(f'{name} not served: {err}')
            return
        fox = self._foxglove
        schema = fox.Schema(name=definition.name, encoding=definition.encoding,
                            data=definition.text.encode())
        channel = fox.Channel(name, message_encoding='cdr', schema=schema)
        offered = [qos_from_rclpy(p.qos_profile) for p in publishers if p.topic_type == msgtype]
        qos = subscription_qos(offered, self._depth)
        self._channels[name] = channel

        def forward(data: bytes, log=channel.log) -> None:
            log(data, log_time=time.time_ns())

        self._subs[name] = self.create_subscription(msg_class, name, forward, qos,
                                                             raw=True)
        self.get_logger().info(f'serving {name} [{msgtype}]')

    def close(self) -> None:
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = FoxgloveNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except BagError as err:
        print(f'{NODE_NAME}: {err}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            try:
                node.close()
            except AttributeError:  # the server never started
                pass
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
