"""Faults and payloads in the plant: a rotor's loss of effectiveness, a slower rotor, battery sag,
a payload's mass and an offset centre of mass, each from its start on the scenario clock.

Simulator only: the autopilot's model stays the paper's eqs (1) to (7), so each is a model error
or a disturbance it is not told about. A scenario's ``faults`` and ``payload``
(``dobc_sitl_shared.config.check_faults``, ``check_payload``) describe them; ``docs/disturbances.md``
("Faults and payloads") gives the equations and their sources.

How they enter the plant. A plant with faults (:class:`PlantWithFaults`) takes 12 more inputs
after the disturbances (and the wind), the *fault vector* of :class:`FaultSchedule` at the
step's scenario time: ``(e_1..e_4, k_1..k_4, m, x_c, y_c, Omega_max)``. With every fault inactive
the vector is :attr:`FaultDerivative.healthy` (``e_i = 1``, ``k_i = 1 / T_rot``, Table A1's m, no
offset, Table A1's Omega_max), and the step is exactly the plant's without faults: the C twin's
or the Python's, to the last bit. Once a fault is active the step runs in Python
(:class:`FaultDerivative`); the C twin does not transcribe the faults.

- Loss of effectiveness of rotor i (``rotor_loss``, ``loss`` = 1 - eta_i): its thrust is
  ``eta_i K_F Omega_i^2`` (the multiplicative actuator fault of the fault-tolerant control
  literature, e.g. Zhang and Jiang, Annual Reviews in Control 32, 2008; Ducard, Fault-tolerant
  Flight Control and Guidance Systems, Springer 2009, ch. 2). A damaged propeller at Omega_i acts
  as a healthy one at ``e_i Omega_i``, ``e_i = sqrt(eta_i)``: the plant's derivative is given that
  speed for the rotor's forces and moments, so its thrust, its drag torque (``kappa`` times the
  thrust, eq. 5) and, with aerodynamics, its rotor drag and ground effect scale together. The
  rotor's own speed (eq. 7's state, the gyroscopic term J Omega_S of eq. 2) stays Omega_i.
- A slower rotor (``slow_rotor``): eq. (7) with its own time constant, ``dOmega_i/dt =
  (Omega_d,i - Omega_i) / T_i``.
- A payload (``simulator/payload.py``): eq. (1) with the mass m(t), both in the inertial term
  and the weight: from the derivative's accelerations a computed with Table A1's m_0,
  ``a_xy = a_xy m_0 / m`` and ``a_z = a_z m_0 / m - (m - m_0) g / m`` (the same forces over the
  new mass, the new weight).
- An offset centre of mass (x_c, y_c): the rotors push at r_i - r_c from the centre of mass, so
  eq. (2) gains ``-r_c x (0, 0, U_z) = (-y_c U_z, x_c U_z, 0)``, U_z = sum e_i^2 K_F Omega_i^2
  (eq. 5's thrust; the aerodynamic forces' moments about the shifted centre are left out). At
  hover U_z = m g: a constant torque m g r_c, a matched disturbance (the attitude observers
  should estimate it). Gravity acts at the centre of mass and adds no moment.
- Battery sag (``battery_sag``): a LiPo's voltage falls as it discharges, and a DC motor's top
  speed is proportional to its voltage (its speed constant K_v), so Omega_max falls with the
  energy drawn E: ``Omega_max(E) = Omega_max (1 - (1 - r) min(E / C, 1))``, r the
  ``empty_speed_ratio`` (the linear discharge curve is the simplest reading of Tremblay and
  Dessaint's battery model, World Electric Vehicle Journal 3, 2009, between its exponential and
  its end zones). E counts the rotors' electrical power from ``start_s``: the drag torque times
  the speed, ``P = sum kappa e_i^2 K_F Omega_i^3 / efficiency`` (eq. 5's yaw torque per rotor),
  each step's power at its start held over the step (as the inputs are held).
"""
from __future__ import annotations

import math

