"""Rotors: the X-configuration mixer of eq. (5); the rotor lag of eq. (7) is in dynamics.py.

Rotor numbering is the paper's: 1 front-right, 2 rear-right, 3 rear-left, 4 front-left, body FLU.
Eq. (5) as printed has a sign error in its third row: with ``+ + + -`` equal thrusts would pitch
the vehicle. Deriving the torques from the geometry (tau = r x f, rotor i at (x_i, y_i)) gives
roll ``- - + +`` (tau_x = y_i f_i), pitch ``- + + -`` (tau_y = -x_i f_i) and yaw ``- + - +``; this is
also the only forward map of which eq. (6) is the exact inverse (the round-trip test proves it).
"""
from __future__ import annotations

import math

from shared.config import VehicleParams

__all__ = ["mix", "hover_speed"]


def mix(vehicle: VehicleParams, omega_sq: tuple[float, float, float, float]):
    """Eq. (5), corrected: squared rotor speeds (rad^2/s^2) -> (U_z N, U_phi, U_theta, U_psi N m)."""
    kf = vehicle.k_f
    f1, f2, f3, f4 = (kf * w for w in omega_sq)
    arm = vehicle.l / math.sqrt(2.0)
    return (f1 + f2 + f3 + f4,
            arm * (-f1 - f2 + f3 + f4),
            arm * (-f1 + f2 + f3 - f4),
            vehicle.kappa * (-f1 + f2 - f3 + f4))


def hover_speed(vehicle: VehicleParams) -> float:
    """Rotor speed (rad/s) at which four equal rotors carry the weight: eq. (6) with U_z = m g."""
    return math.sqrt(vehicle.m * vehicle.g / (4.0 * vehicle.k_f))
