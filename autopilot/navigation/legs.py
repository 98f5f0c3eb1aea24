"""Reference legs: straight-line moves at a cruise speed and holds, in simulation time (ENU, SI).

The navigator flies the vehicle between points with a reference that moves along the line at the
cruise speed, with its velocity as feed-forward, rather than stepping the position reference: the
paper's position loop (eqs 24-26) has no limit on the velocity it asks for, and a 5 m step would
command a tilt far beyond anything linear.
"""
from __future__ import annotations

import math

__all__ = ["Leg", "elapsed_s"]


def elapsed_s(t: float, t0: float) -> float:
    """``t - t0`` in s, rounded to the microsecond (the HIL clock's resolution).

    Times are HIL stamps converted to seconds, and ``fl(t) - fl(t0)`` depends on ``t0``, not only
    on the interval: two runs armed at different instants would see the same interval a rounding
    error apart, and a leg or a hold that ends exactly on a step (2 m at 1 m/s, a 10 s hold)
    would end on either side of it. Rounded, the interval is the same float in every run.
    """
    return round((t - t0) * 1e6) * 1e-6


class Leg:
    """From ``start`` to ``end`` (ENU m) at ``speed`` m/s, starting at time ``t0`` s."""

    __slots__ = ("start", "end", "t0", "speed", "length", "unit")

    def __init__(self, start, end, t0: float, speed: float):
        self.start = tuple(start)
        self.end = tuple(end)
        self.t0 = t0
        self.speed = max(1e-3, speed)
        d = [e - s for s, e in zip(self.start, self.end)]
        self.length = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        self.unit = tuple(c / self.length for c in d) if self.length > 1e-9 else (0.0, 0.0, 0.0)

    @classmethod
    def hold(cls, point, t0: float) -> "Leg":
        """A leg that stays at ``point``."""
        return cls(point, point, t0, 1.0)

    def at(self, t: float):
        """(pos, vel) of the reference at time ``t``."""
        s = self.speed * elapsed_s(t, self.t0)
        if s >= self.length:
            return self.end, (0.0, 0.0, 0.0)
        s = max(0.0, s)
        u, v = self.unit, self.speed
        return ((self.start[0] + u[0] * s, self.start[1] + u[1] * s, self.start[2] + u[2] * s),
                (u[0] * v, u[1] * v, u[2] * v))

    def done(self, t: float) -> bool:
        """True once the reference has reached the end point."""
        return self.speed * elapsed_s(t, self.t0) >= self.length
