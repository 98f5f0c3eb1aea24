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
its derivative (``control/command_filter.py``'s filter); ``tau_f`` is the torque the rotors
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

from .command_filter import CommandFilter
from .interface import Controller, gain
from .pid import DEG_PER_RAD, Pid, pwm_to_newton, to_firmware_attitude

__all__ = ["Indi"]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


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
        self.rate_filters = [CommandFilter(wn, zeta, self.dt) for _ in range(3)]
        self.torque_filters = [CommandFilter(wn, zeta, self.dt) for _ in range(3)]
        self._fresh = True

    def step(self, state, sp, y_dot, rotors):
        _, pos, vel, (phi, theta, psi), rates = state
        outer = self._outer
        attitude = to_firmware_attitude(phi, theta, psi)
        if sp.mode != self._mode:
            if sp.mode not in ("position", "attitude"):
                raise ValueError(f"unknown setpoint mode {sp.mode!r}")
            outer._reinitialise(pos, attitude)
            self._mode = sp.mode
        tick = self._tick
        self._tick = tick + 1
        if tick % outer._pos_every == 0:
            outer._position(pos, vel, sp, attitude[2])
        if sp.mode == "position":
            target = (outer.attitude_sp[0] / DEG_PER_RAD, -outer.attitude_sp[1] / DEG_PER_RAD,
                      sp.yaw_rad)
        else:
            target = tuple(sp.euler_rad)
        applied = rotors.torque
        if self._fresh:            # the filters start settled on what they are first given
            for f, w in zip(self.rate_filters, rates):
                f.hold(w, 0.0)
            for f, u in zip(self.torque_filters, applied):
                f.hold(u, 0.0)
            self._fresh = False
        k_att, k_rate = self._k_att, self._k_rate
        v = self.airframe
        e = (target[0] - phi, target[1] - theta, _wrap(target[2] - psi))
        torques = []
        for k, inertia in enumerate((v.ix, v.iy, v.iz)):
            w_f, w_dot_f, _ = self.rate_filters[k].step(rates[k])
            tau_f = self.torque_filters[k].step(applied[k])[0]
            alpha_ref = k_rate * (k_att * e[k] - w_f)
            torques.append(tau_f + inertia * (alpha_ref - w_dot_f))        # the INDI increment
        thrust = 4.0 * pwm_to_newton(outer.thrust_pwm, outer.thrust_map)
        rd = (k_att * e[0], k_att * e[1], k_att * e[2])
        return thrust, tuple(torques), target, rd, (0.0, 0.0, 0.0)
