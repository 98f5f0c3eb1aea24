"""The navigator: which reference the controller follows now, as a task of the current mode.

Each task turns (simulation time, measured state) into a ``Setpoint`` for the flight controller
and says when it is done. Modes map to tasks: hold (POSCTL, AUTO.LOITER), take-off, land, return
to launch, a mission item, or an offboard setpoint. Everything is in the paper's ENU frame, SI
units; simulation time is the only clock.
"""
from __future__ import annotations

import math

from ..core_types import Setpoint
from .legs import Leg

__all__ = ["Hold", "Goto", "Takeoff", "Land", "PositionStream", "AttitudeStream", "wrap_near"]

ZERO3 = (0.0, 0.0, 0.0)


def wrap_near(angle: float, reference: float) -> float:
    """``angle`` plus a multiple of 2 pi, as close as possible to ``reference`` (yaw unwrapping)."""
    return reference + math.remainder(angle - reference, 2.0 * math.pi)


def _position(pos, vel, acc, yaw, yaw_rate, meas) -> Setpoint:
    # Positional (mode, pos_m, vel_m_s, acc_m_s2, yaw_rad, yaw_rate_rad_s): once a control step,
    # and half the time of the keyword form.
    return Setpoint("position", pos, vel, acc, wrap_near(yaw, meas.euler_rad[2]), yaw_rate)


class Hold:
    """Hold a point and a heading."""

    name = "hold"

    def __init__(self, point, yaw: float):
        self.point, self.yaw = tuple(point), yaw

    def setpoint(self, t, meas):
        return _position(self.point, ZERO3, ZERO3, self.yaw, 0.0, meas)

    def done(self, t, meas) -> bool:
        return False


class Goto:
    """Fly a straight leg at a cruise speed; done within ``acceptance_m`` of its end point."""

    name = "goto"

    def __init__(self, start, end, t0: float, speed: float, yaw: float, acceptance_m: float):
        self.leg = Leg(start, end, t0, speed)
        self.yaw, self.acceptance = yaw, acceptance_m

    def setpoint(self, t, meas):
        pos, vel = self.leg.at(t)
        return _position(pos, vel, ZERO3, self.yaw, 0.0, meas)

    def start_at(self, t0: float) -> None:
        """Start the leg at time ``t0`` s instead (a task chosen while disarmed starts at arming)."""
        leg = self.leg
        self.leg = Leg(leg.start, leg.end, t0, leg.speed)

    def done(self, t, meas) -> bool:
        if not self.leg.done(t):
            return False
        e = self.leg.end
        p = meas.pos_m
        return math.dist(e, p) <= self.acceptance


class Takeoff(Goto):
    """Climb vertically to an altitude; done within ``acceptance_m`` of it."""

    name = "takeoff"

    def __init__(self, start, alt_m: float, t0: float, climb_m_s: float, yaw: float,
                 acceptance_m: float = 0.2):
        super().__init__(start, (start[0], start[1], alt_m), t0, climb_m_s, yaw, acceptance_m)

    def done(self, t, meas) -> bool:
        return self.leg.done(t) and abs(meas.pos_m[2] - self.leg.end[2]) <= self.acceptance


class Land(Goto):
    """Descend at the landing speed to slightly below the ground; the land detector ends it."""

    name = "land"
    BELOW_GROUND_M = 0.5

    def __init__(self, start, t0: float, speed_m_s: float, yaw: float):
        super().__init__(start, (start[0], start[1], -self.BELOW_GROUND_M), t0, speed_m_s, yaw, 0.0)

    def done(self, t, meas) -> bool:
        return False


class PositionStream:
    """Follow the latest offboard position target (see navigation/offboard.py)."""

    name = "offboard"

    def __init__(self, target):
        self.target = target

    def setpoint(self, t, meas):
        pos, vel, acc, yaw, rate = self.target.at(t)
        return _position(pos, vel, acc, yaw, rate, meas)

    def done(self, t, meas) -> bool:
        return False


class AttitudeStream:
    """Follow the latest offboard attitude target; the altitude is held unless thrust is given."""

    name = "offboard-attitude"

    def __init__(self, target):
        self.target = target

    def setpoint(self, t, meas):
        tg = self.target
        phi, theta, psi = tg.euler
        return Setpoint(mode="attitude", pos_m=(meas.pos_m[0], meas.pos_m[1], tg.hold_z),
                        euler_rad=(phi, theta, wrap_near(psi, meas.euler_rad[2])),
                        thrust_n=tg.thrust_n)

    def done(self, t, meas) -> bool:
        return False
