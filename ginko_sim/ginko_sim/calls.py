"""Service calls that survive a lost answer, for every client of the simulator's services.

Right after discovery a server may answer before it has matched the client's response reader,
and DDS drops that answer; asking again is the usual remedy for a request that changes nothing
when repeated. Light on purpose (rclpy only): the lock-step explorer imports it at start.
"""
from __future__ import annotations

import time


def call_idempotent(executor, client, request, timeout: float, retry_every: float):
    """The answer to ``request`` on ``client``, sent again every ``retry_every`` s it is not
    answered, spinning ``executor``; None when no answer came within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        future = client.call_async(request)
        attempt_end = min(deadline, time.monotonic() + retry_every)
        while not future.done() and time.monotonic() < attempt_end:
            executor.spin_once(timeout_sec=0.05)
        if future.done():
            return future.result()
        client.remove_pending_request(future)
        if time.monotonic() >= deadline:
            return None
