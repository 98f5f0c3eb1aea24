"""Translational disturbance observer: the CDOBC of section 2.2.1 on the position loop (issue 23).

Beyond the paper. Its observers see only the matched torques of eq. (2); the forces ``d_x``,
``d_y`` of eq. (1) (the "mismatched" disturbances: wind through rotor drag, a thrust-model error)
reach the vehicle where the position loop of eqs (24) to (26), which has no integral action,
turns them into a steady position error ``d / (m K_p K_v)``. This observer applies the paper's
CDOBC structure (eqs 9 to 11) to each horizontal axis of eq. (1), whose nominal plant is the
double integrator ``1 / (m s^2)`` from the horizontal thrust force

    F_x = (c_psi s_theta c_phi + s_psi s_phi) U_z,    F_y = (s_psi s_theta c_phi - c_psi s_phi) U_z

(eq. 1's first two rows, ``U_z = K_F sum Omega_i^2`` of eq. 5 from the autopilot's rotor model,
the angles measured). Exactly as CDOBC does for a torque (``observers/cdobc.py``), with ``I``
replaced by ``m`` and the torque by ``F``:

    d_hat = Q(s) (m s^2 p - F),    Q(s) = (K_d s + K_p) / (m s^2 + K_d s + K_p)       (10, 11)

realised on the measured velocity so every filter is proper:
``d_hat = [m s Q(s)] v - Q(s) F``. ``d_hat`` (N, ENU) estimates ``d_x``, ``d_y`` of eq. (1);
the position loop subtracts ``d_hat / m`` from its acceleration command ``x_p dot`` of eq. (25)
before eq. (24) turns it into phi_d, theta_d (``autopilot/control/position.py``).

Design (``configs/controllers/observers.yaml``, ``docs/design.md``): Q's poles placed at
``m s^2 + K_d s + K_p = m (s^2 + 2 zeta wn s + wn^2)``, i.e. ``K_p = m wn^2``,
``K_d = 2 zeta m wn``, continuous, then discretised at the control rate as the attitude
observers are (``autopilot/discrete_lti.py``). Both inputs are samples of continuous signals (the
velocity, and the thrust force of the measured attitude and modelled rotor speeds at the step's
instant), so both get a first-order hold; ``F`` at step k is known before the step's command
(the rotor model's speeds at t_k), so the output may use it.

The vertical axis is left out: ``d_z`` is matched (it enters where U_z does) and the paper's
altitude channel of every observer is zero; the altitude law of eq. (20) is unchanged.
"""
from __future__ import annotations

from math import cos, sin

from ..discrete_lti import discretise, miso_from_tf
from ..parameters import ParamError, ParamSpec, spec_from_config

__all__ = ["ForceObserver", "param_specs", "PARAMS", "horizontal_thrust"]

PARAMS = ("FOBS_ENABLE", "FOBS_KP", "FOBS_KD")
HOLDS = ("foh", "foh")          # inputs (v, F): both sampled continuous signals
ZERO2 = (0.0, 0.0)


def param_specs(section: dict) -> list[ParamSpec]:
    """``FOBS_ENABLE``, ``FOBS_KP``, ``FOBS_KD`` from ``observers.yaml``'s ``force_observer``."""
    path = section.get("__file__", "<controller config>")
    where = "observers.force_observer"
    return [
        spec_from_config(section, "enable", path, where, name="FOBS_ENABLE", min=0, max=1,
                         type="int", source="design (issue 23)",
                         description="translational force observer: 0 off (the paper), 1 on"),
        spec_from_config(section, "kp", path, where, name="FOBS_KP", min=1e-5, max=100.0,
                         source="design (issue 23)",
                         description="force observer Q(s) design: PD proportional gain, N/m"),
        spec_from_config(section, "kd", path, where, name="FOBS_KD", min=1e-6, max=10.0,
                         source="design (issue 23)",
                         description="force observer Q(s) design: PD derivative gain, N s/m"),
    ]


def design(kp: float, kd: float, m: float):
    """Continuous ``(A, B, C, D)`` of one axis, inputs ``(v, F)``: ``m s Q v - Q F`` (eq. 10)."""
    return miso_from_tf([[m * kd, m * kp, 0.0], [-kd, -kp]], [m, kd, kp])


def horizontal_thrust(phi: float, theta: float, psi: float, u_z: float) -> tuple[float, float]:
    """The first two rows of eq. (1) without ``d``: the thrust's East and North force, N."""
    sphi, cphi, spsi, cpsi = sin(phi), cos(phi), sin(psi), cos(psi)
    sth_cphi = sin(theta) * cphi
    return ((cpsi * sth_cphi + spsi * sphi) * u_z, (spsi * sth_cphi - cpsi * sphi) * u_z)


class ForceObserver:
    """``d_hat_x``, ``d_hat_y`` (N, ENU) of eq. (1) by the CDOBC of eqs (10), (11) per axis.

    Parameters
    ----------
    m : float
        Mass of the nominal model, kg (Table A1).
    params : ParameterTable
        Holds ``FOBS_KP`` and ``FOBS_KD``.
    dt : float
        Control period, s.

    Raises
    ------
    ParamError
        If the gains make the discretised observer unstable.

    Attributes
    ----------
    estimate : tuple of 2 floats
        The last ``d_hat`` (East, North), N.
    """

    def __init__(self, m: float, params, dt: float):
        self.m = m
        self.dt = dt
        kp, kd = params.get("FOBS_KP"), params.get("FOBS_KD")
        systems = []
        for axis in ("x", "y"):
            system = discretise(*design(kp, kd, m), dt, HOLDS)
            if not system.spectral_radius < 1.0:
                raise ParamError(f"force observer: these gains make the {axis} observer unstable "
                                 f"(discrete spectral radius {system.spectral_radius:.4f})")
            systems.append(system)
        self._systems = tuple(systems)
        self.reset()

    def reset(self) -> None:
        """Forget the state; the next :meth:`update` starts from a zero estimate."""
        self.continue_from(ZERO2)

    def continue_from(self, estimate) -> None:
        """Forget the state; the next :meth:`update` starts (:meth:`start_from`) from
        ``estimate`` (N): how new gains take over in flight."""
        self._prev = None
        self._start = tuple(estimate)
        self.estimate = self._start

    def start_from(self, vel, force, estimate=ZERO2) -> None:
        """Put each axis in the steady state for the current velocity and thrust force held, then
        nudge it so its estimate is ``estimate`` now (a zero estimate at start-up)."""
        for system, v, f, d in zip(self._systems, vel, force, estimate):
            system.settle((v, f), target=d)
        self._prev = (vel[0], vel[1], force[0], force[1])
        self.estimate = tuple(estimate)

    def update(self, vel, force) -> tuple[float, float]:
        """Advance over the last step and return ``d_hat`` (N) for East and North.

        Parameters
        ----------
        vel : sequence of floats
            Measured velocity (m/s, ENU) at this step; x and y are used.
        force : sequence of 2 floats
            The thrust's horizontal force at this step (:func:`horizontal_thrust`), N.
        """
        prev = self._prev
        sx, sy = self._systems
        if prev is None:
            self.start_from(vel, force, self._start)
            return self.estimate
        vx0, vy0, fx0, fy0 = prev
        x = sx.x = sx.next_state(sx.x, vx0, fx0)
        y = sy.x = sy.next_state(sy.x, vy0, fy0)
        vx, vy = vel[0], vel[1]
        fx, fy = force
        self._prev = (vx, vy, fx, fy)
        est = self.estimate = (sx.outputs(x, vx, fx)[0], sy.outputs(y, vy, fy)[0])
        return est
