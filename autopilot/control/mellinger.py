"""Mellinger and Kumar's controller (ICRA 2011) as the Crazyflie firmware runs it, written here
from its published structure and the firmware's defaults (``configs/controllers/mellinger.yaml``;
the firmware is GPL, only its facts are used).

At 500 Hz (the command held over the other millisecond), world ENU, body FLU, ``R`` of eq. (4):

    e_p = p_d - p, e_v = v_d - v, I_p += e_p dt (clamped per axis)
    F_d = m (a_d + g e3) + K_p e_p + K_v e_v + K_i I_p        (Mellinger eq. 6, gains in N)
    f   = F_d . R e3                                           (the thrust, N)
    z_d = F_d / |F_d|, y_d = z_d x x_c / |.|, x_c = (cos psi_d, sin psi_d, 0), x_d = y_d x z_d
    e_R = vee(R_d^T R - R^T R_d)                               (Mellinger eq. 8, without its 1/2)
    M   = -K_R e_R + K_w e_w + K_iM I_R + K_d d(e_w)/dt        (roll and pitch), "PWM"

in the firmware's units and signs: ``e_R`` and ``e_w = w_d - w`` with their pitch components
negated (the legacy pitch, positive nose up, as the legacy mixer takes it), ``I_R`` the integral
of ``-e_R``, the D term on the change of the roll and pitch rate errors, each command clamped to
+-32000 and the yaw command negated. The thrust becomes ``132000 f`` "PWM"; the legacy mixer and
the Crazyflie 2.0 thrust map (``control/pid.py``) turn the commands into four motor thrusts and
those into eq. (5)'s thrust and torques, the torque command an observer corrects. The desired
body rates are zero (the firmware takes them from the set point's attitude rates, which the
paper's set points do not carry; yaw rate included).

Attitude set points: ``R_d`` from the set point's Euler angles and the thrust from the vertical
part of ``F_d`` (the firmware's own attitude mode needs the thrust in the set point; holding the
altitude as eq. 20 does is our choice, ``docs/baselines.md``).
"""
from __future__ import annotations

import math
from math import cos, sin, sqrt

from dobc_sitl_shared.config import ConfigError

from .interface import Controller, gain
from .pid import pwm_to_newton
from .rotation import attitude_error, body_axes

__all__ = ["Mellinger"]


