"""Offboard setpoints, held and extrapolated in simulation time.

A ground station streams setpoints on its wall clock while the simulation may run many times
faster. Each setpoint carries the simulation time it is meant for (``time_boot_ms``; 0 means "on
arrival"); between setpoints the reference is extrapolated from that stamp with the setpoint's own
feed-forward terms: p(t) = p0 + v0 (t - t0) + a0 (t - t0)^2 / 2. A setpoint stamped ahead of the
simulation is held by the vehicle until its time (``navigation/offboard_queue.py``), so a sender that
keeps ahead gives the same reference at any speed-up. Components a setpoint leaves out are
anchored to the measured state when it takes effect (velocity-only setpoints integrate from
where the vehicle is).
Extrapolation is capped at ``MAX_EXTRAPOLATION_S``; a stream that stops for ``timeout_s`` of wall
time is lost, and the vehicle falls back to holding position (the commander decides).

Frames: everything here is the paper's ENU, SI units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .legs import elapsed_s

__all__ = ["PositionTarget", "AttitudeTarget", "MAX_EXTRAPOLATION_S"]

MAX_EXTRAPOLATION_S = 1.0


@dataclass
class PositionTarget:
    """An offboard position/velocity/acceleration/yaw setpoint, anchored and stamped (ENU, s)."""

    t0: float
    pos: tuple
    vel: tuple
    acc: tuple
    yaw: float
    yaw_rate: float
    wall_received: float

    @classmethod
    def anchored(cls, t0, pos, vel, acc, yaw, yaw_rate, meas, wall_now):
        """Fill, axis by axis, the components a setpoint ignores (NaN) from the state ``meas``.

        A given position pins the axis (velocity default 0); a velocity alone integrates from
        the measured position; an acceleration alone from the measured position and velocity.
        """
        p0, v0, a0 = [], [], []
        for i in range(3):
            has_p, has_v, has_a = (math.isfinite(pos[i]), math.isfinite(vel[i]),
                                   math.isfinite(acc[i]))
            p0.append(pos[i] if has_p else meas.pos_m[i])
            v0.append(vel[i] if has_v else (0.0 if has_p else meas.vel_m_s[i]))
            a0.append(acc[i] if has_a else 0.0)
        rate = yaw_rate if math.isfinite(yaw_rate) else 0.0
        heading = yaw if math.isfinite(yaw) else meas.euler_rad[2]
        return cls(t0, tuple(p0), tuple(v0), tuple(a0), heading, rate, wall_now)

    def at(self, t: float):
        """(pos, vel, acc, yaw, yaw_rate) at simulation time ``t`` s."""
        # Rounded to the microsecond (elapsed_s): the same interval is the same float in two
        # runs armed at different instants, so their references agree to the bit.
        dt = max(-MAX_EXTRAPOLATION_S, min(MAX_EXTRAPOLATION_S, elapsed_s(t, self.t0)))
        p, v, a = self.pos, self.vel, self.acc
        h = 0.5 * dt * dt
        pos = (p[0] + v[0] * dt + a[0] * h, p[1] + v[1] * dt + a[1] * h, p[2] + v[2] * dt + a[2] * h)
        vel = (v[0] + a[0] * dt, v[1] + a[1] * dt, v[2] + a[2] * dt)
        return pos, vel, a, self.yaw + self.yaw_rate * dt, self.yaw_rate


@dataclass
class AttitudeTarget:
    """An offboard attitude setpoint (paper's Euler angles, rad) with optional thrust (N)."""

    t0: float
    euler: tuple
    thrust_n: float | None
    hold_z: float
    wall_received: float
