"""Taking queued stream messages in batches, for the nodes that follow the 2 kHz streams.

An executor wake-up costs ~300 us a message in rclpy 7.1 on these machines; taking the rest of
a subscription's queue inside its callback costs ~25 us a message. The learner and the monitor
use this (the recorder does the same for raw messages). A raw subscription's queue is taken raw
(bytes), like its callback's. No rclpy import: it works on the subscriptions the node made.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence


def take_queued(streams: Sequence[tuple[Any, Callable[[Any], None]]],
                limit: int = 2000) -> int:
    """Handle every message already queued on ``(subscription, handler)`` pairs, in rounds
    over the pairs, at most ``limit`` rounds; return how many were handled."""
    handled = 0
    for _ in range(limit):
        taken = False
        for subscription, handle_message in streams:
            handle = subscription.handle
            with handle:
                got = handle.take_message(subscription.msg_type, subscription.raw)
            if got is not None:
                handle_message(got[0])
                handled += 1
                taken = True
        if not taken:
            break
    return handled
