"""The simulated quadrotor: eqs (1) to (7) advanced by a fixed-step RK4 at the paper's 1 ms.

What it models: a rigid X-frame quadrotor (Table A1) in a flat ENU world with a flat ground at
z = 0, driven by four commanded rotor speeds and by matched disturbance torques (and an optional
vertical force). Inputs are held constant over a step (zero-order hold, as the autopilot's answer
to step k is applied from k to k+1). The rotor command is clamped to [Omega_min, Omega_max]: that
is the motor's physical range; the thrust and torque limits of Table A1 are the controller's
business (autopilot/control/allocation.py).

Start state: resting on the ground at the origin, rotors stopped, unless ``reset`` says otherwise.
Ground contact: the vehicle cannot go below z = 0; while touching it, it stays level and still
(a simple ground model; the highest touchdown speed is kept in ``touchdown_speed_m_s`` so a crash
can be judged).
"""
from __future__ import annotations

from autopilot.config import VehicleParams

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

    Attributes
    ----------
    t : float
        Simulation time, s.
    state : list of 16 floats
        x, y, z, vx, vy, vz, phi, theta, psi, p, q, r, Omega_1..4 (see dynamics.py).
    """

    def __init__(self, vehicle: VehicleParams, dt: float = 0.001):
        self.vehicle = vehicle
        self.dt = dt
        self._f = Derivative(vehicle)
        self.reset()

    def reset(self, pos_enu=(0.0, 0.0, 0.0), yaw: float = 0.0, rates=(0.0, 0.0, 0.0),
              omega=(0.0, 0.0, 0.0, 0.0), t: float = 0.0) -> None:
        """Place the vehicle at ``pos_enu`` (m) with yaw ``yaw`` (rad), at rest unless told."""
        self.t = t
        self.state = [*map(float, pos_enu), 0.0, 0.0, 0.0, 0.0, 0.0, float(yaw),
                      *map(float, rates), *map(float, omega)]
        self.touchdown_speed_m_s = 0.0

    def __getattr__(self, name):
        try:
            return self.state[_FIELDS.index(name)]
        except ValueError:
            raise AttributeError(name) from None

    @property
    def omega(self) -> list[float]:
        """Rotor speeds, rad/s."""
        return self.state[12:16]

    def step(self, omega_cmd, dist=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Advance one step with commanded rotor speeds (rad/s) and disturbances held constant.

        Parameters
        ----------
        omega_cmd : sequence of 4 floats
            Commanded rotor speeds Omega_d of eq. (7), rad/s; clamped to the motor's range.
        dist : sequence of 4 floats
            (d_phi, d_theta, d_psi) N m and d_z N.
        """
        lo, hi = self.vehicle.omega_min, self.vehicle.omega_max
        cmd = [lo if w < lo else hi if w > hi else w for w in omega_cmd]
        f, h = self._f, self.dt
        hh = 0.5 * h
        s = self.state
        k1 = f(s, cmd, dist)
        k2 = f(_along(s, hh, k1), cmd, dist)
        k3 = f(_along(s, hh, k2), cmd, dist)
        k4 = f(_along(s, h, k3), cmd, dist)
        h6 = h / 6.0
        s = [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
        if s[2] < 0.0:
            self._ground_contact(s)
        self.state = s
        self.t += h

    def _ground_contact(self, s: list[float]) -> None:
        self.touchdown_speed_m_s = max(self.touchdown_speed_m_s, -s[5])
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