from dobc_sitl_shared.config import ConfigError, VehicleParams

from .payload import Payload
from .plant import Plant, _along, _rk4_sum

__all__ = ["FAULT_INPUTS", "Battery", "FaultDerivative", "FaultInputs", "FaultSchedule",
           "PlantWithFaults"]

FAULT_INPUTS = 12
"""The fault vector's length: e_1..e_4, k_1..k_4, m, x_c, y_c, Omega_max."""


def healthy_vector(vehicle: VehicleParams) -> tuple:
    """The fault vector with no fault active (see the module)."""
    k = 1.0 / vehicle.t_rot
    return (1.0, 1.0, 1.0, 1.0, k, k, k, k, vehicle.m, 0.0, 0.0, vehicle.omega_max)


class FaultDerivative:
    """d(state)/dt of a plant's derivative (``dynamics.Derivative`` or
    ``aerodynamics.AeroDerivative``) with the fault vector applied (see the module).

    Parameters
    ----------
    base : callable
        The plant's derivative, ``(s, cmd, inputs) -> 16 derivatives``.
    vehicle : VehicleParams
        The simulated vehicle (Table A1, with any model error).
    n_inputs : int
        How many of the inputs are the base's (4, or 7 with aerodynamics); the fault vector
        follows them.

    Attributes
    ----------
    healthy : tuple of 12 floats
        The fault vector with no fault: for it the base derivative is called unchanged.
    """

    def __init__(self, base, vehicle: VehicleParams, n_inputs: int):
        self.base = base
        self.n = n_inputs
        self.healthy = healthy_vector(vehicle)
        self._c = (vehicle.m, vehicle.g, vehicle.k_f, vehicle.ix, vehicle.iy, vehicle.j)

    def __call__(self, s, cmd, inputs):
        n = self.n
        fault = inputs[n:]
        if fault == self.healthy:
            return self.base(s, cmd, inputs[:n])
        e1, e2, e3, e4, k1, k2, k3, k4, mass, xc, yc, _ = fault
        w1, w2, w3, w4 = s[12], s[13], s[14], s[15]
        v1, v2, v3, v4 = e1 * w1, e2 * w2, e3 * w3, e4 * w4     # the aerodynamic speeds
        d = list(self.base((*s[:12], v1, v2, v3, v4), cmd, inputs[:n]))
        m0, g, kf, ix, iy, j = self._c
        if mass != m0:      # eq. (1) with the mass m(t)
            ratio = m0 / mass
            d[3] *= ratio
            d[4] *= ratio
            d[5] = d[5] * ratio - (mass - m0) * g / mass
        # Eq. (2): the thrust's moment about the offset centre of mass, and the gyroscopic term
        # J Omega_S of the rotors' own speeds (the base saw the aerodynamic ones).
        uz = kf * (v1 * v1 + v2 * v2 + v3 * v3 + v4 * v4)
        spin = (w2 + w4 - w1 - w3) - (v2 + v4 - v1 - v3)
        d[9] += (-yc * uz - j * s[10] * spin) / ix
        d[10] += (xc * uz + j * s[9] * spin) / iy
        c1, c2, c3, c4 = cmd       # eq. (7) with each rotor's time constant
        d[12], d[13], d[14], d[15] = (c1 - w1) * k1, (c2 - w2) * k2, (c3 - w3) * k3, (c4 - w4) * k4
        return tuple(d)


