"""Taking queued stream messages in batches, for the nodes that follow the 2 kHz streams.

An executor wake-up costs ~300 us a message in rclpy 7.1 on these machines; taking the rest of
a subscription's queue inside its callback costs ~25 us a message. The learner and the monitor
use this (the recorder does the same for raw messages). A raw subscription's queue is taken raw
(bytes), like its callback's. No rclpy import: it works on the subscriptions the node made.

:class:`UndecodableLog` is how every follower of a raw stream meets bytes that are no message.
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


class UndecodableLog:
    """Decodes raw stream messages; bytes that are no such message are counted and logged.

    A follower of a stream never stops for bad bytes: it logs the first of each topic, then
    at most one line in 5 s with the count so far, and goes on with the next message. The
    learner, the monitor and the explorer share this. ``logger``: a node's logger (rclpy's
    ``warning(message, throttle_duration_sec=...)``); ``errors``: what the decoders raise for
    bytes that are no such message (``ginko_ros.cdr``'s ``CdrError``).
    """

    def __init__(self, logger: Any, errors: type[Exception] | tuple[type[Exception], ...]
                 ) -> None:
        self._logger = logger
        self._errors = errors
        self.counts: dict[str, int] = {}

    def handle(self, data: bytes, decode: Callable[[bytes], Any], topic: str,
               handle: Callable[[Any], None]) -> None:
        """``handle(decode(data))``, or count and log ``data`` when it is no message."""
        try:
            msg = decode(data)
        except self._errors as err:
            count = self.counts[topic] = self.counts.get(topic, 0) + 1
            message = f'ignored {count} undecodable messages on {topic}; the last: {err}'
            if count == 1:
                self._logger.warning(message)
            else:
                self._logger.warning(message, throttle_duration_sec=5.0)
            return
        handle(msg)


class StepGaps:
    """Counts the executor's steps a follower never saw, from the step numbers it did see.

    The simulator and the adapter number their steps 1, 2, 3, ... across episodes (a reset
    keeps the count; a restarted simulator starts again at 0 in a fresh episode), so a jump from
    step s to s + k misses k - 1 steps; a step at or below the last one (a resend, a restart)
    misses none.

    >>> gaps = StepGaps()
    >>> [gaps.see(s) for s in (1, 2, 5, 5, 6, 0, 1)]
    [0, 0, 2, 0, 0, 0, 0]
    >>> gaps.unseen, gaps.gaps
    (2, 1)
    """

    __slots__ = ('last', 'unseen', 'gaps')

    def __init__(self, last: int | None = None) -> None:
        self.last = last
        self.unseen = 0
        self.gaps = 0

    def see(self, step: int) -> int:
        """Note a step seen; return how many steps before it were never seen."""
        last, self.last = self.last, step
        if last is None or step <= last + 1:
            return 0
        missing = step - last - 1
        self.unseen += missing
        self.gaps += 1
        return missing
