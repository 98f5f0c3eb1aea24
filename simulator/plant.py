"""The simulated quadrotor: eqs (1) to (7) advanced by a fixed-step RK4 at the paper's 1 ms.

What it models: a rigid X-frame quadrotor (Table A1) in a flat ENU world with a flat ground at
z = 0, driven by four commanded rotor speeds and by matched disturbance torques (and an optional
vertical force); with ``aerodynamics``, also by rotor drag, the flapping moment, body drag and
ground effect (``aerodynamics.py``), the wind at the vehicle then being three more inputs.
Inputs are held constant over a step (zero-order hold, as the autopilot's answer to step k is
applied from k to k+1). The rotor command is clamped to [Omega_min, Omega_max]: that
is the motor's physical range; the thrust and torque limits of Table A1 are the controller's
business (autopilot/control/allocation.py).

Start state: resting on the ground at the origin, rotors stopped, unless ``reset`` says otherwise.
Ground contact: the vehicle cannot go below z = 0; while touching it, it stays level and still
(a simple ground model; the highest touchdown speed is kept in ``touchdown_speed_m_s`` so a crash
can be judged). The ground stops a vehicle that meets it within the step; what it took away then
(the velocity and the roll and pitch the vehicle had at the step's start) is kept in
``contact_impulse`` for the imu rung's sensors, which feel it as a real IMU feels a touchdown
(``simulator/sensor_frames.py``); the paper rung's state is unaffected.
"""
from __future__ import annotations

from dobc_sitl_shared.config import VehicleParams

from . import native
from .aerodynamics import AeroDerivative
from .dynamics import Derivative

__all__ = ["Plant"]

_FIELDS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")


