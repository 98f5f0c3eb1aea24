"""The commander: arming and its pre-arm checks, the flight modes and the navigation task each
one flies, in front of the flight controller.

PX4's commander and navigator in small. What the ground-station services talk to (it implements
``autopilot.services.vehicle_api.Vehicle``) and what the daemon steps once per HIL state. It knows
nothing about sockets. Its parts, each in a module of its own: the land detector
(``land_detector.py``), the offboard setpoint queue (``navigation/offboard_queue.py``), the
navigation tasks (``navigation/``), and the snapshots the services read (``vehicle_status.py``).
Simulation time (the HIL state's stamp) drives control and navigation; wall time is used only
where a person or a ground station on the wall clock is involved: the HIL-data freshness check,
the offboard stream timeout and the pre-flight auto-disarm.

Modes follow PX4: POSCTL and AUTO.LOITER hold position, AUTO.TAKEOFF climbs to the take-off
altitude and then loiters, AUTO.LAND lands and disarms, AUTO.RTL climbs, flies home and lands (or
flies the mission's landing, ``navigation/return_mode.py``), AUTO.MISSION runs the uploaded
mission, OFFBOARD follows the setpoint stream. Modes that need a
pilot's sticks (MANUAL, ALTCTL, STABILIZED, ACRO) are refused: there is no RC input in this SITL.

Home and the local origin are two things, as in PX4 (its home position and its estimator's
reference): :attr:`Commander.home` is the origin, fixed by the first HIL state, that every local
position is about; home (:attr:`Commander.home_position`) starts there and a mission's
DO_SET_HOME moves it. A return flies to home; heights (the RTL altitude, relative-altitude
items, the geofence) stay about the origin (``docs/design.md``, "Home and DO_SET_HOME").
"""
from __future__ import annotations

import math
from math import isfinite

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.protocol import LOCKSTEP_PARAM
from dobc_sitl_shared.px4_modes import AutoSubMode, MainMode

from . import failsafe
from .core_types import MeasuredState
from .land_detector import (
    AIRBORNE_ALT_M,
    GROUND_IDLE_ALT_M,
    ON_GROUND,
    TOUCHDOWN_ALT_M,
    TOUCHDOWN_SPEED_M_S,
    LandDetector,
)
from .navigation import return_mode
from .navigation.geofence import REARM_MARGIN, Geofence
from .navigation.legs import elapsed_s
from .navigation.mission import MissionItemError, mission_problem, resolve_positions
from .navigation.mission_runner import CRUISE_PARAM, MissionRunner, cruise_spec
from .navigation.navigator import AttitudeStream, Goto, Hold, Land, PositionStream, Takeoff
from .navigation.offboard import AttitudeTarget, PositionTarget
from .navigation.offboard_queue import OffboardQueue
from .parameters import ParamSpec
from .state_source import StateSource
from .vehicle_status import state_snapshot, target_snapshot

__all__ = ["Commander", "LOCKSTEP_SPEC"]

ZERO3 = (0.0, 0.0, 0.0)
ZERO4 = (0.0, 0.0, 0.0, 0.0)

LOCKSTEP_SPEC = ParamSpec(
    LOCKSTEP_PARAM, 0, 0, 1, "int",
    "1: in OFFBOARD, answer the state of step t only once a setpoint stamped t or later has "
    "arrived (a scripted stream holds the lockstep); back to 0 on disarming or when the stream "
    "is late by more than the offboard timeout", "design")
"""The offboard lockstep switch (docs/protocol.md, "Offboard lockstep")."""


class _Listener:
    """Default progress listener: does nothing (the daemon plugs in the mission service)."""

    def on_current(self, seq):
        pass

    def on_reached(self, seq):
        pass

    def on_complete(self):
        pass


