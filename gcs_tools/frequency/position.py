"""The position loop about hover, linearised from the code that flies: its margins with and without
the force observer (issue 23), ``gcs analyze predict --position``.

As ``linearise.py`` does for the attitude loop, nothing here restates a control law: one step of
the real ``FlightController`` in position mode (eqs 24 to 26 with the command filter, backstepping
eqs 20 to 23, the attitude observer chosen, the force observer when ``FOBS_ENABLE`` is 1, the
allocation and rotor model) and one step of the real ``Plant`` (eqs 1 to 7) are composed as the
SITL composes them, and the composed step is differentiated about hover at (0, 0, 1) m.

Where the loop is broken. The injection ``w_x`` (``w_y``) is a horizontal acceleration added to
the plant's translational dynamics (eq. 1's ``d_x / m``), held over the step: the point where
the thrust's horizontal component acts on the double integrator. The returned signal ``u_x`` is
that component, ``F_x / m`` of eq. (1) at the step's instant, from the plant's attitude and rotor
speeds. So the loop contains everything from the position and velocity the autopilot measures to
the force the tilted thrust applies: the position law, the command filter, the attitude loop with
its observer, the rotors' lag. The force observer reads the thrust force from the measured
attitude and its rotor model, not the injection, so it is part of that loop: its gain margin is
how far the real thrust-to-force gain (a mass or thrust-coefficient error) may depart from the
nominal model's. (Broken instead at the acceleration command, the observer would drop out of the
nominal loop altogether: it sees the acceleration that command produces, and estimates zero.)

The injection is exact, not linearised: the plant's x, y, v_x, v_y do not feed back into the rest
of its state, and RK4 integrates a constant added acceleration exactly (``w dt^2 / 2``,
``w dt``). ``u`` is sampled at the step while ``w`` is held over it: half a sample apart, 0.1 deg
of phase at 0.5 Hz, the loop's crossover.
"""
from __future__ import annotations

import math

import numpy as np

from autopilot.core_types import MeasuredState, Setpoint
from autopilot.flight_controller import FlightController
from autopilot.observers.force_observer import horizontal_thrust
from dobc_sitl_shared.config import load_controller, load_vehicle
from dobc_sitl_shared.observers import OBSERVERS
from simulator.plant import Plant

from .linearise import PLANT_STATES, ControllerState, hover_speed
from .lti import DiscreteSystem, loop_from_injection, margins

__all__ = ["PositionLoop", "INPUTS", "OUTPUTS", "AXES", "position_margins", "position_table",
           "closed_loop"]

INPUTS = ("w_x", "w_y")
"""Horizontal accelerations injected at the plant (East, North), m/s^2."""
OUTPUTS = ("x", "y", "vx", "vy", "u_x", "u_y", "dhat_x", "dhat_y")
"""Position (m), velocity (m/s), the thrust's horizontal force over m (m/s^2), the force
observer's estimate (N; zero while it is off)."""
AXES = {"x": ("w_x", "u_x", "x", "dhat_x"), "y": ("w_y", "u_y", "y", "dhat_y")}
NYQUIST_HZ = 500.0
_W_STEP = 1e-6          # m/s^2: the injection's central-difference step
ZERO_OFFSET = 1e-4
"""A steady offset below this (m per m/s^2, -80 dB, 1/3000 of the loop's 1 / (K_p K_v) without
the force observer) is reported as the zero it is: with the observer's integral action the
linearisation leaves 3e-6 (OEBDOBC) or less, rounding."""