class Plant:
    """Quadrotor plant with RK4 integration.

    Parameters
    ----------
    vehicle : VehicleParams
        Table A1.
    dt : float
        Integration step, s (paper: 0.001).
    compiled : bool or None
        Step with the C twin of the RK4 step (``simulator/_native.c``: the same arithmetic in the
        same order, so the same state to the bit, about ten times faster), or with the Python
        reference below. None: the C twin if it is built and transcribes today's Python
        (``simulator.native.TWIN.available()``).
    aerodynamics : dict or None
        The aerodynamic terms on (a scenario's checked ``aerodynamics``, ``{term: bool}``): the
        plant then integrates :class:`~simulator.aerodynamics.AeroDerivative` and takes the wind
        as inputs. None (the default): the paper's eqs (1) to (7), exactly as they always ran.

    Attributes
    ----------
    t : float
        Simulation time, s.
    state : list of 16 floats
        x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, Omega_1..4 (see dynamics.py).
    zero_input : tuple of floats
        A step's inputs with no disturbance (and no wind): 4 zeros, or 7 with aerodynamics.
    """

    def __init__(self, vehicle: VehicleParams, dt: float = 0.001, compiled: bool | None = None,
                 aerodynamics: dict | None = None):
        self.airframe = vehicle
        self.dt = dt
        self.compiled = native.TWIN.choose(compiled)
        self.aerodynamics = aerodynamics
        # The bound method, not the instance: CPython runs a call of a bound method inline, but
        # a call of an instance (through __call__) in a fresh interpreter frame, 4 times a step.
        if aerodynamics is None:
            derivative = Derivative(vehicle)
            self.zero_input = (0.0, 0.0, 0.0, 0.0)
        else:
            derivative = AeroDerivative(vehicle, aerodynamics)
            self.zero_input = (0.0,) * 7
        self._f = derivative.__call__
        self._k_rot = derivative.k_rot
        self._native_step = self._c_constants = None
        if self.compiled and aerodynamics is None:
            self._native_step = native.module.rk4_step
            self._c_constants = native.rk4_constants(vehicle)
        elif self.compiled:
            self._native_step = native.module.rk4_aero_step
            self._c_constants = native.rk4_constants(vehicle) + derivative.aero_constants
        self._prepared = None
        self.reset()

    def reset(self, pos_enu=(0.0, 0.0, 0.0), yaw: float = 0.0, rates=(0.0, 0.0, 0.0),
              omega=(0.0, 0.0, 0.0, 0.0), t: float = 0.0) -> None:
        """Place the vehicle at ``pos_enu`` (m) with yaw ``yaw`` (rad), at rest unless told."""
        self.t = t
        self.state = [*map(float, pos_enu), 0.0, 0.0, 0.0, 0.0, 0.0, float(yaw),
                      *map(float, rates), *map(float, omega)]
        self.touchdown_speed_m_s = 0.0
        self.contact_impulse = None
        """``(dvx, dvy, dvz, droll, dpitch)`` (ENU m/s, rad) the ground removed at the last
        touchdown: the vehicle's velocity and tilt at the start of the step that met the ground,
        negated; None when there was none since the sensors took the last (resting on the ground
        it stays None: the contact then removes only the step's own fall)."""
        self._prepared = None

    def __getattr__(self, name):
        try:
            return self.state[_FIELDS.index(name)]
        except ValueError:
            raise AttributeError(name) from None

    @property
    def omega(self) -> list[float]:
        """Rotor speeds, rad/s."""
        return self.state[12:16]

    def prepare(self, dist) -> None:
        """Compute what the next :meth:`step` with ``dist`` needs before the command is known.

        RK4's first stage is the derivative at the current state: its rigid-body part (eqs 1 to
        3) depends on the rotor speeds, not on their command, which only enters the rotor lag
        (eq. 7). The simulator calls this while the autopilot computes the command, so the
        step that follows the answer has a quarter less to do; the result is the same to the
        bit (the test checks it). The C twin needs no preparation: its whole step costs less
        than this one stage in Python.
        """
        if self.compiled:
            return
        s = self.state
        # With the command equal to the speeds, the rotor rows are zero and the rest is exact.
        self._prepared = (s, dist, self._f(s, s[12:16], dist)[:12])

    def step(self, omega_cmd, dist=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Advance one step with commanded rotor speeds (rad/s) and disturbances held constant.

        Parameters
        ----------
        omega_cmd : sequence of 4 floats
            Commanded rotor speeds Omega_d of eq. (7), rad/s; clamped to the motor's range.
        dist : sequence of 4 floats, or 7 with aerodynamics
            (d_phi, d_theta, d_psi) N m and d_z N; with aerodynamics, then the wind at the
            vehicle (w_E, w_N, w_U), m/s (``simulator.wind.DisturbanceAndWind``).
        """
        if self.compiled:
            s = self._native_step(self.state, omega_cmd, dist, self._c_constants, self.dt)
            if s[2] < 0.0:
                self._ground_contact(s)
            self.state = s
            self.t += self.dt
            return
        lo, hi = self.airframe.omega_min, self.airframe.omega_max
        c1, c2, c3, c4 = omega_cmd
        cmd = (lo if c1 < lo else hi if c1 > hi else c1, lo if c2 < lo else hi if c2 > hi else c2,
               lo if c3 < lo else hi if c3 > hi else c3, lo if c4 < lo else hi if c4 > hi else c4)
        f, h = self._f, self.dt
        hh = 0.5 * h
        s = self.state
        prepared, self._prepared = self._prepared, None
        if prepared is not None and prepared[0] is s and prepared[1] is dist:
            k = self._k_rot        # eq. (7)'s rows, as Derivative writes them
            k1 = prepared[2] + ((cmd[0] - s[12]) * k, (cmd[1] - s[13]) * k,
                                (cmd[2] - s[14]) * k, (cmd[3] - s[15]) * k)
        else:
            k1 = f(s, cmd, dist)
        k2 = f(_along(s, hh, k1), cmd, dist)
        k3 = f(_along(s, hh, k2), cmd, dist)
        k4 = f(_along(s, h, k3), cmd, dist)
        h6 = h / 6.0
        s = _rk4_sum(s, h6, k1, k2, k3, k4)
        if s[2] < 0.0:
            self._ground_contact(s)
        self.state = s
        self.t += h

    def _ground_contact(self, s: list[float]) -> None:
        self.touchdown_speed_m_s = max(self.touchdown_speed_m_s, -s[5])
        before = self.state          # every caller sets the new state after this
        if before[3] or before[4] or before[5] or before[6] or before[7]:
            self.contact_impulse = (-before[3], -before[4], -before[5], -before[6], -before[7])
        s[2] = 0.0
        s[3] = s[4] = s[5] = 0.0
        s[6] = s[7] = 0.0
        s[9] = s[10] = s[11] = 0.0


def _along(s, c: float, k) -> tuple:
    """An RK4 stage's state ``s + c k``, written out: cheaper than a loop over the 16 floats."""
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, w1, w2, w3, w4 = s
    dx, dy, dz, dvx, dvy, dvz, dphi, dtheta, dpsi, dp, dq, dr, dw1, dw2, dw3, dw4 = k
    return (x + c * dx, y + c * dy, z + c * dz, vx + c * dvx, vy + c * dvy, vz + c * dvz,
            phi + c * dphi, theta + c * dtheta, psi + c * dpsi, p + c * dp, q + c * dq, r + c * dr,
            w1 + c * dw1, w2 + c * dw2, w3 + c * dw3, w4 + c * dw4)


def _rk4_sum(s, h6: float, k1, k2, k3, k4) -> list:
    """RK4's new state ``s + h/6 (k1 + 2 (k2 + k3) + k4)``, written out like :func:`_along`."""
    return [s[0] + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            s[1] + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            s[2] + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            s[3] + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3]),
            s[4] + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4]),
            s[5] + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5]),
            s[6] + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6]),
            s[7] + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
            s[8] + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
            s[9] + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
            s[10] + h6 * (k1[10] + 2.0 * (k2[10] + k3[10]) + k4[10]),
            s[11] + h6 * (k1[11] + 2.0 * (k2[11] + k3[11]) + k4[11]),
            s[12] + h6 * (k1[12] + 2.0 * (k2[12] + k3[12]) + k4[12]),
            s[13] + h6 * (k1[13] + 2.0 * (k2[13] + k3[13]) + k4[13]),
            s[14] + h6 * (k1[14] + 2.0 * (k2[14] + k3[14]) + k4[14]),
            s[15] + h6 * (k1[15] + 2.0 * (k2[15] + k3[15]) + k4[15])]
