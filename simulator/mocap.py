"""A motion-capture system: the imu rung's position source, at its own rate and with latency.

At every step that is a multiple of the period (100 Hz: every 10th 1 ms step) the system
*measures* the true position (NED about home) and attitude, each with white Gaussian noise (per
axis; the attitude's on each NED/FRD Euler angle, which for the small standard deviations of a
motion-capture system is a small rotation about each axis). The sample then waits in a delay line
and is *delivered* ``latency_s`` later (rounded to whole steps), stamped with the time it was
measured, as a receiver of a real system sees it: arrival = measurement + latency.
"""
from __future__ import annotations

from collections import deque

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import MocapParams

from .sensor_noise import Normals, steps_per_sample

__all__ = ["Mocap"]


class Mocap:
    """``step(k, pos_ned, euler_ned_frd)`` at every step; the sample delivered at step ``k``.

    Parameters
    ----------
    params : MocapParams
    rng : numpy.random.Generator
        The motion capture's own stream: six draws per measurement.
    dt : float
        The plant's step, s.

    Attributes
    ----------
    every, latency_steps : int
        The period and the latency in steps.
    """

    def __init__(self, params: MocapParams, rng, dt: float):
        self.every = steps_per_sample(params.rate_hz, dt, "the motion capture")
        self.latency_steps = round(params.latency_s / dt)
        self._pos_std = params.position_std_m
        self._att_std = params.attitude_std_rad
        self._normals = Normals(rng, 6)
        self._line: deque = deque()

    def restart(self, rng) -> None:
        """Noise from ``rng`` from now on; the samples on their way are dropped."""
        self._normals = Normals(rng, 6)
        self._line.clear()

    def step(self, k: int, pos_ned, euler_ned_frd):
        """Measure at step ``k`` if due; return the sample due for delivery now, or None.

        A sample is ``(measured_k, north_m, east_m, down_m, (qw, qx, qy, qz))``: the step it
        was measured at, the measured position (NED about home) and attitude (FRD in NED).
        """
        self.measure(k, pos_ned, euler_ned_frd)
        return self.deliver(k)

    def measure(self, k: int, pos_ned, euler_ned_frd):
        """The measuring half of :meth:`step`: the sample taken at step ``k`` if due (it is
        then on its way, delivered ``latency_steps`` later), else None."""
        if k % self.every == 0:
            w, sp, sa = self._normals.next(), self._pos_std, self._att_std
            q = frames.euler_to_quat(euler_ned_frd[0] + sa * w[3], euler_ned_frd[1] + sa * w[4],
                                     euler_ned_frd[2] + sa * w[5])
            entry = (k + self.latency_steps, k, pos_ned[0] + sp * w[0],
                     pos_ned[1] + sp * w[1], pos_ned[2] + sp * w[2], q)
            self._line.append(entry)
            return entry[1:]
        return None

    def deliver(self, k: int):
        """The delivering half of :meth:`step`: the sample due at step ``k``, or None. With a
        latency of one step or more, a sample measured at ``k`` is never delivered at ``k``, so
        delivering before measuring gives what :meth:`step` gives (``ImuRung`` measures after
        its batch has gone)."""
        line = self._line
        if line and line[0][0] <= k:
            return line.popleft()[1:]
        return None
