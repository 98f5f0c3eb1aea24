"""The interface every controller but backstepping implements (``docs/baselines.md``).

The flight controller (``autopilot/flight_controller.py``) runs the paper's stack (position loop,
command filter, backstepping) in line, as it always has; any other controller is one
:class:`Controller` subclass in ``autopilot/control/<name>.py`` whose ``name`` is in
``dobc_sitl_shared/controllers.py``. Per 1 ms step it is given the measured state, the setpoint,
the Euler rates of eq. (3) and the rotor model (its ``Omega_S``, its applied torque), and
answers with a collective thrust (N) and three body torques (N m). The flight controller then
does for it what it does for backstepping: the selected observer's ``d_hat`` is subtracted from the torques
(``U_corr = U - d_hat``, section 2.2), and eq. (6) with Table A1's limits gives the rotor speeds.
A controller with its own mixer (the firmware's PID) converts its mixer's outputs to thrust and
torques first (``Allocator.wrench``), so that the observer has a torque command to correct and
eq. (6), the exact inverse, gives back the mixer's rotor speeds when nothing saturates.

For the observers a controller also reports the attitude it tracks as ZYX Euler angles with
their rates and accelerations (the signals ``e``, ``e_dot`` and ``rd_ddot`` of
``autopilot/observers/base.py``).
"""
from __future__ import annotations

from typing import ClassVar

from dobc_sitl_shared.config import ConfigError, VehicleParams

__all__ = ["Controller", "StepOutput", "gain"]

StepOutput = tuple
"""``(u_z, torques, target, rd, rdd)``: thrust (N), (U_phi, U_theta, U_psi) (N m), the tracked
(phi_d, theta_d, psi_d) (rad), their rates (rad/s) and accelerations (rad/s^2)."""


def gain(section: dict, key: str, what: str, count: int | None = None, positive: bool = True):
    """A number (or a list of ``count`` numbers) ``section[key]`` of a controller's YAML.

    Raises
    ------
    ConfigError
        Naming the file and the key, if the value is missing, not a (finite, positive) number or
        not a list of ``count`` of them.
    """
    path = section.get("__file__", f"configs/controllers/{what}.yaml")
    if key not in section:
        raise ConfigError(path, key, "missing key")
    value = section[key]
    values = value if count is not None else [value]
    if count is not None and (not isinstance(value, list) or len(value) != count):
        raise ConfigError(path, key, f"must be a list of {count} numbers, got {value!r}")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v or abs(v) == float("inf"):
            raise ConfigError(path, key, f"must be a finite number, got {v!r}")
        if positive and v < 0:
            raise ConfigError(path, key, f"must be 0 or more, got {v!r}")
    return [float(v) for v in values] if count is not None else float(value)


class Controller:
    """One controller: measured state and setpoint in, thrust and torques out.

    Parameters
    ----------
    vehicle : VehicleParams
        Table A1: the controller's model of its vehicle.
    config : dict
        Its section of the controller configuration (``configs/controllers/<name>.yaml``,
        with ``__file__``).
    dt : float
        Control period, s (the flight controller's, 1 ms).
    """

    name: ClassVar[str] = ""
    torque_command: ClassVar[bool] = True
    """Whether the controller's output includes a torque command the observers can correct;
    the flight controller refuses an observer on a controller without one."""
    observer_refusal: ClassVar[str] = ""
    """Why no observer may correct this controller's torques, if one may not (the flight
    controller then refuses every observer but ``none`` with this reason)."""

    def __init__(self, vehicle: VehicleParams, config: dict, dt: float):
        self.airframe = vehicle
        self.dt = dt

    def reset(self) -> None:
        """Forget every state (integrators, held outer-loop outputs): on arming."""

    def step(self, state, sp, y_dot, rotors) -> StepOutput:
        """One control step (see :data:`StepOutput`).

        Parameters
        ----------
        state : MeasuredState
        sp : Setpoint
        y_dot : tuple of 3 floats
            Euler rates of eq. (3), rad/s.
        rotors : RotorModel
            The autopilot's rotor model (``control/rotor_model.py``): ``omega_s`` (Omega_S of
            eq. 2, rad/s), ``torque`` (the mean torque applied over the last step, N m).
        """
        raise NotImplementedError
