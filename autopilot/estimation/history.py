"""The estimate's recent past, so that a measurement that arrives late is compared with the
estimate of the time it was taken.

Motion capture stamps each position with the time it was *measured* (ODOMETRY's ``time_usec``)
and delivers it some latency later (10 ms on the imu rung by default). At the spiral's 9 m/s a
10 ms-old position is 9 cm behind the vehicle, nine times the measurement's noise: applied as if
it were current (as the Crazyflie does), it drags the estimate back and makes the innovations
look inconsistent. So each filter keeps its estimate at every prediction here and a measurement
is compared with the estimate interpolated at its own time (linearly for the position,
normalised-linearly for the attitude; past the newest entry, the estimate extrapolates with its
velocity and, when the filter gives it, its body rate: with a latency shorter than the
prediction period a measurement is newer than the newest entry, and an attitude left unturned
there differed from the measured one by the rate times up to one period, which made the EKF's
mocap attitude innovations inconsistent in a PX4 simulator's fast turns without latency).

The correction that results is applied to the *current* state with the current covariance, and
the same correction is added to every stored entry, as if the whole recent trajectory had been
off by it. That is Larsen et al.'s treatment of a delayed measurement ("Incorporation of time
delayed measurements in a discrete-time Kalman filter", CDC 1998) with their correction factor
``M = prod(F)`` over the delay taken as the identity: exact for a position offset, and for a
velocity error it neglects the position it makes over the delay (1 mm per 0.1 m/s at 10 ms).
The covariance ignores that the measured past state and the present are not the same state
(Larsen's cross term), which the same argument makes small when the delay is short against the
filter's time constants. The cost is one entry per prediction and a short scan per measurement;
re-running the filter from the measurement's time (the exact alternative) would cost one 9x9
prediction per step of delay.
"""
from __future__ import annotations

import math
from collections import deque

from .rotations import quat_mul, rotate_by

__all__ = ["History"]


class History:
    """Positions (world) and attitudes of the recent past, with their times.

    Corrections are not written into every entry: the history keeps their running sum (for the
    positions) and running product (for the attitudes, composed on the right as the filters
    apply them), stores each entry net of what had been applied when it was stored, and adds
    back what has been applied since when it is read. Each call is then O(1) but the lookup.

    Parameters
    ----------
    span_s : float
        How far back a measurement may look, s.
    period_s : float
        Expected time between entries (the filter's prediction period), s: sizes the buffer.

    Examples
    --------
    >>> h = History(span_s=0.05, period_s=0.01)
    >>> h.push(0.00, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    >>> h.push(0.01, (0.01, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    >>> [round(c, 9) for c in h.at(0.005)[0]], [round(c, 9) for c in h.at(0.02)[0]]
    ([0.005, 0.0, 0.0], [0.02, 0.0, 0.0])
    >>> h.shift((0.0, 1.0, 0.0))
    >>> [round(c, 9) for c in h.at(0.005)[0]]
    [0.005, 1.0, 0.0]
    """

    def __init__(self, span_s: float, period_s: float):
        self.span_s = span_s
        self._entries: deque = deque(maxlen=int(math.ceil(span_s / period_s)) + 2)
        self.clear()

    def clear(self) -> None:
        """Forget the past (a filter restart)."""
        self._entries.clear()
        self._velocity = (0.0, 0.0, 0.0)
        self._rate = None
        self._dp = (0.0, 0.0, 0.0)
        self._dq = (1.0, 0.0, 0.0, 0.0)

    def push(self, t_s: float, pos, quat, vel, rate=None) -> None:
        """Record the estimate at ``t_s``: position (world, m), attitude quaternion, and the world
        velocity (m/s) and body rate (rad/s, optional) that extrapolate the newest entry
        forward."""
        dx, dy, dz = self._dp
        w, x, y, z = self._dq
        self._entries.append((t_s, (pos[0] - dx, pos[1] - dy, pos[2] - dz),
                              quat_mul(quat, (w, -x, -y, -z))))
        self._velocity = vel
        self._rate = rate

    def at(self, t_s: float):
        """``(position, quaternion)`` estimated for time ``t_s``, or None if older than the
        oldest entry or the span."""
        entries = self._entries
        if not entries:
            return None
        t_new, p_new, q_new = entries[-1]
        turn = None
        if t_s >= t_new:
            dt = t_s - t_new
            if self._rate is not None and dt > 0.0:
                r = self._rate
                turn = (r[0] * dt, r[1] * dt, r[2] * dt)
            v = self._velocity
            pos, quat = (p_new[0] + v[0] * dt, p_new[1] + v[1] * dt, p_new[2] + v[2] * dt), q_new
        elif t_s < entries[0][0] or t_new - t_s > self.span_s:
            return None
        else:
            i = len(entries) - 2
            while entries[i][0] > t_s:
                i -= 1
            t0, p0, q0 = entries[i]
            t1, p1, q1 = entries[i + 1]
            a = (t_s - t0) / (t1 - t0)
            b = 1.0 - a
            pos = (b * p0[0] + a * p1[0], b * p0[1] + a * p1[1], b * p0[2] + a * p1[2])
            if q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3] < 0.0:
                q1 = (-q1[0], -q1[1], -q1[2], -q1[3])
            quat = (b * q0[0] + a * q1[0], b * q0[1] + a * q1[1],
                    b * q0[2] + a * q1[2], b * q0[3] + a * q1[3])
        dx, dy, dz = self._dp
        w, x, y, z = quat_mul(quat, self._dq)
        n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
        quat = (w * n, x * n, y * n, z * n)
        if turn is not None:
            quat = rotate_by(quat, *turn)
        return ((pos[0] + dx, pos[1] + dy, pos[2] + dz), quat)

    def shift(self, dp, dv=None, delta=None) -> None:
        """Add a correction to every entry: ``dp`` to the positions (world, m), ``dv`` to the
        extrapolating velocity (world, m/s), and turn the attitudes by the body-frame rotation
        vector ``delta`` (rad)."""
        dx, dy, dz = self._dp
        self._dp = (dx + dp[0], dy + dp[1], dz + dp[2])
        if delta is not None:
            self._dq = rotate_by(self._dq, *delta)
        if dv is not None:
            v = self._velocity
            self._velocity = (v[0] + dv[0], v[1] + dv[1], v[2] + dv[2])