class Battery:
    """The rotors' top speed as the battery discharges (``battery_sag``; see the module).

    Parameters
    ----------
    fault : dict
        A checked ``battery_sag`` item: ``capacity_j``, ``empty_speed_ratio``, ``efficiency``,
        ``drawn_j`` (already drawn at ``start_s``), ``start_s``.
    vehicle : VehicleParams

    Attributes
    ----------
    drawn_j : float
        The energy drawn so far, J.
    """

    def __init__(self, fault: dict, vehicle: VehicleParams):
        self.capacity_j = fault["capacity_j"]
        self.empty_ratio = fault["empty_speed_ratio"]
        self.start_s = fault["start_s"]
        self.drawn_j = fault["drawn_j"]
        self.omega_max = vehicle.omega_max
        self._k = vehicle.kappa * vehicle.k_f / fault["efficiency"]
        self._last = None         # (t, power) of the last step seen

    def power_w(self, effective, omega) -> float:
        """The electrical power the rotors draw, W: ``sum kappa e_i^2 K_F |Omega_i|^3 / eff``."""
        return self._k * sum(e * e * w * w * abs(w) for e, w in zip(effective, omega))

    def top_speed(self, t: float, effective, omega) -> float:
        """Omega_max at scenario time ``t`` (rad/s), the rotors at ``omega`` (rad/s) with
        effectiveness ``effective`` (the e_i): each new ``t`` adds the last step's energy."""
        if t < self.start_s:
            return self.omega_max
        if self._last is None or t > self._last[0]:
            if self._last is not None:
                self.drawn_j += self._last[1] * (t - self._last[0])
            self._last = (t, self.power_w(effective, omega))
        if self.drawn_j == 0.0:
            return self.omega_max
        return self.omega_max * (1.0 - (1.0 - self.empty_ratio)
                                 * min(self.drawn_j / self.capacity_j, 1.0))


class FaultSchedule:
    """Callable ``t -> fault vector`` (12 floats, see the module) at scenario time ``t``.

    Parameters
    ----------
    faults, payload : sequence of dict
        A scenario's checked ``faults`` and ``payload``.
    vehicle : VehicleParams
        The simulated vehicle.
    rotor_speeds : callable, optional
        ``() -> the rotors' speeds now`` (``lambda: plant.omega``): needed with a battery, whose
        energy counts their power.
    path : str
        The scenario file, for errors.

    Raises
    ------
    ConfigError
        A centre-of-mass offset outside the rotors' square (``|x_c|, |y_c| < l / sqrt(2)``: the
        rotors could not then balance the thrust's moment at all), or a battery without
        ``rotor_speeds``.
    """

    def __init__(self, faults, payload, vehicle: VehicleParams, rotor_speeds=None,
                 path: str = "<scenario>"):
        self.healthy = healthy_vector(vehicle)
        self.payload = Payload(payload, vehicle.m)
        arm = vehicle.l / math.sqrt(2.0)
        for i, item in enumerate(payload):
            if item["kind"] == "com_offset" and max(map(abs, item["offset_m"])) >= arm:
                raise ConfigError(path, f"payload[{i}].offset_m", f"must lie inside the rotors' "
                                  f"square (|x|, |y| below l / sqrt(2) = {arm:.4g} m), got "
                                  f"{list(item['offset_m'])}")
        self._loss = [(f["rotor"] - 1, f["start_s"], math.sqrt(1.0 - f["loss"]))
                      for f in faults if f["kind"] == "rotor_loss"]
        self._slow = [(f["rotor"] - 1, f["start_s"], 1.0 / f["time_constant_s"])
                      for f in faults if f["kind"] == "slow_rotor"]
        battery = [f for f in faults if f["kind"] == "battery_sag"]
        self.battery = Battery(battery[0], vehicle) if battery else None
        if self.battery is not None and rotor_speeds is None:
            raise ConfigError(path, "faults", "battery_sag needs the plant's rotor speeds")
        self.rotor_speeds = rotor_speeds

    def __call__(self, t: float) -> tuple:
        e = [1.0, 1.0, 1.0, 1.0]
        k = list(self.healthy[4:8])
        for rotor, start, ratio in self._loss:
            if t >= start:
                e[rotor] = ratio
        for rotor, start, rate in self._slow:
            if t >= start:
                k[rotor] = rate
        top = (self.healthy[11] if self.battery is None
               else self.battery.top_speed(t, e, self.rotor_speeds()))
        return (*e, *k, self.payload.mass(t), *self.payload.offset(t), top)

    def describe(self) -> str:
        """One phrase for the simulator's start-up line."""
        parts = [f"rotor {r + 1} loses {1.0 - e * e:.3g} of its thrust from {t:g} s"
                 for r, t, e in self._loss]
        parts += [f"rotor {r + 1}'s time constant {1.0 / k:.3g} s from {t:g} s"
                  for r, t, k in self._slow]
        if self.battery is not None:
            b = self.battery
            parts.append(f"battery sag from {b.start_s:g} s ({b.capacity_j:g} J, top speed "
                         f"x{b.empty_ratio:g} empty)")
        for start, end, mass in self.payload._masses:
            parts.append(f"{mass * 1000:g} g carried from {start:g} s"
                         + (f" to {end:g} s" if end is not None else ""))
        for start, (x, y) in self.payload._offsets:
            parts.append(f"centre of mass ({x * 1000:g}, {y * 1000:g}) mm off from {start:g} s")
        return "faults and payload: " + ", ".join(parts)


