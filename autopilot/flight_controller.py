"""The flight controller: position loop -> backstepping -> disturbance observer -> allocation.

One :meth:`FlightController.step` per control period (1 ms) turns a measured state and a setpoint
into four rotor-speed commands. It knows nothing about sockets or clocks: the state's ``t`` is
simulation time, and the step is fixed (``dt``). Frames are the paper's: world ENU, body FLU,
ZYX Euler angles, SI units (``docs/contracts.md``).

Per step:

1. Euler rates from the measured body rates (eq. 3).
2. References. Position mode: eqs (24) to (26) give phi_d, theta_d, differentiated by a command
   filter (``control/command_filter.py``); yaw, z and their derivatives come from the setpoint
   (analytic feed-forward). Attitude mode: every reference and its derivatives come from the
   setpoint; the command filter is held on it, so switching to position mode is smooth.
3. Backstepping thrust (eq. 20) and torques (eqs 21 to 23).
4. The observer's estimate ``d_hat`` and ``U_corr = U_nominal - d_hat`` (``observers/base.py``).
5. Allocation with saturations (eq. 6, ``control/allocation.py``), then the internal rotor model
   (eq. 7) that gives the observers the torque actually applied.

What the next step needs of the rotor model, the observer and the command filters is known once
the command is: :meth:`FlightController.finish_step`, which the autopilot calls after its answer
has gone, prepares each of them (``autopilot/ahead.py``), and each step takes what was prepared or
computes it itself.

Other controllers (``CTRL_TYPE``, ``autopilot/control/registry.py``): each one's
:meth:`~autopilot.control.interface.Controller.step` replaces steps 1 to 3 (eq. 3's Euler rates
are still computed here for the observers), and steps 4 and 5 are as above: the observer's
``d_hat`` is subtracted from the controller's torques and eq. (6) allocates. The controller can
change only while disarmed (``armed``, which the commander sets, says when); backstepping, the
default, runs the in-line code below unchanged.

Switching observers in flight is bumpless: the new observer is started (``start_from``) so that
its command at the switching step equals the old one's; whatever it cannot represent (switching
to ``none`` drops the estimate) is faded out with the time constant ``DOB_BUMP_TAU``. Changing an
observer's parameter builds a new instance (re-discretising its filters) and switches to it the
same way.
"""
from __future__ import annotations

import math
from math import cos, sin, tan

from dobc_sitl_shared.config import ConfigError, VehicleParams, require

from .control import backstepping, position
from .control import registry as controllers
from .control.allocation import Allocator
from .control.backstepping import Backstepping
from .control.command_filter import CommandFilter
from .control.position import PositionController
from .control.rotor_model import RotorModel
from .core_types import MeasuredState, Setpoint
from .observers import force_observer as fobs
from .observers.base import ZERO3, AttitudeSignals, Observer
from .observers.registry import REGISTRY
from .parameters import ParamError, ParameterTable, ParamSpec, spec_from_config

__all__ = ["MeasuredState", "Setpoint", "FlightController"]   # the first two from core_types

_TWO_PI = 2.0 * math.pi
_V3 = (0.0, 0.0, 0.0)


def _wrap(angle: float) -> float:
    """Angle in [-pi, pi), rad."""
    return (angle + math.pi) % _TWO_PI - math.pi


def _controller_specs(observers: dict) -> list[ParamSpec]:
    """``DOB_OBSERVER`` and ``DOB_BUMP_TAU`` from ``observers.yaml``."""
    path = observers.get("__file__", "<controller config>")
    names = list(REGISTRY)
    default = require(observers, "default", path, str, "observers")
    if default not in REGISTRY:
        raise ConfigError(path, "default", f"unknown observer {default!r}; one of {names}")
    choice = ", ".join(f"{i} {name}" for i, name in enumerate(names))
    return [
        ParamSpec("DOB_OBSERVER", names.index(default), 0, len(names) - 1, "int",
                  f"disturbance observer: {choice}", "section 2.2"),
        spec_from_config(observers, "bumpless_tau_s", path, "observers", name="DOB_BUMP_TAU",
                         min=1e-3, max=10.0, source="design",
                         description="time constant fading out an observer switch, s"),
    ]


def _observer_section(observers: dict, name: str) -> dict:
    path = observers.get("__file__", "<controller config>")
    return dict(observers.get(name) or {}, __file__=path)