class PositionLoop:
    """The SITL's closed loop in position mode about hover, real controller and plant.

    Parameters
    ----------
    observer : str
        Attitude observer (registry name).
    force_observer : bool
        ``FOBS_ENABLE``.
    vehicle, controller_config : optional
        Defaults: the shipped vehicle and the paper's gains.
    altitude_m, dt : float
    """

    def __init__(self, observer: str, force_observer: bool, vehicle=None, controller_config=None,
                 altitude_m: float = 1.0, dt: float = 0.001):
        self.vehicle = vehicle = vehicle or load_vehicle()
        self.dt = dt
        fc = self.fc = FlightController(vehicle, controller_config or load_controller(),
                                        observer=observer, dt=dt)
        fc.params.set("FOBS_ENABLE", int(force_observer))
        w = hover_speed(vehicle)
        fc.reset((w, w, w, w))
        self._sp = Setpoint(mode="position", pos_m=(0.0, 0.0, altitude_m))
        s0 = np.zeros(16)
        s0[2] = altitude_m
        s0[12:16] = w
        self.plant = Plant(vehicle, dt)
        fc.step(self._measure(s0), self._sp)
        fc.finish_step()
        self.base = ControllerState(fc)
        self.names = PLANT_STATES + self.base.names + self._extra_names()
        self.x0 = np.concatenate([s0, self._read()])

    # ------------------------------------------------------------------ the controller's state
    def _extra_names(self) -> tuple:
        names = [f"cf_{a}_{i}" for a in ("phi", "theta") for i in ("r", "r_dot")]
        if self.fc._fobs is not None:
            names += [f"fobs_{a}_{i}" for a in ("x", "y") for i in ("x0", "x1", "v", "f")]
        return tuple(names)

    def _read(self) -> np.ndarray:
        """Rotor model and attitude observer (``ControllerState``), the command filters after
        their owed transition, the force observer's state and the inputs it holds."""
        fc = self.fc
        values = list(self.base.read())
        for cf in fc._filters:
            values.extend(cf.state)         # takes the owed transition: (r, r_dot) for the next
        fobs = fc._fobs
        if fobs is not None:
            vx, vy, fx, fy = fobs._prev
            for system, v, f in zip(fobs._systems, (vx, vy), (fx, fy)):
                values.extend([*system.x, v, f])
        return np.array(values, float)

    def _load(self, c) -> None:
        fc = self.fc
        n = len(self.base.names)
        self.base.load(c[:n])
        c = [float(v) for v in c[n:]]
        for cf, k in zip(fc._filters, (0, 2)):
            cf.hold(c[k], c[k + 1])
        fobs = fc._fobs
        if fobs is not None:
            (x0, x1, vx, fx), (y0, y1, vy, fy) = c[4:8], c[8:12]
            fobs._systems[0].x, fobs._systems[1].x = (x0, x1), (y0, y1)
            fobs._prev = (vx, vy, fx, fy)

    # ------------------------------------------------------------------ one step
    @staticmethod
    def _measure(s) -> MeasuredState:
        return MeasuredState(0.0, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]), tuple(s[9:12]))

    def _thrust_acc(self, s) -> tuple[float, float]:
        v = self.vehicle
        u_z = v.k_f * float(np.sum(np.asarray(s[12:16]) ** 2))
        fx, fy = horizontal_thrust(s[6], s[7], s[8], u_z)
        return fx / v.m, fy / v.m

    def step(self, x, w) -> tuple[np.ndarray, np.ndarray]:
        """One step of the nonlinear closed loop: ``(x_next, outputs)`` (:data:`OUTPUTS`)."""
        s, c = np.asarray(x[:16], float), np.asarray(x[16:], float)
        fc = self.fc
        self._load(c)
        u = fc.step(self._measure(s), self._sp)
        dhat = fc.force_estimate
        fc.finish_step()
        c_next = self._read()
        plant = self.plant
        plant.state = [float(v) for v in s]
        plant.t = 0.0
        plant.step([float(v) for v in u], (0.0, 0.0, 0.0, 0.0))
        s_next = np.array(plant.state)
        dt = self.dt
        s_next[0:2] += 0.5 * dt * dt * np.asarray(w)
        s_next[3:5] += dt * np.asarray(w)
        ux, uy = self._thrust_acc(s)
        outputs = np.array([s[0], s[1], s[3], s[4], ux, uy, dhat[0], dhat[1]])
        return np.concatenate([s_next, c_next]), outputs

    def linearise(self) -> DiscreteSystem:
        """``(A, B, C, D)`` about hover by central differences of :meth:`step`.

        State steps: 1e-7 of the state's unit (m, m/s, rad, rad/s; 1e-4 rad/s for rotor speeds),
        enough for the loop's nonlinearity (tilt products) to stay below 1e-12 of the slopes.
        """
        x0, w0 = self.x0, np.zeros(len(INPUTS))
        x1, _ = self.step(x0, w0)
        assert np.all(np.abs(x1 - x0) <= 1e-9 * np.maximum(np.abs(x0), 1.0)), \
            "the hover point is not an equilibrium"
        hx = np.array([1e-4 if "omega" in name else 1e-7 for name in self.names])
        nx = len(x0)
        a, c = np.empty((nx, nx)), np.empty((len(OUTPUTS), nx))
        for j in range(nx):
            e = np.zeros(nx)
            e[j] = hx[j]
            (xp, yp), (xm, ym) = self.step(x0 + e, w0), self.step(x0 - e, w0)
            a[:, j], c[:, j] = (xp - xm) / (2 * hx[j]), (yp - ym) / (2 * hx[j])
        b, d = np.empty((nx, len(w0))), np.empty((len(OUTPUTS), len(w0)))
        for j in range(len(w0)):
            e = np.zeros(len(w0))
            e[j] = _W_STEP
            (xp, yp), (xm, ym) = self.step(x0, w0 + e), self.step(x0, w0 - e)
            b[:, j], d[:, j] = (xp - xm) / (2 * _W_STEP), (yp - ym) / (2 * _W_STEP)
        return DiscreteSystem(a, b, c, d, self.dt, INPUTS, OUTPUTS)


