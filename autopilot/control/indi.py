"""Incremental nonlinear dynamic inversion of the attitude (Smeur, Chu and de Croon, JGCD 2016)
on the Crazyflie firmware's position and velocity loops (``control/pid.py``).

Outer loops, 100 Hz: the firmware PID's position and velocity loops as ``pid`` flies them (its
gains, limits, 20 deg tilt and 1.1 m/s velocity set points, thrust base), giving the roll and
pitch set points and the thrust "PWM", which the Crazyflie 2.0 thrust map turns into newtons
(four motors at that command).

Attitude, every 1 ms step (the autopilot's rate; Smeur et al. ran 512 Hz):

    Omega_ref = k_att e,  e = (phi_d - phi, theta_d - theta, psi_d - psi)      (yaw wrapped)
    alpha_ref = k_rate (Omega_ref - Omega_f)
    tau_cmd   = tau_f + I (alpha_ref - Omega_dot_f)      (Smeur et al.'s INDI law, in torque units)

``Omega_f`` and ``Omega_dot_f`` are the measured body rates through a second-order low-pass and
its derivative (``control/command_filter.py``'s filter, as :class:`LowPass2`); ``tau_f`` is the torque the rotors
apply, as the autopilot's rotor model gives it from the speeds it commands (eq. 7: the
"rotor-speed feedback the rotor model gives"; a Crazyflie has no rotor-speed sensor either),
through the same filter, so the increment compares signals with the same delay (their
synchronisation). No observer may be added (``observer_refusal``): the next step's ``tau_f``
already holds the last correction, so a ``d_hat`` subtracted every step would accumulate; in
one process CDOBC on INDI tripled its roll offset under a constant torque. With the filters'
delays equal, ``tau_cmd = I alpha_ref - I H d`` for a
matched torque ``d``: the disturbance is rejected as ``(1 - A H) d`` (``A`` the rotor lag, ``H``
the filter) with no model of it, which is why INDI is the observers' most direct rival. The
effectiveness is the inertia (Table A1): no online adaptation (Smeur et al.'s adaptive part is
left out). The gains (``configs/controllers/indi.yaml``) are our choices for the paper's 50 ms
rotor lag (``docs/baselines.md``).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from .interface import Controller, gain
from .pid import DEG_PER_RAD, Pid, pwm_to_newton, to_firmware_attitude

__all__ = ["Indi"]


class LowPass2:
    """``r_ddot = wn^2 (u - r) - 2 zeta wn r_dot``, held input over each step (exact ZOH,
    ``scipy.linalg.expm`` of the augmented matrix): the filter of ``control/command_filter.py``
    in plain floats, since INDI runs six of them every step.

    :meth:`step` returns ``(r, r_dot)`` at this step, then advances with ``u``.
    """

    __slots__ = ("a", "b", "x0", "x1")

    def __init__(self, wn: float, zeta: float, dt: float):
        m = np.zeros((3, 3))
        m[:2, :2] = [[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]]
        m[1, 2] = wn * wn
        e = expm(m * dt)
        self.a = tuple(float(v) for v in e[:2, :2].ravel())
        self.b = (float(e[0, 2]), float(e[1, 2]))
        self.x0 = self.x1 = 0.0

    @property
    def state(self) -> tuple[float, float]:
        return self.x0, self.x1

    def hold(self, r: float, r_dot: float) -> None:
        self.x0, self.x1 = r, r_dot

    def step(self, u: float) -> tuple[float, float]:
        x0, x1 = self.x0, self.x1
        a00, a01, a10, a11 = self.a
        b0, b1 = self.b
        self.x0 = a00 * x0 + a01 * x1 + b0 * u
        self.x1 = a10 * x0 + a11 * x1 + b1 * u
        return x0, x1


class Indi(Controller):
    """INDI of the attitude on the firmware's outer loops (see the module docstring)."""

    name = "indi"
    outer_config = "pid"
    observer_refusal = ("its torque command is incremental (the applied torque plus a "
                        "correction) and rejects a matched torque by itself; an estimate "
                        "subtracted from it every step would be integrated")

    def __init__(self, vehicle, config, dt):
        super().__init__(vehicle, config, dt)
        self._outer = Pid(vehicle, config["__outer__"], dt)
        self._k_att = gain(config, "k_att", "indi")
        self._k_rate = gain(config, "k_rate", "indi")
        wn, zeta = gain(config, "filter_wn_rad_s", "indi"), gain(config, "filter_zeta", "indi")
        self._filter = (wn, zeta)
        self.reset()

    def reset(self) -> None:
        self._outer.reset()
        self._tick = 0
        self._mode = None
        wn, zeta = self._filter
        self.rate_filters = [LowPass2(wn, zeta, self.dt) for _ in range(3)]
        self.torque_filters = [LowPass2(wn, zeta, self.dt) for _ in range(3)]
        self._fresh = True

    def step(self, state, sp, y_dot, rotors):
        _, pos, vel, (phi, theta, psi), (p, q, r) = state
        if sp.mode != self._mode:
            if sp.mode not in ("position", "attitude"):
                raise ValueError(f"unknown setpoint mode {sp.mode!r}")
            self._outer._reinitialise(pos, to_firmware_attitude(phi, theta, psi))
            self._mode = sp.mode
        tick = self._tick
        self._tick = tick + 1
        outer = self._outer
        if tick % outer._pos_every == 0:          # the outer loops, 100 Hz
            outer._position(pos, vel, sp, psi * DEG_PER_RAD)
            self._thrust = 4.0 * pwm_to_newton(outer.thrust_pwm, outer.thrust_map)
        if sp.mode == "position":
            roll_sp, pitch_sp, _ = outer.attitude_sp
            target = (roll_sp / DEG_PER_RAD, -pitch_sp / DEG_PER_RAD, sp.yaw_rad)
        else:
            target = tuple(sp.euler_rad)
        t_phi, t_theta, t_psi = rotors.torque
        fr, ft = self.rate_filters, self.torque_filters
        if self._fresh:            # the filters start settled on what they are first given
            for f, w in zip(fr, (p, q, r)):
                f.hold(w, 0.0)
            for f, u in zip(ft, (t_phi, t_theta, t_psi)):
                f.hold(u, 0.0)
            self._fresh = False
        k_att, k_rate = self._k_att, self._k_rate
        v = self.airframe
        e_psi = (target[2] - psi + math.pi) % _TWO_PI - math.pi
        rd = (k_att * (target[0] - phi), k_att * (target[1] - theta), k_att * e_psi)
        # the INDI increment per axis: tau_f + I (k_rate (Omega_ref - Omega_f) - Omega_dot_f)
        w_f, w_dot_f = fr[0].step(p)
        u_x = ft[0].step(t_phi)[0] + v.ix * (k_rate * (rd[0] - w_f) - w_dot_f)
        w_f, w_dot_f = fr[1].step(q)
        u_y = ft[1].step(t_theta)[0] + v.iy * (k_rate * (rd[1] - w_f) - w_dot_f)
        w_f, w_dot_f = fr[2].step(r)
        u_n = ft[2].step(t_psi)[0] + v.iz * (k_rate * (rd[2] - w_f) - w_dot_f)
        return self._thrust, (u_x, u_y, u_n), target, rd, _ZERO3


_TWO_PI = 2.0 * math.pi
_ZERO3 = (0.0, 0.0, 0.0)
