"""A token bucket: the simulator's stated limit on commands per second (ours, issue 17).

A flood of commands is the one input that makes every follower of the streams (the learner, the
recorder, the monitor) fall behind together, each losing different steps. The simulator is
where every step starts, so it is where a rate is stated: at most ``rate`` commands a second on
average, ``burst`` at once. A command over the limit is answered (success=false, a message that
says so) and nothing moves, as for any refused command; a lock-step client simply sends again.

>>> bucket = TokenBucket(rate=2.0, burst=2)
>>> [bucket.take(0.0), bucket.take(0.0), bucket.take(0.0), bucket.take(0.5), bucket.take(0.5)]
[True, True, False, True, False]
>>> bucket.refused
2
"""
from __future__ import annotations

from ginko_sim.errors import InvalidSettingError


class TokenBucket:
    """At most ``rate`` takes a second on average and ``burst`` at once; 0 means no limit."""

    __slots__ = ('rate', 'burst', '_tokens', '_time', 'refused')

    def __init__(self, *, rate: float, burst: int) -> None:
        if rate < 0 or burst < 1:
            raise InvalidSettingError(f'rate limit: need rate >= 0 and burst >= 1; got rate '
                                      f'{rate}, burst {burst}')
        self.rate = float(rate)
        self.burst = int(burst)
        self._tokens = float(burst)
        self._time: float | None = None
        self.refused = 0

    def take(self, now: float) -> bool:
        """Whether one more command may run at time ``now`` (seconds, monotonic)."""
        if self.rate == 0.0:
            return True
        if self._time is not None:
            self._tokens = min(self.burst, self._tokens + (now - self._time) * self.rate)
        self._time = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        self.refused += 1
        return False
