"""The closed loop about hover, linearised from the code that flies: one step, differentiated.

Nothing here restates a control law. The discrete closed loop is the composition of

- one step of the real ``autopilot.flight_controller.FlightController`` (its observer with the
  discretised systems it built, the backstepping gains of its parameter table, its allocation
  and internal rotor model; eqs 3, 6, 7, 9 to 23), in attitude mode at the 1 ms it flies at, and
- one step of the real ``simulator.plant.Plant`` (eqs 1 to 7, RK4 over 1 ms with the command
  held: the plant's own discretisation, the rotor lag of eq. 7 included),

joined as the SITL joins them: the state measured at step k is answered by a command that the
plant holds from k to k+1 (``simulator/bridge.py``), so the loop has the delay of one sample in
it. Its Jacobian about hover at 1 m, taken by central differences of that one composed step
(:class:`HoverLoop`), is a discrete state space whose frequency response is the prediction
(``predict.py``). The test ``tests/test_frequency.py`` runs the nonlinear code and this linear
model side by side and checks they agree.

State. The closed loop's state is the plant's (minus x, y, v_x, v_y: in attitude mode nothing
depends on them, which :meth:`HoverLoop.linearise` checks) and the controller's: what one
``step`` hands to the next. The controller keeps that in attributes of its own, which
:class:`ControllerState` reads and writes: the internal rotor model's four speeds (and, for
INDI, which feeds it back, its applied torque over the last step), the observer's state (the
discretised systems' ``x`` of a linear observer, the integrals of e_s of UDEBC, nothing for
``none``) and a baseline's own (:func:`_lift`). Everything else is recomputed each step (the command filters are
held on the attitude reference in attitude mode, the bumpless fade is zero outside a switch).
The yaw unwrapping is set so the unwrapped yaw equals the measured one. An observer of another
kind raises ``NotImplementedError`` until :class:`ControllerState` learns where it keeps its
state.

Controllers (``CTRL_TYPE``, issue 25): :data:`LINEARISED` are linearised the same way. ``se3``
runs every law at the 1 ms step and keeps no state between steps (each step is recomputed from
the measurement and the setpoint), so the closed loop's state is backstepping's less the command
filters: the same composition, the same inputs and outputs, the same transfers. ``mellinger``
runs its whole law at 500 Hz and holds its output for the 2 ms between updates, so the 1 ms
loop is periodic; it is linearised over its period instead (lifted: :attr:`HoverLoop.period`
1 ms steps with the inputs held, the law updating at the first, the outputs those of the first
step), a time-invariant system sampled every 2 ms (Nyquist 250 Hz). Its state adds the law's
integrals and last rate errors that act (:func:`_lift`), and its hover point is found by
Newton's method on that map (the altitude integral holds the thrust its model misses). The
firmware's ``pid`` and ``indi`` are multi-rate (attitude at 500 Hz or 1 kHz, position and
velocity at 100 Hz, so the whole loop is periodic over 10 ms). At hover the 100 Hz loops move
only the thrust, which to first order moves no angle, so their attitude axes are time-invariant
at the attitude loop's own period and are linearised there (2 ms, 1 ms), the 100 Hz loops' thrust
held at hover and z, v_z left out of the state; a 10 ms lift would break the loop at the plant
input with the test input held 10 ms, which no torque of theirs is (``docs/baselines.md``,
"Closed loops at hover"; ``tests/test_predict_pid_indi.py`` checks the model against the loop
with its 100 Hz loops running).

Inputs (:data:`INPUTS`): the disturbance torques and vertical force (the simulator's, held over
the step), the attitude reference (as an offboard attitude setpoint carries it: angles, no rate
or acceleration feed-forward, altitude held), measurement noise on the angles and on the body
rates, and test inputs ``w_*`` added to the rotor commands along the allocation's directions
(thrust, roll, pitch, yaw torque), to break the loop at the plant input. Outputs
(:data:`OUTPUTS`): the plant state, the four rotor commands, the observer's estimate and the
commands in the allocation's coordinates (``v_*``, the inverse of those directions).
"""
from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from autopilot.control.pid import newton_to_pwm
from autopilot.core_types import MeasuredState, Setpoint
from autopilot.flight_controller import FlightController
from autopilot.observers.base import NoObserver
from autopilot.observers.linear import LinearObserver
from autopilot.observers.udebc import Udebc
from dobc_sitl_shared.config import load_controller, load_vehicle
from simulator.plant import Plant

