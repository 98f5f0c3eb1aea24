"""A closed loop of plant and flight controller in one process, with no network.

A test instrument, not the product (the product is the two-process SITL): it lets the test suite
and the benchmarks check the control laws against the plant quickly. It follows the SITL's timing:
the controller sees the state at step k and its answer is applied from k to k+1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from dobc_sitl_shared.config import load_controller, load_vehicle
from simulator.plant import Plant
from simulator.rotors import hover_speed

__all__ = ["Run", "fly", "hover_setpoint"]


@dataclass
class Run:
    """Histories of one flight, one row per step (SI units, ENU / paper frames)."""

    t: np.ndarray            # s
    state: np.ndarray        # x y z vx vy vz phi theta psi p q r (true)
    omega: np.ndarray        # true rotor speeds, rad/s
    omega_cmd: np.ndarray    # commanded rotor speeds, rad/s
    dist: np.ndarray         # true d_phi d_theta d_psi d_z
    dist_est: np.ndarray     # estimated d_phi d_theta d_psi


def hover_setpoint(z: float = 1.0, yaw: float = 0.0) -> Setpoint:
    """A position setpoint holding (0, 0, z)."""
    return Setpoint(mode="position", pos_m=(0.0, 0.0, z), yaw_rad=yaw)


def fly(setpoint, duration_s: float, observer: str = "none", dist=None, noise=None,
        start_z: float = 1.0, vehicle=None, controller_config=None, dt: float = 0.001,
        controller=None, aerodynamics=None, plant=None) -> Run:
    """Fly ``setpoint(t) -> Setpoint`` for ``duration_s`` from hover at ``start_z``.

    Parameters
    ----------
    setpoint : callable or Setpoint
        The reference, a constant or a function of time (s).
    observer : str
        Registry name of the disturbance observer.
    dist : callable, optional
        ``t -> (d_phi, d_theta, d_psi, d_z)``; zero when omitted. With ``aerodynamics``, the
        wind follows: ``simulator.wind.DisturbanceAndWind``.
    noise : MeasurementNoise, optional
        Added to the measured position and velocity.
    controller : FlightController, optional
        Use this controller (to inspect or switch it during the run) instead of a new one.
    aerodynamics : dict, optional
        The plant's aerodynamic terms (``Plant(..., aerodynamics=...)``); the paper's plant when
        omitted.
    plant : Plant, optional
        Fly this plant (``simulator.faults.PlantWithFaults``, its inputs from ``dist``) instead
        of a new ``Plant(vehicle, dt, aerodynamics=aerodynamics)``; it is reset to the start.
    """
    vehicle = vehicle or load_vehicle()
    ctrl = controller or FlightController(vehicle, controller_config or load_controller(),
                                          observer=observer, dt=dt)
    plant = plant or Plant(vehicle, dt, aerodynamics=aerodynamics)
    h = hover_speed(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, start_z), omega=(h,) * 4)
    sp_fn = setpoint if callable(setpoint) else (lambda _t: setpoint)
    n = int(round(duration_s / dt))
    rows = np.empty((n, 12 + 4 + 4 + 4 + 3))
    zero = plant.zero_input
    for k in range(n):
        t = k * dt
        s = plant.state
        d = dist(t) if dist else zero
        if noise is not None:
            nz = noise.sample(t)
            pos = (s[0] + nz[0], s[1] + nz[1], s[2] + nz[2])
            vel = (s[3] + nz[3], s[4] + nz[4], s[5] + nz[5])
        else:
            pos, vel = (s[0], s[1], s[2]), (s[3], s[4], s[5])
        meas = MeasuredState(t=t, pos_m=pos, vel_m_s=vel, euler_rad=(s[6], s[7], s[8]),
                             rates_rad_s=(s[9], s[10], s[11]))
        cmd = ctrl.step(meas, sp_fn(t))
        rows[k, :16] = s
        rows[k, 16:20] = cmd
        rows[k, 20:24] = d[:4]
        rows[k, 24:27] = ctrl.dist_estimate
        plant.step(cmd, d)
    return Run(t=np.arange(n) * dt, state=rows[:, :12], omega=rows[:, 12:16],
               omega_cmd=rows[:, 16:20], dist=rows[:, 20:24], dist_est=rows[:, 24:27])
