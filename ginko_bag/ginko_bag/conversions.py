"""Translation between rclpy objects and ginko_bag's pure types; the only rclpy glue here.

Kept apart from ``recorder_node`` so the node's callbacks stay a few lines each.
"""
from __future__ import annotations

import importlib
from typing import Any, Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy, HistoryPolicy, QoSProfile as RclpyQoS, ReliabilityPolicy)
from std_msgs.msg import String

from ginko_bag.errors import SchemaError
from ginko_bag.metadata import QosProfile, duration_from_ns
from ginko_bag.schemas import split_type_name
from ginko_bag.status import RecorderStatus

_INFINITE_NS = 9223372036854775807


def _duration(value: Duration | Any) -> tuple[int, int]:
    nanoseconds = int(getattr(value, 'nanoseconds', 0))
    if nanoseconds >= _INFINITE_NS or nanoseconds < 0:
        nanoseconds = _INFINITE_NS
    return duration_from_ns(nanoseconds)


def _policy(value: Any) -> str:
    return str(getattr(value, 'name', value)).lower()


def qos_from_rclpy(profile: RclpyQoS) -> QosProfile:
    """A publisher's QoS (from graph introspection) as rosbag2 records it.

    Remote endpoints report ``history: unknown`` and ``depth: 0``; they are kept as reported.
    """
    return QosProfile(
        history=_policy(profile.history),
        depth=int(profile.depth),
        reliability=_policy(profile.reliability),
        durability=_policy(profile.durability),
        deadline=_duration(profile.deadline),
        lifespan=_duration(profile.lifespan),
        liveliness=_policy(profile.liveliness),
        liveliness_lease_duration=_duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: Sequence[QosProfile], depth: int) -> RclpyQoS:
    """rosbag2's ``adapt_request_to_offers``: reliable and transient local only if all offer it.

    A transient-local subscription receives what latched publishers sent before it existed.
    """
    reliable = bool(offered) and all(p.reliability == 'reliable' for p in offered)
    latched = bool(offered) and all(p.durability == 'transient_local' for p in offered)
    return RclpyQoS(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def import_message_type(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type``, imported by name.

    Raises:
        SchemaError: The package is not importable or has no such type.
    """
    package, namespace, name = split_type_name(type_name)
    try:
        module = importlib.import_module(f'{package}.{namespace}')
        return getattr(module, name)
    except (ImportError, AttributeError) as err:
        raise SchemaError(f'cannot import {type_name}: {err}') from err


def status_message(status: RecorderStatus) -> String:
    """The status as ``std_msgs/String`` JSON."""
    return String(data=status.to_json())