from .lti import DiscreteSystem

__all__ = ["HoverLoop", "ControllerState", "PLANT_STATES", "KEPT_STATES", "INPUTS", "OUTPUTS",
           "AXES", "ANGLE_OF", "hover_speed", "LINEARISED", "NOT_LINEARISED"]

LINEARISED = ("backstepping", "se3", "mellinger", "pid", "indi")
"""The controllers :class:`HoverLoop` linearises (``CTRL_TYPE`` names)."""
NOT_LINEARISED: dict[str, str] = {}
"""Why a controller is refused (none is, now; kept for the callers that name the reason)."""

PLANT_STATES = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
                "omega1", "omega2", "omega3", "omega4")
"""The simulator's 16 states (``simulator/dynamics.py``), ENU / FLU, SI units."""
_DROPPED = ("x", "y", "vx", "vy")
KEPT_STATES = tuple(s for s in PLANT_STATES if s not in _DROPPED)
AXES = ("phi", "theta", "psi")
ANGLE_OF = {"roll": "phi", "pitch": "theta", "yaw": "psi"}
INPUTS = ("d_phi", "d_theta", "d_psi", "d_z",
          "r_phi", "r_theta", "r_psi",
          "n_phi", "n_theta", "n_psi", "n_p", "n_q", "n_r",
          "w_z", "w_phi", "w_theta", "w_psi")
"""Disturbance (N m, N), reference (rad), angle noise (rad), rate noise (rad/s), and test inputs
at the plant input in the allocation's coordinates (N, N m)."""
OUTPUTS = KEPT_STATES + ("u1", "u2", "u3", "u4", "dhat_phi", "dhat_theta", "dhat_psi",
                         "v_z", "v_phi", "v_theta", "v_psi")
"""Plant states, rotor commands Omega_d (rad/s), the estimate d_hat (N m) and the commands in
the allocation's coordinates (N, N m)."""

# Central-difference steps: a ten-thousandth of how far each state moves in a flight-sized
# excursion (see HoverLoop._steps), and never below these.
_INPUT_STEPS = {"d": 1e-7, "d_z": 1e-6, "r": 1e-6, "n_ang": 1e-6, "n_rate": 1e-5,
                "w_z": 1e-6, "w": 1e-7}
_PLANT_FLOOR = {"z": 1e-7, "vz": 1e-7, "phi": 1e-7, "theta": 1e-7, "psi": 1e-7,
                "p": 1e-6, "q": 1e-6, "r": 1e-6}
_OMEGA_FLOOR = 1e-4


def hover_speed(vehicle) -> float:
    """Rotor speed of hover, ``sqrt(m g / (4 K_F))`` (eq. 5 with equal rotors), rad/s."""
    return math.sqrt(vehicle.m * vehicle.g / (4.0 * vehicle.k_f))


class _Item(NamedTuple):
    """One number a law hands from one step to the next: its name, how to read and set it, and
    whether it acts on the torques only (then, under UDEBC, whose law replaces the controller's
    torques, it moves no output to first order: it is left out of the state and put back at
    its hover value, zero, before each step, so that it cannot move the thrust at second order
    through the mixer's thrust map from one step to the next)."""
    name: str
    get: Callable[[], float]
    set: Callable[[float], None]
    torque: bool = True


class _Lift(NamedTuple):
    """How a law's closed loop is stepped and what of the law is state (:func:`_lift`)."""
    period: int                 # 1 ms steps per step of the linearised loop
    tick: int | None            # the law's ``_tick`` at the start of each (None: no tick)
    items: tuple                # the law's states that act (:class:`_Item`)
    dropped: tuple = ()         # plant states left out besides x, y, v_x, v_y
    hold: Callable[[], None] | None = None    # puts the 100 Hz loops' held output at hover
    torque: bool = False        # the law reads the rotor model's applied torque (INDI)