_CACHE: dict = {}


def closed_loop(observer: str, force_observer: bool) -> DiscreteSystem:
    """The linearised position-mode closed loop with the default configs (cached)."""
    key = (observer, bool(force_observer))
    if key not in _CACHE:
        _CACHE[key] = PositionLoop(observer, force_observer).linearise()
    return _CACHE[key]


def position_margins(observers=OBSERVERS, axes=("x", "y")) -> dict:
    """``{observer: {"off" | "on": {axis: {margins..., "d_to_pos_dc_db", "spectral_radius"}}}}``.

    ``d_to_pos_dc_db``: the steady position offset per unit horizontal acceleration disturbance
    (``20 log10`` of m / (m/s^2)), ``-inf`` when the force observer's integral action removes it
    (below :data:`ZERO_OFFSET`); ``d_to_dhat_dc``: the estimate's steady gain, N per N.
    """
    out = {}
    for obs in observers:
        out[obs] = {}
        for label, on in (("off", False), ("on", True)):
            system = closed_loop(obs, on)
            per_axis = {}
            for axis in axes:
                w, u, p, dhat = AXES[axis]
                loop, sens = loop_from_injection(system.channel(u, w))
                m = margins(loop, sens, NYQUIST_HZ).as_dict()
                dc = abs(system.channel(p, w).siso([0.0])[0])
                m["d_to_pos_dc_db"] = 20.0 * math.log10(dc) if dc > ZERO_OFFSET else -math.inf
                mass = load_vehicle().m
                m["d_to_dhat_dc"] = (float(system.channel(dhat, w).siso([0.0])[0].real) / mass
                                     if on else math.nan)
                m["spectral_radius"] = system.spectral_radius
                per_axis[axis] = m
            out[obs][label] = per_axis
    return out


def _fmt(value, digits: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "∞" if value > 0 else "-∞"
    return f"{value:.{digits}f}"


POSITION_HEADER = ("| attitude observer | force observer | axis | GM [dB] | GM down [dB] | "
                   "PM [deg] | crossover [Hz] | disk α | M_s | delay margin [ms] | "
                   "d→position DC [dB m/(m/s²)] |\n|---|---|---|---|---|---|---|---|---|---|---|")


def position_table(result: dict) -> str:
    """:func:`position_margins`'s result as a Markdown table."""
    rows = [POSITION_HEADER]
    for obs, by_switch in result.items():
        for label, per_axis in by_switch.items():
            for axis, m in per_axis.items():
                rows.append(
                    f"| {obs} | {label} | {axis} | {_fmt(m['gain_db'], 1)} | "
                    f"{_fmt(m['gain_low_db'], 1)} | {_fmt(m['phase_deg'], 1)} | "
                    f"{_fmt(m['crossover_hz'], 3)} | {_fmt(m['disk'], 3)} | {_fmt(m['ms'], 2)} | "
                    f"{_fmt(m['delay_margin_s'] * 1e3, 0)} | {_fmt(m['d_to_pos_dc_db'], 1)} |")
    return "\n".join(rows)
