"""The rigid-body dynamics of eqs (1) to (4), as one derivative function on plain floats.

State (16 floats): x, y, z (m, ENU), vx, vy, vz (m/s, ENU), phi, theta, psi (rad, ZYX Euler angles
of the body FLU frame in ENU, eq. 4), p, q, r (rad/s, body FLU), Omega_1..4 (rad/s, rotor speeds).
Plain floats beat numpy at this size (measured in benchmarks/plant_step.py).
"""
from __future__ import annotations

import math

from autopilot.config import VehicleParams

__all__ = ["Derivative"]


class Derivative:
    """d(state)/dt for given rotor commands and matched disturbances.

    Parameters
    ----------
    vehicle : VehicleParams
        Table A1.
    """

    def __init__(self, vehicle: VehicleParams):
        self.v = vehicle
        self.arm = vehicle.l / math.sqrt(2.0)

    def __call__(self, s, cmd, dist):
        """Return the 16 state derivatives.

        Parameters
        ----------
        s : sequence of 16 floats
            The state (see module docstring).
        cmd : sequence of 4 floats
            Commanded rotor speeds Omega_d (rad/s), already within the rotor's limits.
        dist : sequence of 4 floats
            (d_phi, d_theta, d_psi) in N m and d_z in N: the matched disturbances of eqs (1), (2).
        """
        v = self.v
        _, _, _, vx, vy, vz, phi, theta, psi, p, q, r, w1, w2, w3, w4 = s
        kf = v.k_f
        f1, f2, f3, f4 = kf * w1 * w1, kf * w2 * w2, kf * w3 * w3, kf * w4 * w4
        # Eq. (5), with the pitch row's sign corrected (see simulator/rotors.py).
        uz = f1 + f2 + f3 + f4
        uphi = self.arm * (-f1 - f2 + f3 + f4)
        utheta = self.arm * (-f1 + f2 + f3 - f4)
        upsi = v.kappa * (-f1 + f2 - f3 + f4)
        omega_s = w2 + w4 - w1 - w3
        cphi, sphi = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        m = v.m
        # Eq. (1): translational dynamics (d_x, d_y are unmatched and out of scope, as in the paper).
        ax = (cpsi * sth * cphi + spsi * sphi) * uz / m
        ay = (spsi * sth * cphi - cpsi * sphi) * uz / m
        az = (cth * cphi * uz - m * v.g + dist[3]) / m
        # Eq. (2): rotational dynamics with the gyroscopic term J Omega_S.
        pd = (uphi + (v.iy - v.iz) * q * r - v.j * q * omega_s + dist[0]) / v.ix
        qd = (utheta + (v.iz - v.ix) * p * r + v.j * p * omega_s + dist[1]) / v.iy
        rd = (upsi + (v.ix - v.iy) * p * q + dist[2]) / v.iz
        # Eq. (3): body rates to Euler rates.
        tth = sth / cth
        phid = p + sphi * tth * q + cphi * tth * r
        thetad = cphi * q - sphi * r
        psid = (sphi * q + cphi * r) / cth
        # Eq. (7): first-order rotor lag.
        k = 1.0 / v.t_rot
        return (vx, vy, vz, ax, ay, az, phid, thetad, psid, pd, qd, rd,
                (cmd[0] - w1) * k, (cmd[1] - w2) * k, (cmd[2] - w3) * k, (cmd[3] - w4) * k)