def _indexed(law, attr: str, index: int, torque: bool = True) -> _Item:
    def get():
        return getattr(law, attr)[index]

    def put(v):
        values = list(getattr(law, attr) or (0.0, 0.0, 0.0))
        values[index] = v
        setattr(law, attr, values)
    return _Item(f"{law.name}_{attr}{index}", get, put, torque)


def _field(name: str, obj, attr: str, torque: bool = True) -> _Item:
    return _Item(name, lambda: getattr(obj, attr), lambda v: setattr(obj, attr, v), torque)


def _filter_state(name: str, f, k: int) -> _Item:
    def put(v):
        x = list(f.state)
        x[k] = v
        f.hold(*x)
    return _Item(name, lambda: f.state[k], put)


def _attitude_tick(law) -> int:
    """The first tick of the firmware PID at which its attitude and rate loops update and its
    100 Hz loops do not."""
    every, outer = law._att_every, law._pos_every
    tick = next((t for t in range(every, outer * every + 1, every) if t % outer), None)
    if tick is None:
        raise NotImplementedError(f"controller {law.name}: its attitude loop updates only with "
                                  "its position loop; nothing here lifts that")
    return tick


def _lift(law, vehicle) -> _Lift:
    """A baseline's lift and states in attitude mode (``docs/baselines.md``, "Closed loops at
    hover").

    - ``se3``: every law at 1 ms, no state of its own.
    - ``mellinger``: its 2 ms period from its update; its altitude integral (``i_pos[2]``,
      ki_z), its yaw-attitude integral (``i_att[2]``, ki_m_z; the roll and pitch ones have
      ki_m_xy = 0) and its last roll and pitch rate errors (``_prev_ew``, the kd_omega_rp
      derivative). Its horizontal position integrals integrate x and y, which attitude mode does
      not use: left out, as x and y are.
    - ``pid``: its attitude and rate loops' 2 ms (500 Hz) period, from a tick where the 100 Hz
      position and velocity loops do not run: their thrust is held at hover (the "PWM" whose
      thrust is m g / 4 a motor, which the velocity integral holds in flight), z and v_z leave the
      state (:meth:`HoverLoop._check_dropped` checks that nothing else reads them). The states
      are the attitude and rate PIDs' integrals (ki != 0: all six) and last measurements (kd !=
      0: the yaw angle's, the roll and pitch rates'); their set points and outputs are
      recomputed at the update and held over the other millisecond.
    - ``indi``: its attitude at 1 ms, the outer loops' thrust held at m g as for ``pid``; the
      states are its six filters' two states each and the rotor model's applied torque, which
      it feeds back (``torque``).

    The 100 Hz loops of ``pid`` and ``indi`` make their whole loop periodic over 10 ms; at hover
    they act on the thrust alone, which to first order moves no torque and no angle, so the
    attitude axes are time-invariant at the attitude loop's period and linearised there (the
    loop broken at the plant input as it flies, its command held 2 ms or 1 ms, not 10 ms).
    """
    if law is None or law.name == "se3":
        return _Lift(1, None, ())
    if law.name == "mellinger":
        items = (_indexed(law, "i_pos", 2, torque=False), _indexed(law, "i_att", 2),
                 _indexed(law, "_prev_ew", 0), _indexed(law, "_prev_ew", 1))
        return _Lift(law._every, 0, items)
    weight = vehicle.m * vehicle.g
    if law.name == "pid":
        items = []
        # Every PID state acts on the torques alone: the attitude PIDs' through the rate set
        # point, which only the rate PIDs read (the PID reports the reference's own rate as the
        # tracked attitude's, not its rate set point: docs/baselines.md).
        for loops, kind in ((law._att, "att"), (law._rate, "rate")):
            for loop, axis in zip(loops, ("roll", "pitch", "yaw")):
                if loop.ki:
                    items.append(_field(f"pid_{kind}_{axis}_integ", loop, "integ"))
                if loop.kd:
                    items.append(_field(f"pid_{kind}_{axis}_prev", loop, "prev"))
        hover_pwm = newton_to_pwm(weight / 4.0, law.thrust_map)

        def hold():
            law.thrust_pwm = hover_pwm
        return _Lift(law._att_every, _attitude_tick(law), tuple(items), ("z", "vz"), hold)
    if law.name == "indi":
        items = [_filter_state(f"indi_{kind}_{axis}_x{k}", f, k)
                 for kind, filters in (("rate", law.rate_filters), ("torque", law.torque_filters))
                 for axis, f in zip(AXES, filters) for k in (0, 1)]

        def hold():
            law._thrust = weight
        return _Lift(1, 1, tuple(items), ("z", "vz"), hold, torque=True)
    raise NotImplementedError(f"controller {law.name} is not one gcs analyze predict linearises")