class Commander:
    """Arming, modes and navigation for one vehicle, in front of its flight controller.

    Parameters
    ----------
    controller : FlightController
    settings : dict
        ``configs/autopilot.yaml`` section ``navigation`` (speeds, altitudes, timeouts).
    notify : callable
        ``notify(severity, text)`` sends a STATUSTEXT (severity: MAV_SEVERITY_*).
    """

    def __init__(self, controller, settings: dict, notify=lambda severity, text: None):
        self.fc = controller
        controller.armed = lambda: self.armed      # CTRL_TYPE is refused while armed
        self.settings = settings
        self.notify = notify
        self.listener = _Listener()
        self.mission_items = []
        self.mission_seq = 0
        self.mission_jumps = {}
        self.home = None
        self.home_enu_m = ZERO3
        self._home_position = None
        self.lockstep_breaks = 0
        self._lockstep = False
        params = controller.params
        if LOCKSTEP_PARAM in params:
            self._lockstep = bool(params.get(LOCKSTEP_PARAM))
        # The failsafe parameters, unless the caller declared them already.
        params.add([s for s in (*failsafe.failsafe_specs(settings), return_mode.RTL_TYPE_SPEC,
                                cruise_spec(settings))
                    if s.name not in params])
        for name in (failsafe.OF_LOSS_T, failsafe.OBL_ACT, failsafe.FAIL_ACT_T,
                     failsafe.NAN_HOLD, failsafe.GF_ACTION, failsafe.GF_MAX_HOR,
                     return_mode.RTL_TYPE, CRUISE_PARAM):
            self._on_param(name, params.get(name))
        params.subscribe(self._on_param)
        self.source = StateSource(params, controller.airframe.g, lambda: self.armed)
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to power-on: disarmed, landed, no task (also when the simulator restarts)."""
        self.armed = False
        self.main_mode, self.sub_mode = int(MainMode.POSCTL), 0
        self.land_detector = LandDetector(self.settings["land_detect_s"])
        self.task = None
        self.runner = None
        self.meas = None
        self._snapshot = None
        self._snapshot_due = None   # (function, arguments) of a snapshot made when first asked
        self._sp = None
        self._t_us = 0
        self.omega_cmd = ZERO4
        self.idle = True
        self.last_hil_wall = -math.inf
        self.armed_wall = 0.0
        self.armed_t = 0.0
        self.offboard = OffboardQueue()
        self.wall_now = 0.0
        self.failsafe_pending = None     # (action, simulation time due, reason)
        self.fence_breached = False      # the geofence's action taken, until back inside
        self.bad_steps = 0               # consecutive steps with a non-finite number
        self.divergence_reported = False  # the estimator's divergence failsafe taken

    @property
    def landed_state(self) -> int:
        """``MAV_LANDED_STATE_*``, from the land detector."""
        return self.land_detector.state

    @property
    def has_hil_data(self) -> bool:
        return self.wall_now - self.last_hil_wall < self.settings["hil_timeout_s"]

    @property
    def prearm_ok(self) -> bool:
        return self.prearm_reason() == ""

    def prearm_reason(self) -> str:
        if not self.has_hil_data or self.meas is None:
            return "no HIL data from the simulator"
        if self.home is None:
            return "home position not set"
        if self.landed_state != ON_GROUND:
            return "not on the ground"
        if self.main_mode == MainMode.OFFBOARD and not self._offboard_fresh(entering=True):
            return "offboard mode without a setpoint stream"
        return self.source.prearm_reason()

    def state(self):
        snapshot = self._snapshot
        if snapshot is None:
            due = self._snapshot_due
            if due is None:
                return None
            self._snapshot_due = None
            snapshot = self._snapshot = due[0](*due[1])
        return state_snapshot(snapshot)

    def targets(self):
        sp = self._sp
        return None if sp is None else target_snapshot(self._t_us, sp, self.fc, self.armed)

    def dist_estimate(self):
        return tuple(self.fc.dist_estimate)

    def force_estimate(self):
        return self.fc.force_estimate

    def rotor_speed_cmd(self):
        return tuple(self.omega_cmd)

    # -- offboard lockstep ---------------------------------------------------------------------
    def _on_param(self, name: str, value) -> None:
        if name == LOCKSTEP_PARAM:
            self._lockstep = bool(value)
        elif name == failsafe.OF_LOSS_T:
            self._of_loss_t = value
        elif name == failsafe.OBL_ACT:
            failsafe.check_offboard_loss_action(value)
            self._obl_action = failsafe.offboard_loss_action(value)
        elif name == failsafe.FAIL_ACT_T:
            self._fail_act_t = value
        elif name == failsafe.NAN_HOLD:
            self._nan_hold = value
        elif name == failsafe.FAIL_NAN:
            failsafe.inject_nan(self, value)
        elif name in (failsafe.GF_MAX_HOR, failsafe.GF_MAX_VER):
            params = self.fc.params
            self.fence = Geofence.of(params.get(failsafe.GF_MAX_HOR),
                                     params.get(failsafe.GF_MAX_VER))
            self.fence_breached = False
        elif name == failsafe.GF_ACTION:
            self._gf_action = failsafe.geofence_action(value)
        elif name == return_mode.RTL_TYPE:
            self._rtl_type = value
        elif name == CRUISE_PARAM:       # a copy: the caller's settings keep the file's default
            self.settings = {**self.settings, "cruise_m_s": float(value)}

    def holds_step(self, time_usec: int) -> bool:
        """Must the state stamped ``time_usec`` wait for the offboard stream?

        With ``COM_OF_LOCKSTEP`` on, in OFFBOARD: until a setpoint stamped at or after that
        time has arrived. A ground station's stream is in stamp order, so every setpoint this
        step needs is then in hand, and the step is the same however late the stream runs.
        """
        return (self._lockstep and self.main_mode == MainMode.OFFBOARD
                and not self.offboard.reaches(time_usec * 1e-6))

    def break_lockstep(self, time_usec: int, waited_s: float) -> None:
        """The stream did not reach ``time_usec`` in ``waited_s`` of wall time: fly on without it.

        The lockstep is switched off (``COM_OF_LOCKSTEP`` back to 0), and the ground station is
        told at CRITICAL severity: what follows is not the flight it scripted.
        """
        self.lockstep_breaks += 1
        self.fc.params.set(LOCKSTEP_PARAM, 0)
        self.notify(mavlink.MAV_SEVERITY_CRITICAL,
                    f"Offboard lockstep broken at t={time_usec * 1e-6:.3f} s: no setpoint after "
                    f"{waited_s:.1f} s; flying on without it")

    # -- the control step (hot path) ------------------------------------------------------------
    def step(self, meas: MeasuredState, snapshot, wall_now: float):
        """One control step for the HIL state ``meas``; returns the rotor commands (rad/s).

        ``snapshot`` is the state's snapshot for the services (``vehicle_status.py``), or
        ``(t_us, make, args)``: its step time and how to make it, ``make(*args)``, when a service
        first asks for it (:meth:`state`, after the answer: nothing in the step reads it; the
        imu rung's estimate)."""
        if snapshot.__class__ is tuple and len(snapshot) == 3:
            self._t_us, make, args = snapshot
            self.meas, self._snapshot, self._snapshot_due = meas, None, (make, args)
        else:       # (a due snapshot left over is never made: state() reads this one)
            self.meas, self._snapshot, self._t_us = meas, snapshot, snapshot[0]
        self.wall_now = self.last_hil_wall = wall_now
        if self.offboard.pending:       # the common case, an empty queue, costs no call
            self.offboard.activate_due(meas.t)
        if self.home is None or not self.armed:
            # Navigation waits for arming, as PX4's does: a mission or take-off chosen while
            # disarmed neither progresses nor runs its clock until then (see arm).
            self._sp = None
            self.omega_cmd = ZERO4
            if self.land_detector.state != ON_GROUND:
                self._settle(meas)        # disarmed in the air (forced, a failsafe): falling
            return ZERO4
        # The numerical guard: a NaN or an infinity in the measured state, in the observer's
        # estimate or in the rotor commands never reaches the rotors (COM_NAN_HOLD). A math
        # error on the way (an infinite angle in a sin() or a remainder()) is caught here; then
        # one isfinite() of a sum: a NaN or an infinity anywhere makes the sum non-finite, and a
        # NaN in the state reaches the estimate or the commands through the controller.
        try:
            t = meas.t
            if self.source.estimator.diverged and not self.divergence_reported:
                self._estimator_failed(t, meas)
            task = self._current_task(t, meas, wall_now)
            sp = self._sp = task.setpoint(t, meas) if task is not None else None
            if sp is None or not self.armed:     # (a failsafe may have terminated the flight)
                self.omega_cmd = ZERO4
                return ZERO4
            self._update_landed_state(t, meas, sp, wall_now)
            if not self.armed:
                return ZERO4
            if self.land_detector.on_ground and sp.pos_m[2] < GROUND_IDLE_ALT_M:
                # Armed on the ground with nothing to climb to: spin at idle without running the
                # controller, so the flight starts from the same state however long it waited.
                self.idle = True
                self.omega_cmd = self._idle_cmd
                return self.omega_cmd
            fc = self.fc
            if self.idle:
                fc.reset()      # leaving the ground: start from clean filters, however long we idled
                self.idle = False
            omega = fc.step(meas, sp)
        except (ValueError, ArithmeticError) as exc:       # a math domain error, an overflow
            return self._numerical_fault(meas, f"arithmetic error ({exc})")
        w0, w1, w2, w3 = omega
        d0, d1, d2 = fc.dist_estimate
        if not isfinite(d0 + d1 + d2 + w0 + w1 + w2 + w3):
            return self._numerical_fault(meas, "rotor command" if isfinite(d0 + d1 + d2)
                                         else "observer estimate")
        self.bad_steps = 0
        self.omega_cmd = omega
        return omega

    def _estimator_failed(self, t, meas) -> None:
        """The estimate diverged in flight: land where it is (PX4's reaction to an estimator
        failure in position control), saying why at CRITICAL severity."""
        self.divergence_reported = True
        reason = f"estimator {self.source.name} diverged: {self.source.estimator.diverged}"
        self.notify(mavlink.MAV_SEVERITY_CRITICAL, reason)
        self.failsafe_action("land", reason, t, meas)

    def _numerical_fault(self, meas, what: str):
        """A step with a non-finite number: hold the last good command for at most
        ``COM_NAN_HOLD`` steps, then rotors to their minimum and disarm (CRITICAL)."""
        if not all(isfinite(v) for v in (*meas.pos_m, *meas.vel_m_s, *meas.euler_rad,
                                         *meas.rates_rad_s)):
            what = "measured state"
        self.bad_steps += 1
        n = self.bad_steps
        if n == 1:
            self.notify(mavlink.MAV_SEVERITY_WARNING,
                        f"Numerical fault: non-finite {what}: holding the last command")
        if n > self._nan_hold:
            self._disarm(f"Numerical fault: non-finite {what} for {n} steps: rotors to minimum, "
                         "disarmed", mavlink.MAV_SEVERITY_CRITICAL)
            return ZERO4
        return self.omega_cmd

    def finish_step(self) -> None:
        """What the last step left for after the answer (``FlightController.finish_step``)."""
        try:
            self.fc.finish_step()
        except (ValueError, ArithmeticError):
            pass            # a non-finite command: the next step's guard says so

    def _current_task(self, t, meas, wall_now):
        if self.main_mode == MainMode.OFFBOARD and not self._lockstep:
            # Under the offboard lockstep the stream cannot fall behind (the step waits for it):
            # judging it on the wall clock would make a slowed autopilot drop a stream that is
            # on time, and the flight depend on the machine's load.
            if not self._offboard_fresh():
                action, delay = self._obl_action, self._fail_act_t
                then = "" if action == "hold" else f", {action} in {delay:g} s"
                self.notify(mavlink.MAV_SEVERITY_WARNING, f"Offboard setpoints lost: holding{then}")
                self._enter_hold(t, meas, int(MainMode.AUTO), int(AutoSubMode.LOITER))
                if action != "hold":
                    self.failsafe_pending = (action, t + delay, "offboard setpoints lost")
        if self.failsafe_pending is not None and t >= self.failsafe_pending[1] - 1e-9:
            self._take_failsafe(t, meas)
        if self.fence is not None:
            self._watch_fence(t, meas)
        if self.runner is not None:
            return self.runner
        if self.task is None:
            self.task = Hold(meas.pos_m if self.landed_state != ON_GROUND
                             else (meas.pos_m[0], meas.pos_m[1], 0.0), meas.euler_rad[2])
        elif self.task.done(t, meas):
            if isinstance(self.task, Takeoff):
                self.notify(mavlink.MAV_SEVERITY_INFO, "Takeoff complete: holding")
                self._enter_hold(t, meas, int(MainMode.AUTO), int(AutoSubMode.LOITER))
            elif isinstance(self.task, Goto) and self.sub_mode == AutoSubMode.RTL:
                self.task = Land(self.task.leg.end, t, self.settings["land_m_s"], meas.euler_rad[2])
        return self.task

    def _update_landed_state(self, t, meas, sp, wall_now) -> None:
        if self.land_detector.on_ground and sp.pos_m[2] < GROUND_IDLE_ALT_M:
            if (wall_now - self.armed_wall > self.settings["preflight_disarm_s"]
                    and elapsed_s(t, self.armed_t) > self.settings["preflight_disarm_s"]):
                # On both clocks: a person who armed and walked away is caught on the wall
                # clock at any speed-up, and a script on a slowed machine, whose take-off comes
                # a second of simulation time after arming, is not disarmed by the load.
                self._disarm("Disarmed: no takeoff")
            return
        if self.land_detector.update(t, meas, sp, isinstance(self._task_now(), Land)):
            if self.runner is not None:
                self.runner.on_landed()
            self._disarm("Landed: disarmed")

    def _settle(self, meas) -> None:
        """Disarmed in the air: on the ground again once low and still (so it can be armed)."""
        if meas.pos_m[2] < TOUCHDOWN_ALT_M and abs(meas.vel_m_s[2]) < TOUCHDOWN_SPEED_M_S:
            self.land_detector.reset()

    def _task_now(self):
        return self.runner.task if self.runner is not None else self.task

    @property
    def _idle_cmd(self):
        v = self.fc.airframe
        w = math.sqrt(v.u1_min / (4.0 * v.k_f))     # idle: the minimum total thrust of Table A1
        return (w, w, w, w)

    # -- actions (services call these) --------------------------------------------------------
    def arm(self, force: bool):
        if self.armed:
            return True, ""
        reason = self.prearm_reason()
        if reason and not force:
            return False, reason   # (the command service says "Arming denied: ")
        if self.meas is None:
            return False, "no HIL data from the simulator"
        self.armed = True
        self.bad_steps = 0
        self.fence_breached = False
        self.armed_wall = self.wall_now
        self.armed_t = self.meas.t
        self.divergence_reported = False
        self.source.on_arm()
        self.fc.reset()
        # A mission, take-off, landing or return chosen while disarmed starts now, so the
        # flight does not depend on how long the vehicle waited to be armed.
        if self.runner is not None and self.sub_mode == AutoSubMode.RTL:
            self.return_to_launch()           # a mission landing, chosen again from here
        elif self.runner is not None:
            self.start_mission(self.mission_seq)
        elif isinstance(self.task, Goto):
            self.task.start_at(self.meas.t)
        self.land_detector.reset(in_air=self.meas.pos_m[2] >= AIRBORNE_ALT_M)
        self.notify(mavlink.MAV_SEVERITY_INFO, "Armed")
        return True, ""

    def on_flight_start(self, meas: MeasuredState) -> None:
        """The imu rung's arming step, the estimator restarted for the flight: a take-off chosen
        while disarmed climbs from this first estimate of the flight, not from the noisy
        estimate of the moment it was chosen at (which depends on how long the vehicle waited)."""
        task = self.task
        if self.runner is None and isinstance(task, Takeoff):
            leg = task.leg
            self.task = Takeoff(meas.pos_m, leg.end[2], leg.t0, leg.speed, meas.euler_rad[2],
                                task.acceptance)
        elif self.runner is not None and self.runner.task is None \
                and self.landed_state == ON_GROUND:
            # A mission started at arming (chosen while disarmed): its first leg starts here too.
            self.runner.ref = (meas.pos_m[0], meas.pos_m[1], 0.0)

    def disarm(self, force: bool):
        if not self.armed:
            return True, ""
        if self.landed_state != ON_GROUND and not force:
            return False, "in the air (use force)"
        self._disarm("Disarmed")
        return True, ""

    def _disarm(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        self.armed = False
        self.source.on_disarm()
        self.failsafe_pending = None
        self.omega_cmd = ZERO4
        # A new flight starts from a new stream, never from this one's last setpoint.
        self.offboard.clear()
        if self._lockstep:
            self.fc.params.set(LOCKSTEP_PARAM, 0)     # a scripted flight's lockstep ends with it
        self.notify(severity, text)
        if self.runner is not None and self.runner.finished:
            self.runner = None
            self._enter_hold_ground()

    def _enter_hold_ground(self) -> None:
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.LOITER)
        self.task = None

    def _enter_hold(self, t, meas, main, sub) -> None:
        self.main_mode, self.sub_mode = main, sub
        self.runner = None
        point = self._ref_pos() or meas.pos_m
        self.task = Hold(point, meas.euler_rad[2])

    def _ref_pos(self):
        return tuple(self._sp.pos_m) if self._sp is not None and self._sp.mode == "position" else None

    def set_mode(self, main: int, sub: int):
        if self.meas is None:
            return False, "no HIL data yet"
        self.failsafe_pending = None     # the operator took over
        t, meas = self.meas.t, self.meas
        if main in (MainMode.POSCTL,) or (main == MainMode.AUTO and sub in (AutoSubMode.LOITER,
                                                                            AutoSubMode.READY)):
            self._enter_hold(t, meas, main, sub)
            return True, ""
        if main == MainMode.AUTO and sub == AutoSubMode.TAKEOFF:
            return self.takeoff(None)
        if main == MainMode.AUTO and sub == AutoSubMode.LAND:
            return self.land()
        if main == MainMode.AUTO and sub == AutoSubMode.RTL:
            return self.return_to_launch()
        if main == MainMode.AUTO and sub == AutoSubMode.MISSION:
            return self.start_mission(self.mission_seq)
        if main == MainMode.OFFBOARD:
            if not self._offboard_fresh(entering=True):
                return False, "Offboard denied: no setpoint stream"
            self.main_mode, self.sub_mode = int(MainMode.OFFBOARD), 0
            self.runner = None
            self.task = self._offboard_task()
            return True, ""
        return False, "mode needs RC input: not supported in SITL"

    def takeoff(self, alt_m):
        if self.meas is None:
            return False, "no HIL data yet"
        self.failsafe_pending = None
        alt = self.settings["takeoff_alt_m"] if alt_m is None or not math.isfinite(alt_m) else alt_m
        if alt <= AIRBORNE_ALT_M:
            return False, f"takeoff altitude must exceed {AIRBORNE_ALT_M} m"
        why = self._fence_refusal((math.nan, math.nan, alt))
        if why:
            return False, f"takeoff altitude outside the geofence: {why}"
        meas = self.meas
        start = self._ref_pos() or meas.pos_m
        start = (start[0], start[1], max(0.0, meas.pos_m[2]))
        self.runner = None
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.TAKEOFF)
        self.task = Takeoff(start, alt, meas.t, self.settings["climb_m_s"], meas.euler_rad[2])
        return True, ""

    def land(self):
        if self.meas is None:
            return False, "no HIL data yet"
        self.failsafe_pending = None
        meas = self.meas
        self.runner = None
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.LAND)
        start = self._ref_pos() or meas.pos_m
        self.task = Land((start[0], start[1], meas.pos_m[2]), meas.t, self.settings["land_m_s"],
                         meas.euler_rad[2])
        return True, ""

    def return_to_launch(self):
        if self.meas is None:
            return False, "no HIL data yet"
        self.failsafe_pending = None
        meas = self.meas
        p = meas.pos_m
        alt = max(p[2], self.settings["rtl_alt_m"])
        if self.fence is not None and self.fence.max_ver_m > 0.0:
            alt = min(alt, (1.0 - REARM_MARGIN) * self.fence.max_ver_m)   # return inside it
        flying = self.runner.seq if self.runner is not None and not self.runner.finished else None
        first = return_mode.mission_landing_start(self._rtl_type, self.mission_items, flying)
        self.runner = None
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.RTL)
        if first is not None and self._mission_landing(first, alt):
            return True, ""
        east, north, _ = self.home_enu_m
        self.task = Goto(p, (east, north, alt), meas.t, self.settings["cruise_m_s"],
                         meas.euler_rad[2], self.settings["acceptance_m"])
        return True, ""

    def _mission_landing(self, first: int, alt: float) -> bool:
        """Fly the mission's landing sequence from item ``first`` (``RTL_TYPE`` 1); False (and a
        WARNING) if the mission cannot be flown from here, the return then flies home."""
        try:
            items = resolve_positions(self.mission_items, self.home)
        except MissionItemError as exc:
            why = str(exc)
        else:
            why = self._mission_outside(items)
        if why:
            self.notify(mavlink.MAV_SEVERITY_WARNING, f"Return: no mission landing ({why}): home")
            return False
        self.mission_items = items
        self.task = None
        start = self._ref_pos() or self.meas.pos_m
        self.runner = MissionRunner(items, first, self.settings, self, start, self.notify, {},
                                    fast_forward=True, climb_alt_m=alt)
        self.notify(mavlink.MAV_SEVERITY_INFO, f"Return: mission landing from item {first}")
        return True

    def set_mission(self, items):
        if self.runner is not None and not self.runner.finished:
            return False, "mission running: pause it before replacing it"
        problem = mission_problem(items) or self._mission_outside(items)
        if problem:
            return False, problem
        self.mission_items = list(items)
        self.mission_seq = 0
        self.mission_jumps = {}      # DO_JUMP counts, kept across pauses (navigation/mission_runner.py)
        return True, ""

    def _mission_outside(self, items) -> str:
        """'' or the first item outside the geofence (those not yet resolved against home are
        judged when the mission starts)."""
        if self.fence is None:
            return ""
        for item in items:
            if item.pos_enu_m is not None:
                why = self.fence.outside(item.pos_enu_m)
                if why:
                    return f"item {item.seq} outside the geofence: {why}"
        return ""

    def start_mission(self, first_seq: int):
        if not self.mission_items:
            return False, "no mission uploaded"
        if not 0 <= first_seq < len(self.mission_items):
            return False, f"no mission item {first_seq}"
        if self.meas is None or self.home is None:
            return False, "no HIL data yet"
        try:
            self.mission_items = resolve_positions(self.mission_items, self.home)
        except MissionItemError as exc:
            return False, f"mission not feasible from home: {exc}"
        reason = self._mission_outside(self.mission_items)
        if reason:
            return False, reason
        self.mission_seq = first_seq
        self.failsafe_pending = None
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.MISSION)
        self.task = None
        start = self._ref_pos() or self.meas.pos_m
        if self.landed_state == ON_GROUND:
            start = (start[0], start[1], 0.0)
        self.runner = MissionRunner(self.mission_items, first_seq, self.settings, self, start,
                                    self.notify, self.mission_jumps)
        return True, ""

    def set_current_mission_item(self, seq: int):
        if not 0 <= seq < max(1, len(self.mission_items)):
            return False, f"no mission item {seq}"
        self.mission_seq = seq
        if self.runner is not None and self.meas is not None:
            self.runner.set_current(seq, self.meas.t, self.meas)
        else:
            self.listener.on_current(seq)
        return True, ""

    # The mission runner reports progress here; the listener (the mission service) is told.
    def on_current(self, seq: int) -> None:
        self.mission_seq = seq
        self.listener.on_current(seq)

    def on_reached(self, seq: int) -> None:
        self.listener.on_reached(seq)

    def on_complete(self) -> None:
        self.listener.on_complete()

    def on_set_home(self, pos_enu_m) -> None:
        """A mission's DO_SET_HOME: home moves to ``pos_enu_m`` (ENU m about the origin)."""
        east, north, up = pos_enu_m
        lat, lon, alt = frames.ned_to_geodetic(north, east, -up, *self.home)
        self.home_enu_m = (east, north, up)
        self._home_position = (lat, lon, alt, north, east, -up)
        self.notify(mavlink.MAV_SEVERITY_INFO,
                    f"Home position: {lat:.7f}, {lon:.7f}, {alt:.2f} m")

    # -- failsafes ----------------------------------------------------------------------------
    def _take_failsafe(self, t, meas) -> None:
        """The action a failsafe scheduled is due (``COM_FAIL_ACT_T`` after its trigger)."""
        action, _, reason = self.failsafe_pending
        self.failsafe_pending = None
        self.failsafe_action(action, reason, t, meas)

    def failsafe_action(self, action: str, reason: str, t, meas) -> None:
        """Take a failsafe ``action`` (``failsafe.py``'s names) now, saying why."""
        if action == "terminate":
            self._disarm(f"Failsafe: {reason}: flight terminated", mavlink.MAV_SEVERITY_CRITICAL)
            return
        if action == "land":
            self.land()
        elif action == "return":
            self.return_to_launch()
        elif action == "hold":
            self._enter_hold(t, meas, int(MainMode.AUTO), int(AutoSubMode.LOITER))
        if action != "none":
            self.notify(mavlink.MAV_SEVERITY_CRITICAL if action != "warn"
                        else mavlink.MAV_SEVERITY_WARNING, f"Failsafe: {reason}: {action}")

    def _watch_fence(self, t, meas) -> None:
        """Once per breach (until the vehicle is back well inside): ``GF_ACTION``."""
        fence = self.fence
        if self.fence_breached:
            if fence.well_inside(meas.pos_m):
                self.fence_breached = False
            return
        if fence.breached(meas.pos_m):
            self.fence_breached = True
            why = self.fence.outside(meas.pos_m)
            self.failsafe_action(self._gf_action, f"geofence breached, {why}", t, meas)

    def _fence_refusal(self, pos_enu_m) -> str:
        """Why a target at ``pos_enu_m`` is refused ('' if there is no fence or it is inside)."""
        return "" if self.fence is None else self.fence.outside(pos_enu_m)

    # -- offboard -----------------------------------------------------------------------------
    def _offboard_fresh(self, entering: bool = False) -> bool:
        """Is the offboard stream alive (wall clock, ``COM_OF_LOSS_T``)?"""
        return self.offboard.fresh(self.wall_now, self._of_loss_t, entering)

    def _offboard_task(self):
        target = self.offboard.newest_target()
        return AttitudeStream(target) if isinstance(target, AttitudeTarget) else \
            PositionStream(target)

    def _schedule(self, stamp: float, apply) -> tuple[bool, str]:
        return self.offboard.schedule(stamp, apply, self.meas.t, self.wall_now)

    def position_target(self, time_boot_ms, type_mask, pos_ned_m, vel_ned_m_s, acc_ned_m_s2,
                        yaw_rad, yaw_rate_rad_s):
        if self.meas is None:
            return False, "no HIL data yet"
        pos = frames.ned_to_enu(*pos_ned_m)
        if self.fence is not None:
            limit = self.fence.limit(pos)
            if limit:       # one text per limit: the service sends a repeated one once a second
                return False, f"outside the geofence ({limit})"
        vel = frames.ned_to_enu(*vel_ned_m_s)
        acc = frames.ned_to_enu(*acc_ned_m_s2)
        yaw = math.pi / 2 - yaw_rad if math.isfinite(yaw_rad) else math.nan
        rate = -yaw_rate_rad_s if math.isfinite(yaw_rate_rad_s) else math.nan
        stamp = self.offboard.stamp(time_boot_ms, self.meas.t)

        def apply(wall_received):
            # Ignored components are anchored to the state when the setpoint takes effect.
            self.offboard.position = PositionTarget.anchored(stamp, pos, vel, acc, yaw, rate,
                                                             self.meas, wall_received)
            if self.main_mode == MainMode.OFFBOARD:
                self.task = PositionStream(self.offboard.position)
        return self._schedule(stamp, apply)

    def attitude_target(self, time_boot_ms, type_mask, q_ned_frd, rates_frd_rad_s, thrust):
        if self.meas is None:
            return False, "no HIL data yet"
        euler_given = (None if q_ned_frd is None else
                       frames.euler_ned_frd_to_enu_flu(*frames.quat_to_euler(*q_ned_frd)))
        thrust_n = thrust * self.fc.airframe.u1_max if math.isfinite(thrust) else None
        stamp = self.offboard.stamp(time_boot_ms, self.meas.t)

        def apply(wall_received):
            euler = self.meas.euler_rad if euler_given is None else euler_given
            previous = self.offboard.attitude
            if previous is not None and self.main_mode == MainMode.OFFBOARD:
                hold_z = previous.hold_z
            else:
                ref = self._ref_pos()
                hold_z = ref[2] if ref is not None else self.meas.pos_m[2]
            self.offboard.attitude = AttitudeTarget(stamp, euler, thrust_n, hold_z, wall_received)
            if self.main_mode == MainMode.OFFBOARD:
                self.task = AttitudeStream(self.offboard.attitude)
        return self._schedule(stamp, apply)

    # -- home ---------------------------------------------------------------------------------
    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """Fix the local origin, and home there; done once, from the first HIL state."""
        self.home = (lat_deg, lon_deg, alt_m)
        self.home_enu_m = ZERO3
        self._home_position = (lat_deg, lon_deg, alt_m, 0.0, 0.0, 0.0)

    @property
    def home_position(self):
        """Home ``(lat_deg, lon_deg, alt_m AMSL, north_m, east_m, down_m)``, its local position
        about the origin :attr:`home`; None before the first HIL state."""
        return None if self.home is None else self._home_position