class FaultInputs:
    """Callable ``t -> the plant's inputs, then the fault vector``: the inputs of a
    :class:`PlantWithFaults`.

    Parameters
    ----------
    inputs : callable
        ``t -> (d_phi, d_theta, d_psi, d_z)`` or, with aerodynamics, those and the wind
        (``simulator.wind.DisturbanceAndWind``).
    schedule : FaultSchedule
    """

    def __init__(self, inputs, schedule: FaultSchedule):
        self.inputs = inputs
        self.schedule = schedule

    def __call__(self, t: float) -> tuple:
        return tuple(self.inputs(t)) + self.schedule(t)

    @property
    def wind(self):
        """The wind of the inputs, if any (for the start-up line)."""
        return getattr(self.inputs, "wind", None)


class PlantWithFaults(Plant):
    """A :class:`~simulator.plant.Plant` whose inputs end with the fault vector (see the module).

    Its steps with the healthy vector are :class:`Plant`'s (the C twin's where it is used); a
    step with any fault active runs RK4 in Python over :class:`FaultDerivative`, the command
    clamped to ``[Omega_min, Omega_max(t)]`` (battery sag lowers the top). ``_f`` (the derivative
    the imu rung's accelerometer reads) takes the whole inputs.

    Parameters
    ----------
    As :class:`~simulator.plant.Plant`.
    """

    def __init__(self, vehicle: VehicleParams, dt: float = 0.001, compiled: bool | None = None,
                 aerodynamics: dict | None = None):
        super().__init__(vehicle, dt, compiled, aerodynamics)
        self._n = len(self.zero_input)
        self._faulted = FaultDerivative(self._f, vehicle, self._n)
        self.healthy = self._faulted.healthy
        self.zero_input = self.zero_input + self.healthy
        self._f = self._faulted.__call__

    def prepare(self, dist) -> None:
        if dist[self._n:] == self.healthy:
            super().prepare(dist)
        else:
            self._prepared = None

    def step(self, omega_cmd, dist=None) -> None:
        """Advance one step; ``dist`` is the whole inputs (:class:`FaultInputs`), by default
        :attr:`zero_input`."""
        if dist is None:
            dist = self.zero_input
        n = self._n
        if dist[n:] == self.healthy:
            super().step(omega_cmd, dist[:n] if self.compiled else dist)
            return
        lo, hi = self.airframe.omega_min, dist[-1]
        cmd = tuple(lo if c < lo else hi if c > hi else c for c in omega_cmd)
        f, h = self._f, self.dt
        hh = 0.5 * h
        s = self.state
        self._prepared = None
        k1 = f(s, cmd, dist)
        k2 = f(_along(s, hh, k1), cmd, dist)
        k3 = f(_along(s, hh, k2), cmd, dist)
        k4 = f(_along(s, h, k3), cmd, dist)
        s = _rk4_sum(s, h / 6.0, k1, k2, k3, k4)
        if s[2] < 0.0:
            self._ground_contact(s)
        self.state = s
        self.t += h