class ControllerState:
    """Read and write the state one ``FlightController.step`` hands to the next, as a vector.

    Layout: the internal rotor model's four speeds (rad/s); for a law that reads it (INDI) the
    rotor model's applied torque over the last step (N m, three); then the observer's state per
    axis (phi, theta, psi): the ``x`` of each discretised system of a linear observer, or the
    integral of e_s of UDEBC, or nothing for ``none``; then the law's states (:func:`_lift`).

    Parameters
    ----------
    fc : FlightController
        A controller that has stepped at least once (so it is flying, not fresh).
    lift : _Lift, optional
        Default :func:`_lift` of ``fc``'s law.

    Raises
    ------
    NotImplementedError
        For an observer class this adapter does not know.
    """

    def __init__(self, fc: FlightController, lift: _Lift | None = None):
        self.fc = fc
        self.lift = lift = lift or _lift(fc._law, fc.airframe)
        obs = fc._observer
        names = [f"model_omega{i}" for i in range(1, 5)]
        if lift.torque:
            names += [f"model_torque_{axis}" for axis in AXES]
        self._base = len(names)
        if isinstance(obs, LinearObserver):
            self.kind = "linear"
            self._sizes = [len(system.x) for system in obs._systems]
            names += [f"{obs.name}_{axis}_x{i}" for axis, n in zip(AXES, self._sizes)
                      for i in range(n)]
        elif isinstance(obs, Udebc):
            self.kind = "udebc"
            names += [f"udebc_{axis}_integral" for axis in AXES]
        elif isinstance(obs, NoObserver):
            self.kind = "none"
        else:
            raise NotImplementedError(
                f"gcs_tools.frequency.linearise.ControllerState does not know where the "
                f"{type(obs).__name__} observer keeps its state")
        inert = self.kind == "udebc"
        self.items = tuple(item for item in lift.items if not (item.torque and inert))
        self._inert = tuple(item for item in lift.items if item.torque and inert)
        names += [item.name for item in self.items]
        self.names = tuple(names)

    def read(self) -> np.ndarray:
        """The state after the step, the last command held over the next one, as a float vector.

        The rotor model and a linear observer keep that transition as the part of their next
        update (``autopilot/ahead.py``); it is computed here with their own ``part``, which
        changes nothing.
        """
        fc = self.fc
        rotors = fc._rotors
        if fc._omega is None:
            omega, torque = rotors.omega, rotors.torque
        else:
            omega, torque, _ = rotors.part(fc._omega)
        values = list(omega)
        if self.lift.torque:
            values.extend(torque)
        obs = fc._observer
        if self.kind == "linear":
            part = obs.part(torque)
            for system, x in zip(obs._systems, part or [s.x for s in obs._systems]):
                values.extend(x)
        elif self.kind == "udebc":
            values.extend(obs._integral)
        values.extend(item.get() for item in self.items)
        return np.array(values, float)

    def load(self, c) -> None:
        """Put the controller in the state ``c``, ready for its next ``step``."""
        fc = self.fc
        if fc._pending is not None:
            raise RuntimeError("an observer switch is pending; linearise a settled controller")
        c = [float(v) for v in c]
        fc._omega = None           # the rotor model is loaded as it is after the last step
        fc._fresh = False
        fc._fade = (0.0, 0.0, 0.0)
        fc._psi_prev = fc._psi_unwrapped = 0.0     # so the unwrapped yaw is the measured one
        rotors = fc._rotors
        rotors.omega = c[:4]
        k = self._base
        torque = tuple(c[4:k]) if self.lift.torque else (0.0, 0.0, 0.0)
        rotors.torque = torque
        rotors.drop()              # nothing kept from before (autopilot/ahead.py)
        for cf in fc._filters:
            cf.drop()
        obs = fc._observer
        obs.drop()
        if self.kind == "linear":
            states = []
            for system, n in zip(obs._systems, self._sizes):
                system.x = tuple(c[k:k + n])
                states.append(system.x)
                k += n
            # "Already advanced over the last step with this torque": the part the next update
            # takes is x itself, kept for this very torque object (autopilot/ahead.py), so the
            # update only forms its output from x and the new measurement.
            obs._ahead_part, obs._ahead_key = tuple(states), torque
            obs._prev = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        elif self.kind == "udebc":
            obs._integral = c[k:k + 3]
        if self.items:
            for item, v in zip(self.items, c[len(c) - len(self.items):]):
                item.set(v)
        for item in self._inert:
            item.set(0.0)
        lift = self.lift
        if lift.tick is not None:
            fc._law._tick = lift.tick      # each (lifted) step starts at the law's update
        if lift.hold is not None:
            lift.hold()


