"""The geometric tracking controller on SE(3): Lee, Leok and McClamroch (CDC 2010), as RotorPy
writes it (rotorpy 3.0.0, ``rotorpy/controllers/quadrotor_control.py``, ``SE3Control.update``),
with RotorPy's Crazyflie gains (``configs/controllers/se3.yaml``).

World ENU, body FLU, ``R = Rz(psi) Ry(theta) Rx(phi)`` (eq. 4's ZYX angles), ``e3 = (0, 0, 1)``:

    F_d   = m (-k_x e_x - k_v e_v + a_d + g e3),  e_x = x - x_d, e_v = v - v_d   (Lee eq. 12)
    f     = F_d . R e3                                                            (Lee eq. 15)
    b3_d  = F_d / |F_d|,  b2_d = (b3_d x b1_c) / |b3_d x b1_c|,  b1_c = (cos psi_d, sin psi_d, 0)
    R_d   = [b2_d x b3_d, b2_d, b3_d]
    e_R   = vee(R_d^T R - R^T R_d) / 2,  e_W = W - W_d,  W_d = (0, 0, psi_d_dot)   (Lee eqs 10, 11)
    M     = I (-k_R e_R - k_W e_W) + W x I W                                      (Lee eq. 16)

with the gains per unit of mass and inertia (RotorPy's form: ``k_x = m kp_pos``, ``k_R = I
kp_att``). As in RotorPy, Lee's feed-forward ``- I (W^ R^T R_d W_d - R^T R_d W_d_dot)`` is left
out (``W_d`` has only the yaw rate, ``W_d_dot`` is not computed); what is kept gives the same
rotor speeds as RotorPy's ``SE3Control`` on the same state (``tests/test_se3.py``).

Attitude setpoints (``SET_ATTITUDE_TARGET``): ``R_d`` is the setpoint's Euler angles, ``W_d``
their rates through eq. (3)'s inverse, and the thrust holds the altitude as eq. (20) does, the
vertical part of ``F_d`` over ``cos(phi) cos(theta)`` (a choice of ours, ``docs/baselines.md``).

For the observers the tracked attitude is ``R_d``'s ZYX angles, with rates ``W_d`` and zero
accelerations.
"""
from __future__ import annotations

from math import asin, atan2, cos, sin, sqrt

from .interface import Controller, gain
from .rotation import attitude_error, body_axes

__all__ = ["Se3"]


class Se3(Controller):
    """Lee et al.'s SE(3) controller (see the module docstring)."""

    name = "se3"

    def __init__(self, vehicle, config, dt):
        super().__init__(vehicle, config, dt)
        self._kx = gain(config, "kp_pos", "se3", 3)
        self._kv = gain(config, "kd_pos", "se3", 3)
        self._kr = gain(config, "kp_att", "se3")
        self._kw = gain(config, "kd_att", "se3")

    def step(self, state, sp, y_dot, rotors):
        v = self.airframe
        m, g = v.m, v.g
        _, pos, vel, (phi, theta, psi), (p, q, r) = state
        c1, c2, c3 = body_axes(phi, theta, psi)       # columns of R = Rz Ry Rx
        kx, kv = self._kx, self._kv
        pos_d, vel_d, acc_d = sp.pos_m, sp.vel_m_s, sp.acc_m_s2
        fz = m * (-kx[2] * (pos[2] - pos_d[2]) - kv[2] * (vel[2] - vel_d[2]) + acc_d[2] + g)
        if sp.mode == "position":
            fx = m * (-kx[0] * (pos[0] - pos_d[0]) - kv[0] * (vel[0] - vel_d[0]) + acc_d[0])
            fy = m * (-kx[1] * (pos[1] - pos_d[1]) - kv[1] * (vel[1] - vel_d[1]) + acc_d[1])
            u1 = fx * c3[0] + fy * c3[1] + fz * c3[2]                         # Lee eq. (15)
            norm = sqrt(fx * fx + fy * fy + fz * fz)
            # Components in locals and the clamp as conditionals: the same floats as tuples and
            # max(-1, min(1, .)) (NaN included), cheaper (docs/performance.md).
            b3x, b3y, b3z = fx / norm, fy / norm, fz / norm
            yaw = sp.yaw_rad
            cy, sy = cos(yaw), sin(yaw)
            # b2 = b3 x b1c / |.|, b1c = (cos yaw, sin yaw, 0)
            b2x, b2y, b2z = -b3z * sy, b3z * cy, b3x * sy - b3y * cy
            n2 = sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
            b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
            b1 = (b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x)
            b2, b3 = (b2x, b2y, b2z), (b3x, b3y, b3z)
            w_d = (0.0, 0.0, sp.yaw_rate_rad_s)
            sin_pitch = -b1[2]
            sin_pitch = sin_pitch if sin_pitch < 1.0 else 1.0
            sin_pitch = sin_pitch if sin_pitch > -1.0 else -1.0
            target = (atan2(b2z, b3z), asin(sin_pitch), atan2(b1[1], b1[0]))
            rd = (0.0, 0.0, sp.yaw_rate_rad_s)
        elif sp.mode == "attitude":
            pd, td, yd = target = sp.euler_rad
            spd, cpd, std, ctd, syd, cyd = sin(pd), cos(pd), sin(td), cos(td), sin(yd), cos(yd)
            b1 = (cyd * ctd, syd * ctd, -std)
            b2 = (cyd * std * spd - syd * cpd, syd * std * spd + cyd * cpd, ctd * spd)
            b3 = (cyd * std * cpd + syd * spd, syd * std * cpd - cyd * spd, ctd * cpd)
            rd = sp.euler_rate_rad_s
            # Body rates of the Euler rates (eq. 3 inverted) at the target.
            w_d = (rd[0] - std * rd[2], cpd * rd[1] + spd * ctd * rd[2],
                   -spd * rd[1] + cpd * ctd * rd[2])
            cos_tilt = c3[2]
            u1 = fz / cos_tilt if 0.0 < fz < v.u1_max * cos_tilt else min(fz, v.u1_max)
        else:
            raise ValueError(f"unknown setpoint mode {sp.mode!r}")
        # e_R = vee(R_d^T R - R^T R_d) / 2
        e_x, e_y, e_z = attitude_error(b1, b2, b3, c1, c2, c3)
        e_r = (0.5 * e_x, 0.5 * e_y, 0.5 * e_z)
        kr, kw = self._kr, self._kw
        ix, iy, iz = v.ix, v.iy, v.iz
        ew = (p - w_d[0], q - w_d[1], r - w_d[2])
        # W x I W (diagonal inertia)
        torques = (ix * (-kr * e_r[0] - kw * ew[0]) + (iz - iy) * q * r,
                   iy * (-kr * e_r[1] - kw * ew[1]) + (ix - iz) * p * r,
                   iz * (-kr * e_r[2] - kw * ew[2]) + (iy - ix) * p * q)
        return u1, torques, target, rd, _ZERO3


_ZERO3 = (0.0, 0.0, 0.0)