class FlightController:
    """Position loop, backstepping, disturbance observer and allocation at a fixed rate.

    Parameters
    ----------
    vehicle : VehicleParams
        Table A1.
    controller_config : dict
        ``dobc_sitl_shared.config.load_controller()``: sections ``backstepping``, ``position`` and
        ``observers`` (one file each in ``configs/controllers``, or one file with the three).
    observer : str, optional
        Registry name of the observer to start with; default ``observers.default`` of the YAML.
    controller : str, optional
        Name of the controller (``dobc_sitl_shared/controllers.py``); default ``backstepping``.
    dt : float
        Control period, s.

    Attributes
    ----------
    params : ParameterTable
        Every gain, as named, range-checked parameters.
    force_estimate : tuple of 2 floats
        Last estimate (East, North) of eq. (1)'s d_x, d_y by the force observer (``FOBS_ENABLE``,
        ``observers/force_observer.py``), N; zeros while it is off.
    dist_estimate : tuple of 3 floats
        Last ``d_hat`` (N m) for phi, theta, psi; zeros for ``none``.
    attitude_target : tuple of 3 floats
        Last (phi_d, theta_d, psi_d) the attitude law tracked, rad.
    thrust_n : float
        Last total thrust commanded after the limits, N.
    """

    def __init__(self, vehicle: VehicleParams, controller_config: dict,
                 observer: str | None = None, dt: float = 0.001, controller: str | None = None):
        self.airframe = vehicle
        self.dt = dt
        self.armed = lambda: False      # the commander's: whether CTRL_TYPE changes are refused
        self._config = controller_config
        observers = controller_config.get("observers", {})
        specs = (backstepping.param_specs(controller_config.get("backstepping", {}))
                 + position.param_specs(controller_config.get("position", {}))
                 + _controller_specs(observers))
        self._owner: dict[str, type[Observer]] = {}
        for cls in REGISTRY.values():
            own = cls.param_specs(_observer_section(observers, cls.name))
            specs += own
            for spec in own:
                self._owner[spec.name] = cls
        specs += fobs.param_specs(_observer_section(observers, "force_observer"))
        specs.append(controllers.param_spec())
        self.params = ParameterTable(specs)
        if controller is not None:
            self.params.set(controllers.CTRL_TYPE,
                            controllers.CONTROLLERS.index(controllers.check(controller)))
        self._law = controllers.build(self.controller_name, vehicle, controller_config, dt)
        if observer is not None:
            self._check_name(observer)
            self.params.set("DOB_OBSERVER", list(REGISTRY).index(observer))
        self._check_pair(self._law, self.observer_name)
        self._allocator = Allocator(vehicle)
        self._rotors = RotorModel(vehicle, self._allocator, dt)
        self._backstepping = Backstepping(vehicle, self.params)
        self._position = PositionController(self.params, vehicle.g)
        self._filters = self._command_filters()
        self._observer = self._build(self.observer_name)
        self._fobs = self._build_fobs()      # the force observer (issue 23), None while off
        self._pending: Observer | None = None
        self._sig = AttitudeSignals()
        self._bump_decay = math.exp(-dt / self.params.get("DOB_BUMP_TAU"))
        self.params.subscribe(self._on_param)
        self.reset()

    # ------------------------------------------------------------------ public interface
    @property
    def controller_name(self) -> str:
        """Name of the controller selected by ``CTRL_TYPE``."""
        return controllers.CONTROLLERS[self.params.get(controllers.CTRL_TYPE)]

    @property
    def observer_name(self) -> str:
        """Registry name of the observer selected by ``DOB_OBSERVER``."""
        return list(REGISTRY)[self.params.get("DOB_OBSERVER")]

    def reset(self, omega_rad_s=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Start afresh (on arming), with the rotors at ``omega_rad_s`` (at rest by default)."""
        if self._pending is not None:
            self._observer, self._pending = self._pending, None
        self._observer.reset()
        if self._fobs is not None:
            self._fobs.reset()
        self.force_estimate = (0.0, 0.0)
        if self._law is not None:
            self._law.reset()
        self._rotors.reset(omega_rad_s)
        self._omega = None        # the last step's command, held by the rotors until this one
        self._fade = ZERO3
        self._fresh = True
        self._psi_prev = self._psi_unwrapped = 0.0
        self.dist_estimate = ZERO3
        self.attitude_target = ZERO3
        self.thrust_n = 0.0

    def set_observer(self, name: str) -> None:
        """Switch to the observer ``name`` of the registry, bumplessly at the next step.

        Raises
        ------
        ParamError
            If ``name`` is not in the registry.
        """
        self._check_name(name)
        self.params.set("DOB_OBSERVER", list(REGISTRY).index(name))

    def finish_step(self) -> None:
        """Prepare what the next :meth:`step` needs and the command of the last one determines:
        the rotor model's step (eq. 7's mean torque), then the observer's and the command
        filters' parts (``autopilot/ahead.py``). The autopilot calls this once its answer has
        gone, so the work overlaps the simulator's; without it the next step computes the same
        numbers itself.
        """
        omega = self._omega
        if omega is None:
            return
        _, torque, _ = self._rotors.prepare(omega)
        self._observer.prepare(torque)
        cf_phi, cf_theta = self._filters
        cf_phi.prepare()
        cf_theta.prepare()

    def step(self, state: MeasuredState, sp: Setpoint) -> list[float]:
        """One control step: rotor-speed commands (rad/s) within [Omega_min, Omega_max]."""
        if self._law is not None:
            return self._step_law(state, sp)
        rotors = self._rotors
        if self._omega is not None:
            rotors.advance(self._omega)      # the last command, held over the last step
        # Both are NamedTuples: unpacking them whole is cheaper than reading their fields.
        _, pos, vel, (phi, theta, psi), (p, q, r) = state
        (mode, pos_d, vel_d, acc_d, yaw_d, yaw_rate_d, euler_d, euler_rate_d, euler_acc_d,
         thrust_d) = sp
        sphi, cphi = sin(phi), cos(phi)
        cth = cos(theta)
        # Eq. (3): Euler rates of the measured body rates.
        qr = sphi * q + cphi * r
        y_dot = (p + qr * tan(theta), cphi * q - sphi * r, qr / cth)
        cos_tilt = cphi * cth
        fresh = self._fresh
        if fresh:
            self._psi_prev = self._psi_unwrapped = psi
        # The observers integrate the angle, so they get yaw without its 2 pi jumps.
        self._psi_unwrapped += _wrap(psi - self._psi_prev)
        self._psi_prev = psi
        cf_phi, cf_theta = self._filters
        dist_acc = None if self._fobs is None else self._force_step(vel, phi, theta, psi)
        if mode == "position":
            phi_c, theta_c = self._position.attitude(pos, vel, pos_d, vel_d, acc_d, cos_tilt, psi,
                                                     dist_acc)
            if fresh:
                cf_phi.hold(phi_c, 0.0)
                cf_theta.hold(theta_c, 0.0)
            r_phi, rd_phi, rdd_phi = cf_phi.step(phi_c)
            r_theta, rd_theta, rdd_theta = cf_theta.step(theta_c)
            rd = (rd_phi, rd_theta, yaw_rate_d)
            rdd = (rdd_phi, rdd_theta, 0.0)
            target = (r_phi, r_theta, yaw_d)
        elif mode == "attitude":
            target, rd, rdd = euler_d, euler_rate_d, euler_acc_d
            cf_phi.hold(target[0], rd[0])
            cf_theta.hold(target[1], rd[1])
        else:
            raise ValueError(f"unknown setpoint mode {mode!r}")
        self._fresh = False
        bs = self._backstepping
        if thrust_d is None:
            u_z = bs.thrust(pos_d[2] - pos[2], vel[2], vel_d[2], acc_d[2], cos_tilt)
        else:
            u_z = thrust_d     # attitude setpoint with thrust (SET_ATTITUDE_TARGET)
        e = (target[0] - phi, target[1] - theta, _wrap(target[2] - psi))
        u_bs = bs.torques(e, y_dot, rd, rdd, rotors.omega_s)
        sig = self._sig
        sig.y = (phi, theta, self._psi_unwrapped)
        sig.y_dot = y_dot
        sig.u_applied = rotors.torque
        sig.e = e
        sig.e_dot = (rd[0] - y_dot[0], rd[1] - y_dot[1], rd[2] - y_dot[2])
        sig.rd_ddot = rdd
        obs = self._observer
        d_hat = obs.update(sig)
        u_nom = obs.nominal_torque(sig, u_bs)
        if self._pending is not None:
            d_hat, u_nom = self._take_over(sig, u_bs, d_hat, u_nom)
        fade_phi, fade_theta, fade_psi = self._fade
        allocator = self._allocator
        omega = allocator.speeds(u_z, u_nom[0] - d_hat[0] + fade_phi,
                                 u_nom[1] - d_hat[1] + fade_theta,
                                 u_nom[2] - d_hat[2] + fade_psi)
        decay = self._bump_decay
        self._fade = (fade_phi * decay, fade_theta * decay, fade_psi * decay)
        self._omega = omega
        self.dist_estimate = d_hat
        self.attitude_target = target
        self.thrust_n = allocator.thrust_n
        return omega

    def _step_law(self, state: MeasuredState, sp: Setpoint) -> list[float]:
        """:meth:`step` with a controller other than backstepping: its thrust and torques, the
        observer's correction, eq. (6)."""
        rotors = self._rotors
        if self._omega is not None:
            rotors.advance(self._omega)
        _, _, _, (phi, theta, psi), (p, q, r) = state
        sphi, cphi = sin(phi), cos(phi)
        qr = sphi * q + cphi * r
        y_dot = (p + qr * tan(theta), cphi * q - sphi * r, qr / cos(theta))     # eq. (3)
        if self._fresh:
            self._psi_prev = self._psi_unwrapped = psi
        self._psi_unwrapped += _wrap(psi - self._psi_prev)
        self._psi_prev = psi
        self._fresh = False
        u_z, u_c, target, rd, rdd = self._law.step(state, sp, y_dot, rotors)
        if sp.thrust_n is not None:
            u_z = sp.thrust_n
        sig = self._sig
        sig.y = (phi, theta, self._psi_unwrapped)
        sig.y_dot = y_dot
        sig.u_applied = rotors.torque
        sig.e = (target[0] - phi, target[1] - theta, _wrap(target[2] - psi))
        sig.e_dot = (rd[0] - y_dot[0], rd[1] - y_dot[1], rd[2] - y_dot[2])
        sig.rd_ddot = rdd
        obs = self._observer
        d_hat = obs.update(sig)
        u_nom = obs.nominal_torque(sig, u_c)
        if self._pending is not None:
            d_hat, u_nom = self._take_over(sig, u_c, d_hat, u_nom)
        fade = self._fade
        allocator = self._allocator
        omega = allocator.speeds(u_z, u_nom[0] - d_hat[0] + fade[0], u_nom[1] - d_hat[1] + fade[1],
                                 u_nom[2] - d_hat[2] + fade[2])
        decay = self._bump_decay
        self._fade = (fade[0] * decay, fade[1] * decay, fade[2] * decay)
        self._omega = omega
        self.dist_estimate = d_hat
        self.attitude_target = tuple(target)
        self.thrust_n = allocator.thrust_n
        return omega

    def _set_controller(self, name: str) -> None:
        """CTRL_TYPE changed: the new controller, unless armed or unfit for the observer."""
        if name == self._flying_controller:     # (also the table restoring a refused value)
            return
        if self.armed():
            raise ParamError(f"{controllers.CTRL_TYPE}: the controller cannot change while armed "
                             f"({self._flying_controller} in use); land and disarm first")
        try:
            law = controllers.build(name, self.airframe, self._config, self.dt)
        except ConfigError as exc:
            raise ParamError(f"{controllers.CTRL_TYPE}: {exc}") from None
        self._check_pair(law, self.observer_name)
        if law is not None and self._fobs is not None:
            raise ParamError(f"{controllers.CTRL_TYPE}: the force observer (FOBS_ENABLE 1) "
                             "compensates the paper's position loop only; set FOBS_ENABLE 0 first")
        self._law = law
        self._fresh = True

    @property
    def _flying_controller(self) -> str:
        return "backstepping" if self._law is None else self._law.name

    @staticmethod
    def _check_pair(law, observer: str) -> None:
        """An observer needs a torque command to correct."""
        if law is None or observer == "none":
            return
        if not law.torque_command:
            raise ParamError(f"the {law.name} controller has no torque command for the "
                             f"{observer} observer to correct; set DOB_OBSERVER 0 (none)")
        if law.observer_refusal:
            raise ParamError(f"the {law.name} controller takes no observer ({observer}): "
                             f"{law.observer_refusal}; set DOB_OBSERVER 0 (none)")

    # ------------------------------------------------------------------ internals
    @staticmethod
    def _check_name(name: str) -> None:
        if name not in REGISTRY:
            raise ParamError(f"unknown observer {name!r}; one of {', '.join(REGISTRY)}")

    def _build(self, name: str) -> Observer:
        return REGISTRY[name](self.airframe, self.params, self.dt)

    def _build_fobs(self):
        if not self.params.get("FOBS_ENABLE"):
            return None
        return fobs.ForceObserver(self.airframe.m, self.params, self.dt)

    def _force_step(self, vel, phi, theta, psi) -> tuple[float, float]:
        """The force observer's update (eq. 1's horizontal thrust of the rotor model's speeds at
        this step), its estimate kept in ``force_estimate`` (N); returns it over m, m/s^2."""
        w1, w2, w3, w4 = self._rotors.omega
        u_z = self.airframe.k_f * (w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)      # eq. (5)
        d_x, d_y = self.force_estimate = self._fobs.update(
            vel, fobs.horizontal_thrust(phi, theta, psi, u_z))
        m = self.airframe.m
        return d_x / m, d_y / m

    def _command_filters(self) -> tuple[CommandFilter, CommandFilter]:
        wn, zeta = self.params.get("POS_CF_WN"), self.params.get("POS_CF_ZETA")
        return CommandFilter(wn, zeta, self.dt), CommandFilter(wn, zeta, self.dt)

    def _take_over(self, sig, u_bs, d_old, u_nom_old):
        """Start the pending observer so that this step's command is the old observer's."""
        new, self._pending = self._pending, None
        u_nom = new.nominal_torque(sig, u_bs)
        # Old command: u_nom_old - d_old. The new one gives u_nom - d_new: ask for d_new so they
        # agree, and fade out what the new observer could not take (e.g. 'none').
        wanted = tuple(n - (o - d) for n, o, d in zip(u_nom, u_nom_old, d_old))
        # After 'none' there is no estimate to inherit: start from what the rotors say, -u (the
        # estimate of a body in steady motion), and let the fade hand the correction over.
        start = wanted if self._observer.estimates else tuple(-u for u in sig.u_applied)
        reached = new.start_from(sig, start)
        self._fade = tuple(f + r - w for f, r, w in zip(self._fade, reached, wanted))
        self._observer = new
        return reached, u_nom

    def _switch(self, observer: Observer) -> None:
        if self._fresh:
            # Not flying yet (no step since reset): nothing to be bumpless about.
            self._observer = observer
            self._pending = None
        else:
            self._pending = observer

    def _on_param(self, name: str, value) -> None:
        """Re-derive whatever depends on a changed parameter (ParameterTable listener)."""
        if name == "DOB_OBSERVER":
            self._check_pair(self._law, list(REGISTRY)[value])
            self._switch(self._build(list(REGISTRY)[value]))
        elif name == controllers.CTRL_TYPE:
            self._set_controller(controllers.CONTROLLERS[value])
        elif name in fobs.PARAMS:
            if self.params.get("FOBS_ENABLE") and self._law is not None:
                raise ParamError(f"FOBS_ENABLE: the force observer compensates the paper's position "
                                 f"loop (eqs 24 to 26), not the {self._law.name} controller's; "
                                 f"set {controllers.CTRL_TYPE} 0 (backstepping) first")
            # Building validates the gains (ParamError if unstable). New gains continue from the
            # estimate; switching on starts from zero, switching off drops the compensation.
            built = fobs.ForceObserver(self.airframe.m, self.params, self.dt)
            if self._fobs is not None and self.params.get("FOBS_ENABLE"):
                built.continue_from(self.force_estimate)
            self._fobs = built if self.params.get("FOBS_ENABLE") else None
            if self._fobs is None:
                self.force_estimate = (0.0, 0.0)
        elif name == "DOB_BUMP_TAU":
            self._bump_decay = math.exp(-self.dt / value)
        elif name in ("POS_CF_WN", "POS_CF_ZETA"):
            states = [f.state for f in self._filters]
            self._filters = self._command_filters()
            for f, state in zip(self._filters, states):
                f.hold(*state)
        elif name.startswith("POS_"):
            self._position.configure(self.params)
        elif name.startswith("BS_"):
            self._backstepping.configure(self.params)
        elif name in self._owner:
            # Building validates the gains (ParamError if unstable) even for an inactive observer.
            observer = self._owner[name](self.airframe, self.params, self.dt)
            if observer.name == self.observer_name:
                self._switch(observer)