class HoverLoop:
    """The SITL's closed loop about hover, stepped with the real controller and plant.

    Parameters
    ----------
    observer : str
        Registry name (``none``, ``cdobc``, ...).
    controller : str
        One of :data:`LINEARISED` (default ``backstepping``).
    vehicle : VehicleParams, optional
        Default ``dobc_sitl_shared.config.load_vehicle()``.
    controller_config : dict, optional
        Default ``dobc_sitl_shared.config.load_controller()`` (the paper's gains).
    altitude_m : float
        Hover altitude, m.
    dt : float
        Control period and plant step, s.

    Attributes
    ----------
    fc : FlightController
    plant : Plant
    state : ControllerState
    x0 : ndarray
        The equilibrium: kept plant states, then the controller's state.
    omega_hover : float
        Hover rotor speed, rad/s.
    controller : str
    period : int
        1 ms steps per step of the linearised loop: 1, or a law's update period (2 for
        Mellinger and the PID's attitude loop); the system's ``dt`` is ``period * dt``.
    kept_states, outputs : tuple of str
        The plant states in the closed loop's state (:data:`KEPT_STATES`, less z and v_z for
        ``pid`` and ``indi``) and the outputs' names (:data:`OUTPUTS` likewise).
    directions : ndarray, shape (4, 4)
        Columns: change of the four rotor commands per unit thrust (N) and per unit roll, pitch
        and yaw torque (N m) at hover, from the allocation itself (central differences of
        ``Allocator.speeds``).

    Raises
    ------
    NotImplementedError
        For a controller not in :data:`LINEARISED`, with the reason.
    """

    def __init__(self, observer: str, vehicle=None, controller_config=None,
                 altitude_m: float = 1.0, dt: float = 0.001, controller: str = "backstepping"):
        if controller not in LINEARISED:
            why = NOT_LINEARISED.get(controller, "is not a controller name")
            raise NotImplementedError(f"controller {controller} {why}")
        self.vehicle = vehicle = vehicle or load_vehicle()
        self.observer = observer
        self.controller = controller
        self.dt = dt
        self.altitude_m = altitude_m
        self.fc = FlightController(vehicle, controller_config or load_controller(),
                                   observer=observer, dt=dt,
                                   controller=None if controller == "backstepping" else controller)
        self.plant = Plant(vehicle, dt)
        w = self.omega_hover = hover_speed(vehicle)
        self.fc.reset((w, w, w, w))
        self._sp0 = Setpoint(mode="attitude", pos_m=(0.0, 0.0, altitude_m))
        s0 = [0.0] * 16
        s0[2] = altitude_m
        s0[12:16] = [w] * 4
        self._s0 = np.array(s0)
        # One step at the equilibrium: the controller is then flying (not fresh).
        self.fc.step(self._measure(self._s0, np.zeros(6)), self._sp0)
        self.fc.finish_step()
        lift = _lift(self.fc._law, vehicle)
        self.state = ControllerState(self.fc, lift)
        self.period = lift.period
        self.dropped = _DROPPED + lift.dropped
        self.kept_states = tuple(s for s in PLANT_STATES if s not in self.dropped)
        self.outputs = self.kept_states + OUTPUTS[len(KEPT_STATES):]
        self._kept = [PLANT_STATES.index(s) for s in self.kept_states]
        self.x0 = np.concatenate([self._s0[self._kept], self.state.read()])
        self.directions = self._allocation_directions()
        self._inverse = np.linalg.inv(self.directions)
        self.state_names = self.kept_states + self.state.names
        if self.state.items or lift.hold is not None:
            self.x0 = self._equilibrium(self.x0)

    # ------------------------------------------------------------------ one step
    def _measure(self, s, noise) -> MeasuredState:
        return MeasuredState(0.0, (s[0], s[1], s[2]), (s[3], s[4], s[5]),
                             (s[6] + noise[0], s[7] + noise[1], s[8] + noise[2]),
                             (s[9] + noise[3], s[10] + noise[4], s[11] + noise[5]))

    def _allocation_directions(self) -> np.ndarray:
        alloc = self.fc._allocator
        base = (self.vehicle.m * self.vehicle.g, 0.0, 0.0, 0.0)
        cols = []
        for j, h in enumerate((1e-6, 1e-8, 1e-8, 1e-8)):
            up, down = list(base), list(base)
            up[j] += h
            down[j] -= h
            cols.append((np.array(alloc.speeds(*up)) - np.array(alloc.speeds(*down))) / (2 * h))
        return np.column_stack(cols)

    def full_state(self, x) -> np.ndarray:
        """The plant's 16 states of a closed-loop state vector (the dropped ones at hover: x,
        y, v_x, v_y at zero, z at the altitude)."""
        s = self._s0.copy()
        s[self._kept] = x[:len(self._kept)]
        return s

    def step(self, x, w) -> tuple[np.ndarray, np.ndarray]:
        """One step of the nonlinear closed loop: ``(x_next, outputs)``.

        Parameters
        ----------
        x : array_like
            Closed-loop state (:attr:`state_names`).
        w : array_like
            Inputs (:data:`INPUTS`), in SI units.
        """
        w = np.asarray(w, float)
        nk = len(self._kept)
        s = self.full_state(x)
        return self._step_full(s, np.asarray(x[nk:], float), w)

    def _step_full(self, s, c, w):
        """One period (:attr:`period` steps of 1 ms, the inputs held over it); the outputs are
        those of its first step, where a multi-rate law updates."""
        fc = self.fc
        self.state.load(c)
        sp = self._sp0._replace(euler_rad=(float(w[4]), float(w[5]), float(w[6])))
        plant = self.plant
        plant.state = [float(v) for v in s]
        plant.t = 0.0
        outputs = None
        for _ in range(self.period):
            s_now = np.array(plant.state)
            u = np.array(fc.step(self._measure(s_now, w[7:13]), sp))
            if outputs is None:
                v = self._inverse @ (u - self.omega_hover)
                outputs = np.concatenate([s[self._kept], u, np.array(fc.dist_estimate, float), v])
            fc.finish_step()
            u_plant = u + self.directions @ w[13:17]
            plant.step([float(x) for x in u_plant], (float(w[0]), float(w[1]), float(w[2]),
                                                     float(w[3])))
        c_next = self.state.read()
        s_next = np.array(plant.state)
        return np.concatenate([s_next[self._kept], c_next]), outputs

    def _equilibrium(self, x, iterations: int = 8) -> np.ndarray:
        """The hover point of a law with integrals (which hold the thrust its model misses):
        Newton's method on one period's map, from ``x``."""
        w0 = np.zeros(len(INPUTS))
        n = len(x)
        for _ in range(iterations):
            x1, _ = self.step(x, w0)
            if np.all(np.abs(x1 - x) <= 1e-11 * np.maximum(np.abs(x), 1.0)):
                break
            jac = np.empty((n, n))
            for j in range(n):
                e = np.zeros(n)
                e[j] = 1e-6 * max(1.0, abs(x[j]))
                jac[:, j] = (self.step(x + e, w0)[0] - self.step(x - e, w0)[0]) / (2 * e[j])
            x = x - np.linalg.solve(jac - np.eye(n), x1 - x)
        return x

    def _full_step_dropped(self, s, c):
        """Next kept state from a full plant state (to check what the dropped states touch)."""
        return self._step_full(s, c, np.zeros(len(INPUTS)))

    # ------------------------------------------------------------------ linearisation
    def excursion(self, seconds: float = 0.3) -> np.ndarray:
        """How far each closed-loop state moves under flight-sized steps: torques of 1e-4 N m
        on the three axes (10 % of tau_max) and 0.01 rad reference steps, for ``seconds``."""
        x = self.x0.copy()
        w = np.zeros(len(INPUTS))
        w[0:3] = 1e-4
        w[4:7] = 0.01
        peak = np.zeros_like(x)
        for _ in range(int(round(seconds / self.dt))):
            x, _ = self.step(x, w)
            peak = np.maximum(peak, np.abs(x - self.x0))
        return peak

    def _steps(self) -> np.ndarray:
        peak = self.excursion()
        floors = [_PLANT_FLOOR.get(name, _OMEGA_FLOOR) for name in self.kept_states]
        floors += [_OMEGA_FLOOR] * 4 + [0.0] * (len(self.state.names) - 4)
        steps = np.maximum(1e-4 * peak, floors)
        # A controller state that no excursion moves still needs a step: a tiny absolute one.
        return np.where(steps > 0.0, steps, 1e-12)

    def input_steps(self) -> np.ndarray:
        """Central-difference step of each input, in its SI unit."""
        kinds = (["d"] * 3 + ["d_z"] + ["r"] * 3 + ["n_ang"] * 3 + ["n_rate"] * 3 + ["w_z"]
                 + ["w"] * 3)
        return np.array([_INPUT_STEPS[k] for k in kinds])

    def linearise(self) -> DiscreteSystem:
        """The discrete closed loop about hover: ``(A, B, C, D)`` at ``dt``.

        Central differences of :meth:`step` about the equilibrium, state by state and input by
        input.

        Raises
        ------
        AssertionError
            If the dropped plant states (x, y, v_x, v_y) influence the rest of the loop, or the
            point is not an equilibrium.
        """
        x0, w0 = self.x0, np.zeros(len(INPUTS))
        nx, nw = len(x0), len(w0)
        x1, y0 = self.step(x0, w0)
        scale = np.maximum(np.abs(x0), 1.0)
        assert np.all(np.abs(x1 - x0) <= 1e-9 * scale), "the hover point is not an equilibrium"
        hx, hw = self._steps(), self.input_steps()
        a = np.empty((nx, nx))
        c = np.empty((len(self.outputs), nx))
        for j in range(nx):
            e = np.zeros(nx)
            e[j] = hx[j]
            xp, yp = self.step(x0 + e, w0)
            xm, ym = self.step(x0 - e, w0)
            a[:, j] = (xp - xm) / (2 * hx[j])
            c[:, j] = (yp - ym) / (2 * hx[j])
        b = np.empty((nx, nw))
        d = np.empty((len(self.outputs), nw))
        for j in range(nw):
            e = np.zeros(nw)
            e[j] = hw[j]
            xp, yp = self.step(x0, w0 + e)
            xm, ym = self.step(x0, w0 - e)
            b[:, j] = (xp - xm) / (2 * hw[j])
            d[:, j] = (yp - ym) / (2 * hw[j])
        self._check_dropped(x0)
        return DiscreteSystem(a, b, c, d, self.dt * self.period, INPUTS, self.outputs)

    def _check_dropped(self, x0) -> None:
        nk = len(self._kept)
        s0, c0 = self.full_state(x0), x0[nk:]
        base, _ = self._full_step_dropped(s0, c0)
        for name in self.dropped:
            s = s0.copy()
            s[PLANT_STATES.index(name)] += 1e-3
            moved, _ = self._full_step_dropped(s, c0)
            assert np.array_equal(moved, base), f"the loop depends on {name} in attitude mode"
