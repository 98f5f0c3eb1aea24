"""A ground-station link's data-rate budget in wall-clock bytes per second, as PX4's MAV_x_RATE.

Telemetry streams run on the simulation clock, so a SITL at 25 times real time sends 25 times
the messages per wall second; a ground station written in Python (MAVProxy) or on a slow laptop
cannot read that, its socket buffer overflows and the kernel drops datagrams, protocol replies
among them. Each link therefore has a budget. Like PX4's ``update_rate_mult``, it measures over
a short window of wall time what the streams offer and what the replies take, and scales every
stream by one factor so that the streams fit in what the replies leave; a stream thinned by a
factor m sends each sample with probability-free, evenly spread credit (m per sample, a sample
goes when the credit reaches 1), so all streams keep their proportions and their timestamps.
Replies (COMMAND_ACK, PARAM_VALUE, MISSION_*, STATUSTEXT, HEARTBEAT) are never thinned or
delayed. A budget of 0 means no limit.
"""
from __future__ import annotations

import time
from typing import Callable, Hashable

__all__ = ["LinkBudget", "MIN_FACTOR", "WINDOW_S"]

WINDOW_S = 0.1
"""Wall time over which offered and sent bytes are measured before the factor is updated, s."""
MIN_FACTOR = 0.01
"""The smallest factor (PX4's is 0.05; a SITL at 50 times real time needs less)."""


class LinkBudget:
    """The stream-thinning factor of one link.

    Parameters
    ----------
    rate_bytes_s : int
        The budget, bytes per second of wall time (> 0).
    clock : callable
        Wall clock, s (a test passes its own).

    Examples
    --------
    >>> now = [0.0]
    >>> budget = LinkBudget(1000, clock=lambda: now[0])
    >>> sent = 0
    >>> for k in range(2000):         # 100 bytes every ms: 100 kB/s offered for 2 s
    ...     now[0] = k * 0.001
    ...     sent += budget.admit("ATTITUDE", 100)
    >>> sent                          # 1 kB/s of 100-byte samples: 10 a second, the first too
    20
    """

    def __init__(self, rate_bytes_s: int, clock: Callable[[], float] = time.monotonic):
        if rate_bytes_s <= 0:
            raise ValueError("a budget is a positive number of bytes per second")
        self.rate_bytes_s = rate_bytes_s
        self.factor = 1.0
        self._clock = clock
        self._credit: dict[Hashable, float] = {}
        self._offered = self._replies = self._sent = 0
        self._allowance = rate_bytes_s * WINDOW_S
        self._window_start = clock()

    def admit(self, key: Hashable, nbytes: int) -> bool:
        """Should this stream sample (``nbytes`` long, of stream ``key``) go out?"""
        self._offered += nbytes
        now = self._clock()
        if now - self._window_start >= WINDOW_S:
            self._update(now)
        credit = self._credit.get(key, 1.0)
        if credit >= 1.0:
            if self._sent + self._replies + nbytes > self._allowance:
                # The window's bytes are spent: the factor, set from the window before, lags a
                # rise in what is offered (the SITL speeding up after a stall on a busy machine).
                # The sample waits with its credit kept, so the streams keep their proportions.
                return False
            self._credit[key] = credit - 1.0 + self.factor
            self._sent += nbytes
            return True
        self._credit[key] = credit + self.factor
        return False

    def reply(self, nbytes: int) -> None:
        """Count a reply sent on the link (replies are never thinned; they take from the budget)."""
        self._replies += nbytes

    def _update(self, now: float) -> None:
        elapsed = now - self._window_start
        offered = self._offered / elapsed
        if offered > 0.0:
            room = self.rate_bytes_s - self._replies / elapsed
            self.factor = min(1.0, max(MIN_FACTOR, room / offered))
        self._offered = self._replies = self._sent = 0
        self._window_start = now
