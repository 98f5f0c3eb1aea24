"""The flight core's vocabulary: what the controller is told (:class:`MeasuredState`) and asked
(:class:`Setpoint`) each step, in the paper's frames (world ENU, body FLU, ZYX Euler angles) and SI
units. The HIL link builds the first, the navigator the second, the flight controller reads both.
"""
from __future__ import annotations

from typing import NamedTuple

__all__ = ["MeasuredState", "Setpoint"]

_V3 = (0.0, 0.0, 0.0)

# MeasuredState and Setpoint are NamedTuples rather than frozen dataclasses: as immutable, and
# one of each is built every 1 ms step, which takes a third of the time as a NamedTuple.


class MeasuredState(NamedTuple):
    """What the controller is told at one step (ENU world, FLU body, SI units).

    Attributes
    ----------
    t : float
        Simulation time, s.
    pos_m, vel_m_s : tuple of 3 floats
        Position (m) and velocity (m/s), ENU.
    euler_rad : tuple of 3 floats
        phi, theta, psi (ZYX, eq. 4), rad.
    rates_rad_s : tuple of 3 floats
        Body rates p, q, r (FLU), rad/s.
    """

    t: float
    pos_m: tuple = _V3
    vel_m_s: tuple = _V3
    euler_rad: tuple = _V3
    rates_rad_s: tuple = _V3


class Setpoint(NamedTuple):
    """The reference for one step.

    Attributes
    ----------
    mode : {"position", "attitude"}
        ``position``: track ``pos_m`` (ENU) with feed-forward ``vel_m_s``, ``acc_m_s2`` and yaw
        ``yaw_rad``, ``yaw_rate_rad_s``. ``attitude``: track ``euler_rad`` with feed-forward
        ``euler_rate_rad_s``, ``euler_acc_rad_s2``; altitude from ``pos_m[2]``, ``vel_m_s[2]``,
        ``acc_m_s2[2]`` in both modes, unless ``thrust_n`` (N) gives the collective thrust
        directly (an attitude setpoint with thrust; the allocation's limits still apply).
    """

    mode: str = "position"
    pos_m: tuple = _V3
    vel_m_s: tuple = _V3
    acc_m_s2: tuple = _V3
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    euler_rad: tuple = _V3
    euler_rate_rad_s: tuple = _V3
    euler_acc_rad_s2: tuple = _V3
    thrust_n: float | None = None
