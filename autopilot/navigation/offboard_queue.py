"""The offboard setpoint queue: the setpoints a ground station streams, each applied at the
simulation time it is stamped for.

A setpoint stamped at or before the simulation's time takes effect at once; one stamped ahead
(within ``MAX_EXTRAPOLATION_S``) waits here until the first step at or after its stamp, so a
sender that keeps ahead of a faster-than-real-time simulation gives the same flight at any speed.
The queue also keeps what the commander judges the stream by: when a setpoint was last heard
(wall clock, for the offboard timeout) and the newest stamp heard (the offboard lockstep's
horizon). The targets in force are ``position`` and ``attitude``
(``navigation/offboard.py``), which the apply callbacks set.
"""
from __future__ import annotations

import bisect
import math

from .offboard import MAX_EXTRAPOLATION_S

__all__ = ["OffboardQueue", "MAX_PENDING_SETPOINTS", "STAMP_TOLERANCE_S"]

MAX_PENDING_SETPOINTS = 1000  # future-stamped offboard setpoints held at once (1 s at 1 kHz)
STAMP_TOLERANCE_S = 1e-6      # a ms stamp and a us clock compare equal within rounding


class OffboardQueue:
    """Setpoints waiting for their stamp, and the targets in force.

    Examples
    --------
    >>> q = OffboardQueue()
    >>> applied = []
    >>> q.schedule(2.0, lambda wall: applied.append(("late", wall)), now_t=1.0, wall_now=5.0)
    (True, '')
    >>> q.activate_due(1.5); applied
    []
    >>> q.activate_due(2.0); applied
    [('late', 5.0)]
    """

    def __init__(self):
        self.last_heard_wall = -math.inf
        self._arrivals = 0
        self.clear()

    def clear(self) -> None:
        """Forget the stream: no targets, nothing queued (a new flight starts from a new one)."""
        self.position = None          # PositionTarget in force
        self.attitude = None          # AttitudeTarget in force
        self.pending = []             # (stamp s, arrival no., apply, wall received), by stamp
        self.horizon = -math.inf      # newest stamp of this stream's setpoints, s

    @staticmethod
    def stamp(time_boot_ms: int, now_t: float) -> float:
        """The simulation time a setpoint is meant for: its stamp, or ``now_t`` for 0 and for a
        stamp more than MAX_EXTRAPOLATION_S away from it (a sender on its own clock, such as
        MAVSDK, which stamps with its own uptime)."""
        t = time_boot_ms / 1000.0
        if time_boot_ms <= 0 or abs(t - now_t) > MAX_EXTRAPOLATION_S:
            return now_t
        return t

    def schedule(self, stamp: float, apply, now_t: float, wall_now: float) -> tuple[bool, str]:
        """Call ``apply(wall_received)`` now, or in the first step at or after ``stamp``.

        A resend for the same stamp replaces the one queued; a full queue refuses (and the
        refused setpoint does not count as heard).
        """
        if stamp <= now_t + STAMP_TOLERANCE_S:
            self.last_heard_wall = wall_now
            self.horizon = max(self.horizon, stamp)
            apply(wall_now)
            return True, ""
        pending = self.pending
        i = bisect.bisect_left(pending, (stamp,))
        if i < len(pending) and abs(pending[i][0] - stamp) <= STAMP_TOLERANCE_S:
            del pending[i]
        elif len(pending) >= MAX_PENDING_SETPOINTS:
            return False, f"{MAX_PENDING_SETPOINTS} setpoints already queued ahead of time"
        self.last_heard_wall = wall_now
        self.horizon = max(self.horizon, stamp)
        self._arrivals += 1
        bisect.insort(pending, (stamp, self._arrivals, apply, wall_now))
        return True, ""

    def activate_due(self, t: float) -> None:
        """Apply, in stamp order, every queued setpoint due at ``t``."""
        pending = self.pending
        while pending and pending[0][0] <= t + STAMP_TOLERANCE_S:
            _, _, apply, wall_received = pending.pop(0)
            apply(wall_received)

    def reaches(self, t: float) -> bool:
        """Has a setpoint stamped at or after ``t`` (s) arrived?"""
        return t <= self.horizon + STAMP_TOLERANCE_S

    def fresh(self, wall_now: float, timeout_s: float, entering: bool = False) -> bool:
        """Is the stream alive on the wall clock?

        Staying in OFFBOARD: a target is in force and a setpoint arrived (queued ones count)
        within ``timeout_s``. Entering it: the target in force itself arrived within the
        timeout, so a vehicle never flies off towards a target left over from an earlier stream.
        """
        pos, att = self.position, self.attitude
        if pos is None and att is None:
            return False
        if entering:
            heard = max(tg.wall_received for tg in (pos, att) if tg is not None)
        else:
            heard = self.last_heard_wall
        return wall_now - heard < timeout_s

    def newest_target(self):
        """The target in force that arrived last: ``position`` or ``attitude`` (None: neither)."""
        pos, att = self.position, self.attitude
        if att is not None and (pos is None or att.wall_received >= pos.wall_received):
            return att
        return pos