class Mellinger(Controller):
    """The firmware's Mellinger controller (see the module docstring)."""

    name = "mellinger"

    def __init__(self, vehicle, config, dt):
        super().__init__(vehicle, config, dt)
        path = config.get("__file__", "configs/controllers/mellinger.yaml")

        def section(key):
            if not isinstance(config.get(key), dict):
                raise ConfigError(path, key, "missing section")
            return config[key] | {"__file__": path}

        rate = gain(config, "rate_hz", "mellinger")
        n = round(1.0 / (rate * dt)) if rate > 0 else 0
        if n < 1 or abs(n * rate * dt - 1.0) > 1e-9:
            raise ConfigError(path, "rate_hz", f"{rate} Hz is not the control rate "
                              f"{1.0 / dt:g} Hz divided by a whole number")
        self._every, self._dt = n, n * dt
        pos, att = section("position"), section("attitude")
        g = {k: gain(pos, k, "mellinger") for k in
             ("kp_xy", "kd_xy", "ki_xy", "i_range_xy", "kp_z", "kd_z", "ki_z", "i_range_z")}
        self._kp = (g["kp_xy"], g["kp_xy"], g["kp_z"])
        self._kd = (g["kd_xy"], g["kd_xy"], g["kd_z"])
        self._ki = (g["ki_xy"], g["ki_xy"], g["ki_z"])
        self._i_range = (g["i_range_xy"], g["i_range_xy"], g["i_range_z"])
        a = {k: gain(att, k, "mellinger") for k in
             ("kR_xy", "kw_xy", "ki_m_xy", "i_range_m_xy", "kR_z", "kw_z", "ki_m_z", "i_range_m_z",
              "kd_omega_rp", "output_limit")}
        self._kR = (a["kR_xy"], a["kR_xy"], a["kR_z"])
        self._kw = (a["kw_xy"], a["kw_xy"], a["kw_z"])
        self._ki_m = (a["ki_m_xy"], a["ki_m_xy"], a["ki_m_z"])
        self._i_range_m = (a["i_range_m_xy"], a["i_range_m_xy"], a["i_range_m_z"])
        self._kd_omega = a["kd_omega_rp"]
        self._limit = a["output_limit"]
        self._mass_thrust = gain(config, "mass_thrust", "mellinger")
        self._pwm_max = gain(config, "pwm_max", "mellinger")
        tmap = section("thrust_map")
        self.thrust_map = {k: gain(tmap, k, "mellinger", positive=False) for k in ("a2", "a1", "a0")}
        self._arm = vehicle.l / math.sqrt(2.0)
        self.reset()

    def reset(self) -> None:
        self._tick = 0
        self.i_pos = [0.0, 0.0, 0.0]
        self.i_att = [0.0, 0.0, 0.0]
        self._prev_ew = None            # last (roll, legacy pitch) rate errors, for the D term
        self.thrust_pwm = 0.0
        self.commands = (0.0, 0.0, 0.0)
        self._target = (0.0, 0.0, 0.0)

    def step(self, state, sp, y_dot, rotors):
        tick = self._tick
        self._tick = tick + 1
        if tick % self._every:
            return self._out                  # held between updates, as the firmware holds it
        self._update(state, sp)
        t = self.thrust_pwm
        roll, pitch, yaw = self.commands
        r, p = roll / 2.0, pitch / 2.0
        top, tmap = self._pwm_max, self.thrust_map
        m1, m2, m3, m4 = t - r + p + yaw, t - r - p - yaw, t + r - p + yaw, t + r + p - yaw
        # Written out, not a generator: it is a tenth of an update (docs/performance.md).
        f1 = pwm_to_newton(0.0 if m1 < 0.0 else top if m1 > top else m1, tmap)
        f2 = pwm_to_newton(0.0 if m2 < 0.0 else top if m2 > top else m2, tmap)
        f3 = pwm_to_newton(0.0 if m3 < 0.0 else top if m3 > top else m3, tmap)
        f4 = pwm_to_newton(0.0 if m4 < 0.0 else top if m4 > top else m4, tmap)
        arm = self._arm
        torques = (arm * (-f1 - f2 + f3 + f4), arm * (-f1 + f2 + f3 - f4),
                   self.airframe.kappa * (-f1 + f2 - f3 + f4))
        self._out = (f1 + f2 + f3 + f4, torques, self._target, _ZERO3, _ZERO3)
        return self._out

    def _update(self, state, sp) -> None:
        v = self.airframe
        dt = self._dt
        _, pos, vel, (phi, theta, psi), (p, q, r) = state
        c1, c2, c3 = body_axes(phi, theta, psi)       # columns of R = Rz Ry Rx
        pos_d, vel_d, acc_d = sp.pos_m, sp.vel_m_s, sp.acc_m_s2
        i_pos = self.i_pos
        kp, kd, ki, i_range = self._kp, self._kd, self._ki, self._i_range
        m = v.m
        ex, ey, ez = pos_d[0] - pos[0], pos_d[1] - pos[1], pos_d[2] - pos[2]
        # Clamps as conditional expressions, min(max(x, -lim), lim) to the bit (NaN included)
        # without two calls each (docs/performance.md).
        ix, iy, iz = i_pos[0] + ex * dt, i_pos[1] + ey * dt, i_pos[2] + ez * dt
        lim = i_range[0]
        ix = -lim if ix < -lim else lim if ix > lim else ix
        lim = i_range[1]
        iy = -lim if iy < -lim else lim if iy > lim else iy
        lim = i_range[2]
        iz = -lim if iz < -lim else lim if iz > lim else iz
        self.i_pos = [ix, iy, iz]
        F = (m * acc_d[0] + kp[0] * ex + kd[0] * (vel_d[0] - vel[0]) + ki[0] * ix,
             m * acc_d[1] + kp[1] * ey + kd[1] * (vel_d[1] - vel[1]) + ki[1] * iy,
             m * (acc_d[2] + v.g) + kp[2] * ez + kd[2] * (vel_d[2] - vel[2]) + ki[2] * iz)
        if sp.mode == "position":
            thrust = F[0] * c3[0] + F[1] * c3[1] + F[2] * c3[2]
            norm = sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2])
            zd = (F[0] / norm, F[1] / norm, F[2] / norm)
            cy, sy = cos(sp.yaw_rad), sin(sp.yaw_rad)
            yd = (-zd[2] * sy, zd[2] * cy, zd[0] * sy - zd[1] * cy)       # z_d x (cy, sy, 0)
            n2 = sqrt(yd[0] * yd[0] + yd[1] * yd[1] + yd[2] * yd[2])
            yd = (yd[0] / n2, yd[1] / n2, yd[2] / n2)
            xd = (yd[1] * zd[2] - yd[2] * zd[1], yd[2] * zd[0] - yd[0] * zd[2],
                  yd[0] * zd[1] - yd[1] * zd[0])
            self._target = (math.atan2(yd[2], zd[2]), math.asin(max(-1.0, min(1.0, -xd[2]))),
                            math.atan2(xd[1], xd[0]))
        elif sp.mode == "attitude":
            pd, td, ydg = self._target = tuple(sp.euler_rad)
            spd, cpd, std, ctd, syd, cyd = sin(pd), cos(pd), sin(td), cos(td), sin(ydg), cos(ydg)
            xd = (cyd * ctd, syd * ctd, -std)
            yd = (cyd * std * spd - syd * cpd, syd * std * spd + cyd * cpd, ctd * spd)
            zd = (cyd * std * cpd + syd * spd, syd * std * cpd - cyd * spd, ctd * cpd)
            cos_tilt = c3[2]
            thrust = F[2] / cos_tilt if cos_tilt > 0.1 else F[2]
        else:
            raise ValueError(f"unknown setpoint mode {sp.mode!r}")
        # e_R = vee(R_d^T R - R^T R_d): (R_d^T R)_ij = d_i . c_j; the pitch component negated.
        e_x, e_y, e_z = attitude_error(xd, yd, zd, c1, c2, c3)
        e_r = (e_x, -e_y, e_z)
        e_w = (-p, q, -r)                 # w_d - w, legacy pitch: -(0) - (-q)
        prev, self._prev_ew = self._prev_ew, e_w
        d_roll = d_pitch = 0.0
        if prev is not None:
            d_roll, d_pitch = (e_w[0] - prev[0]) / dt, (e_w[1] - prev[1]) / dt
        i_att, lims = self.i_att, self._i_range_m
        a0, a1, a2 = i_att[0] - e_r[0] * dt, i_att[1] - e_r[1] * dt, i_att[2] - e_r[2] * dt
        lim = lims[0]
        a0 = -lim if a0 < -lim else lim if a0 > lim else a0
        lim = lims[1]
        a1 = -lim if a1 < -lim else lim if a1 > lim else a1
        lim = lims[2]
        a2 = -lim if a2 < -lim else lim if a2 > lim else a2
        ia = (a0, a1, a2)
        self.i_att = list(ia)
        kR, kw, ki_m, kdo = self._kR, self._kw, self._ki_m, self._kd_omega
        m_x = -kR[0] * e_r[0] + kw[0] * e_w[0] + ki_m[0] * ia[0] + kdo * d_roll
        m_y = -kR[1] * e_r[1] + kw[1] * e_w[1] + ki_m[1] * ia[1] + kdo * d_pitch
        m_z = -kR[2] * e_r[2] + kw[2] * e_w[2] + ki_m[2] * ia[2]
        lim = self._limit
        self.thrust_pwm = self._mass_thrust * thrust
        if self.thrust_pwm > 0.0:
            m_z = -m_z
            self.commands = (-lim if m_x < -lim else lim if m_x > lim else m_x,
                             -lim if m_y < -lim else lim if m_y > lim else m_y,
                             -lim if m_z < -lim else lim if m_z > lim else m_z)
        else:
            self.commands = (0.0, 0.0, 0.0)
            self.i_pos = [0.0, 0.0, 0.0]
            self.i_att = [0.0, 0.0, 0.0]


_ZERO3 = (0.0, 0.0, 0.0)
