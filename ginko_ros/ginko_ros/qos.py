"""The QoS profiles of GINKO's topics and services, written once.

Every stream is reliable, keep-last and volatile (ROS's default profile): lock-step learning
needs every reading, and nothing needs a late joiner to get old ones. They differ only in
depth, on purpose: the depth is how far a reader may fall behind before a reliable keep-last
writer drops what it has not taken. Latched topics (a model, a world, a status) are reliable,
transient local and keep one message, so RViz, Foxglove and recorders that join late get the
last one, as ``ros2 topic echo --qos-durability transient_local`` would.
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ['EVENTS', 'LATCHED', 'LEARNER_STREAM', 'LINK_STREAM', 'PLAN_SERVICE', 'RELEARNS',
           'SERVICE_CLIENT', 'STATUS', 'STREAM', 'latched', 'reliable']


def reliable(depth: int) -> QoSProfile:
    """Reliable, keep the last ``depth``, volatile (ROS's default profile at that depth)."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.VOLATILE)


def latched(depth: int = 1) -> QoSProfile:
    """Reliable, keep the last ``depth``, transient local: late joiners get them."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.TRANSIENT_LOCAL)


STREAM = reliable(1000)
"""The lock-step streams (commands, configurations, executed actions) between the simulator,
the explorer and the monitor: a burst of a few hundred steps fits."""

LEARNER_STREAM = reliable(10000)
"""The learner's subscriptions to the streams: the learner learns in batches and may lag the
simulator by seconds of steps (``scripts/ginko replay`` keeps within 2,000 of it)."""

LINK_STREAM = reliable(100)
"""The planner's navigation link (``ginko_planner.lockstep``): one command in flight and its
answers, read at once by the thread that waits for them."""

LATCHED = latched(1)
"""Latched topics: the model, region and world markers, statuses, active and patch plans."""

RELEARNS = latched(100)
"""``/ginko/learner/relearns``: every relearn request of a run, for a recorder that joins late."""

EVENTS = reliable(100)
"""Event topics (monitor events, misclassified experiences): bursts of a few dozen."""

STATUS = reliable(10)
"""Periodic status topics (``/ginko/learner/status``): only the newest matters."""

PLAN_SERVICE = reliable(1000)
"""``/ginko/plan``, which serves many clients at once: with the services default (keep last
10) Fast DDS drops requests and answers once more than ten are queued (50 concurrent clients
lost 4 %)."""

SERVICE_CLIENT = reliable(1000)
"""Clients we control (``GinkoCommander``, ``scripts/ginko plan``): with Fast DDS every client of
a service receives every answer and keeps its own when it takes them, so a client with the
services default (keep last 10) among many busy ones loses its answer to the others' (50 plain
clients of /ginko/plan at once: figures in docs/reliability.md)."""
