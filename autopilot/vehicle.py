"""The vehicle: arming, modes, navigation and the flight controller behind one object.

This is what the ground-station services talk to (it implements
``autopilot.services.vehicle_api.Vehicle``) and what the daemon steps once per HIL state. It knows
nothing about sockets. Simulation time (the HIL state's stamp) drives control and navigation;
wall time is used only where a person or a ground station on the wall clock is involved: the
HIL-data freshness check, the offboard stream timeout and the pre-flight auto-disarm.

Modes follow PX4: POSCTL and AUTO.LOITER hold position, AUTO.TAKEOFF climbs to the take-off
altitude and then loiters, AUTO.LAND lands and disarms, AUTO.RTL climbs, flies home and lands,
AUTO.MISSION runs the uploaded mission, OFFBOARD follows the setpoint stream. Modes that need a
pilot's sticks (MANUAL, ALTCTL, STABILIZED, ACRO) are refused: there is no RC input in this SITL.
"""
from __future__ import annotations

import bisect
import math

from pymavlink.dialects.v20 import common as mavlink

from shared import frames
from .core_types import MeasuredState
from shared.protocol import LOCKSTEP_PARAM

from .parameters import ParamSpec
from .navigation.legs import elapsed_s
from .navigation.mission import MissionItemError, resolve_positions
from .navigation.mission_runner import MissionRunner
from .navigation.navigator import AttitudeStream, Hold, Land, PositionStream, Takeoff, Goto
from .navigation.offboard import MAX_EXTRAPOLATION_S, AttitudeTarget, PositionTarget
from .services.vehicle_api import AutoSubMode, MainMode, StateSnapshot, TargetSnapshot

__all__ = ["SimVehicle", "LOCKSTEP_SPEC"]

ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
LANDING = mavlink.MAV_LANDED_STATE_LANDING
NAN3 = (math.nan, math.nan, math.nan)
ZERO4 = (0.0, 0.0, 0.0, 0.0)
GROUND_IDLE_ALT_M = 0.1      # a reference below this over a landed vehicle means "stay down"
AIRBORNE_ALT_M = 0.3         # above this the vehicle counts as in the air
MAX_PENDING_SETPOINTS = 1000  # future-stamped offboard setpoints held at once (1 s at 1 kHz)
STAMP_TOLERANCE_S = 1e-6      # a ms stamp and a us clock compare equal within rounding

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


class SimVehicle:
    """The autopilot's vehicle model of the world.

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
        self.settings = settings
        self.notify = notify
        self.listener = _Listener()
        self.mission_items = []
        self.mission_seq = 0
        self.home = None
        self.lockstep_breaks = 0
        self._lockstep = False
        if LOCKSTEP_PARAM in controller.params:
            self._lockstep = bool(controller.params.get(LOCKSTEP_PARAM))
            controller.params.subscribe(self._on_param)
        self.reset()

    # -- state -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to power-on: disarmed, landed, no task (also when the simulator restarts)."""
        self.armed = False
        self.main_mode, self.sub_mode = int(MainMode.POSCTL), 0
        self.landed_state = ON_GROUND
        self.task = None
        self.runner = None
        self.meas = None
        self._snapshot = None
        self._sp = None
        self._t_us = 0
        self.omega_cmd = ZERO4
        self.idle = True
        self.last_hil_wall = -math.inf
        self.armed_wall = 0.0
        self.armed_t = 0.0
        self.offboard_pos = None
        self.offboard_att = None
        self._pending = []   # future-stamped setpoints: (stamp s, arrival no., apply, wall received)
        self._arrivals = 0
        self._horizon = -math.inf   # newest stamp of this stream's setpoints, s
        self.last_setpoint_wall = -math.inf
        self._land_since = None
        self.wall_now = 0.0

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
        return ""

    def state(self):
        snap = self._snapshot
        if snap is None:
            return None
        t_us, qw, qx, qy, qz, p, q, r, lat, lon, alt_mm, vn, ve, vd, n, e, d = snap
        euler = frames.quat_to_euler(qw, qx, qy, qz)
        return StateSnapshot(t_us, (n, e, d), (vn, ve, vd), (qw, qx, qy, qz), euler, (p, q, r),
                             lat * 1e-7, lon * 1e-7, alt_mm * 1e-3)

    def targets(self):
        sp = self._sp
        if sp is None:
            return None
        fc = self.fc
        phi_d, theta_d, psi_d = fc.attitude_target
        roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(phi_d, theta_d, psi_d)
        q = frames.euler_to_quat(roll, pitch, yaw)
        thrust = fc.thrust_n / self.fc.vehicle.u1_max if self.armed else 0.0
        if sp.mode == "position":
            pos = frames.enu_to_ned(*sp.pos_m)
            vel = frames.enu_to_ned(*sp.vel_m_s)
            acc = frames.enu_to_ned(*sp.acc_m_s2)
            yaw_ref = frames.wrap_pi(math.pi / 2 - sp.yaw_rad)
            rate = -sp.yaw_rate_rad_s
        else:
            pos = (math.nan, math.nan, -sp.pos_m[2])
            vel = acc = NAN3
            yaw_ref, rate = yaw, math.nan
        return TargetSnapshot(self._t_us, pos, vel, acc, yaw_ref, rate, q, NAN3, thrust)

    def dist_estimate(self):
        return tuple(self.fc.dist_estimate)

    def rotor_speed_cmd(self):
        return tuple(self.omega_cmd)

    # -- offboard lockstep ---------------------------------------------------------------------
    def _on_param(self, name: str, value) -> None:
        if name == LOCKSTEP_PARAM:
            self._lockstep = bool(value)

    def holds_step(self, time_usec: int) -> bool:
        """Must the state stamped ``time_usec`` wait for the offboard stream?

        With ``COM_OF_LOCKSTEP`` on, in OFFBOARD: until a setpoint stamped at or after that
        time has arrived. A ground station's stream is in stamp order, so every setpoint this
        step needs is then in hand, and the step is the same however late the stream runs.
        """
        return (self._lockstep and self.main_mode == MainMode.OFFBOARD
                and time_usec * 1e-6 > self._horizon + STAMP_TOLERANCE_S)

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
        """One control step for the HIL state ``meas``; returns the rotor commands (rad/s)."""
        self.meas, self._snapshot, self._t_us = meas, snapshot, snapshot[0]
        self.wall_now = self.last_hil_wall = wall_now
        if self._pending and self._pending[0][0] <= meas.t + STAMP_TOLERANCE_S:
            self._activate_due(meas.t)
        if self.home is None or not self.armed:
            # Navigation waits for arming, as PX4's does: a mission or take-off chosen while
            # disarmed neither progresses nor runs its clock until then (see arm).
            self._sp = None
            self.omega_cmd = ZERO4
            return ZERO4
        t = meas.t
        task = self._current_task(t, meas, wall_now)
        sp = self._sp = task.setpoint(t, meas) if task is not None else None
        if sp is None:
            self.omega_cmd = ZERO4
            return ZERO4
        self._update_landed_state(t, meas, sp, wall_now)
        if not self.armed:
            return ZERO4
        if self.landed_state == ON_GROUND and sp.pos_m[2] < GROUND_IDLE_ALT_M:
            # Armed on the ground with nothing to climb to: spin at idle without running the
            # controller, so the flight starts from the same state however long the vehicle waited.
            self.idle = True
            self.omega_cmd = self._idle_cmd
            return self.omega_cmd
        if self.idle:
            self.fc.reset()     # leaving the ground: start from clean filters, however long we idled
            self.idle = False
        self.omega_cmd = self.fc.step(meas, sp)
        return self.omega_cmd

    def finish_step(self) -> None:
        """What the last step left for after the answer (``FlightController.finish_step``)."""
        self.fc.finish_step()

    def _current_task(self, t, meas, wall_now):
        if self.main_mode == MainMode.OFFBOARD and not self._lockstep:
            # Under the offboard lockstep the stream cannot fall behind (the step waits for it):
            # judging it on the wall clock would make a slowed autopilot drop a stream that is
            # on time, and the flight depend on the machine's load.
            if not self._offboard_fresh():
                self.notify(mavlink.MAV_SEVERITY_WARNING, "Offboard setpoints lost: holding")
                self._enter_hold(t, meas, int(MainMode.AUTO), int(AutoSubMode.LOITER))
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
        z, vz = meas.pos_m[2], meas.vel_m_s[2]
        if self.landed_state == ON_GROUND:
            if sp.pos_m[2] >= GROUND_IDLE_ALT_M:
                self.landed_state = TAKEOFF
            elif (wall_now - self.armed_wall > self.settings["preflight_disarm_s"]
                  and elapsed_s(t, self.armed_t) > self.settings["preflight_disarm_s"]):
                # On both clocks: a person who armed and walked away is caught on the wall
                # clock at any speed-up, and a script on a slowed machine, whose take-off comes
                # a second of simulation time after arming, is not disarmed by the load.
                self._disarm("Disarmed: no takeoff")
        elif self.landed_state == TAKEOFF and z > AIRBORNE_ALT_M:
            self.landed_state = IN_AIR
        elif self.landed_state in (IN_AIR, TAKEOFF) and isinstance(self._task_now(), Land):
            self.landed_state = LANDING
        if self.landed_state == LANDING:
            # Land detector: low, not moving vertically, for a while (simulation time).
            if z < 0.15 and abs(vz) < 0.25:
                if self._land_since is None:
                    self._land_since = t
                elif elapsed_s(t, self._land_since) > self.settings["land_detect_s"]:
                    self.landed_state = ON_GROUND
                    self._land_since = None
                    if self.runner is not None:
                        self.runner.on_landed()
                    self._disarm("Landed: disarmed")
            else:
                self._land_since = None

    def _task_now(self):
        return self.runner.task if self.runner is not None else self.task

    @property
    def _idle_cmd(self):
        v = self.fc.vehicle
        w = math.sqrt(v.u1_min / (4.0 * v.k_f))     # idle: the minimum total thrust of Table A1
        return (w, w, w, w)

    # -- actions (services call these) --------------------------------------------------------
    def arm(self, force: bool):
        if self.armed:
            return True, ""
        reason = self.prearm_reason()
        if reason and not force:
            return False, f"Arming denied: {reason}"
        if self.meas is None:
            return False, "Arming denied: no HIL data from the simulator"
        self.armed = True
        self.armed_wall = self.wall_now
        self.armed_t = self.meas.t
        self.fc.reset()
        # A mission, take-off, landing or return chosen while disarmed starts now, so the
        # flight does not depend on how long the vehicle waited to be armed.
        if self.runner is not None:
            self.start_mission(self.mission_seq)
        elif isinstance(self.task, Goto):
            self.task.start_at(self.meas.t)
        self.landed_state = ON_GROUND if self.meas.pos_m[2] < AIRBORNE_ALT_M else IN_AIR
        self.notify(mavlink.MAV_SEVERITY_INFO, "Armed")
        return True, ""

    def disarm(self, force: bool):
        if not self.armed:
            return True, ""
        if self.landed_state != ON_GROUND and not force:
            return False, "Disarming denied: in the air (use force)"
        self._disarm("Disarmed")
        return True, ""

    def _disarm(self, text: str) -> None:
        self.armed = False
        self.omega_cmd = ZERO4
        # A new flight starts from a new stream, never from this one's last setpoint.
        self.offboard_pos = self.offboard_att = None
        self._pending.clear()
        self._horizon = -math.inf
        if self._lockstep:
            self.fc.params.set(LOCKSTEP_PARAM, 0)     # a scripted flight's lockstep ends with it
        self.notify(mavlink.MAV_SEVERITY_INFO, text)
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
        alt = self.settings["takeoff_alt_m"] if alt_m is None or not math.isfinite(alt_m) else alt_m
        if alt <= AIRBORNE_ALT_M:
            return False, f"takeoff altitude must exceed {AIRBORNE_ALT_M} m"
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
        meas = self.meas
        self.runner = None
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.RTL)
        p = meas.pos_m
        alt = max(p[2], self.settings["rtl_alt_m"])
        self.task = Goto(p, (0.0, 0.0, alt), meas.t, self.settings["cruise_m_s"],
                         meas.euler_rad[2], self.settings["acceptance_m"])
        return True, ""

    def set_mission(self, items):
        if self.runner is not None and not self.runner.finished:
            return False, "mission running: pause it before replacing it"
        self.mission_items = list(items)
        self.mission_seq = 0
        return True, ""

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
        self.mission_seq = first_seq
        self.main_mode, self.sub_mode = int(MainMode.AUTO), int(AutoSubMode.MISSION)
        self.task = None
        start = self._ref_pos() or self.meas.pos_m
        if self.landed_state == ON_GROUND:
            start = (start[0], start[1], 0.0)
        self.runner = MissionRunner(self.mission_items, first_seq, self.settings, self, start)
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

    # -- offboard -----------------------------------------------------------------------------
    def _offboard_fresh(self, entering: bool = False) -> bool:
        """Is the offboard stream alive (wall clock, ``offboard_timeout_s``)?

        Staying in OFFBOARD: a setpoint is in force and one arrived (queued ones count) within the
        timeout. Entering it: the setpoint in force itself arrived within the timeout, so a
        vehicle never flies off towards a target left over from an earlier stream.
        """
        pos, att = self.offboard_pos, self.offboard_att
        if pos is None and att is None:
            return False
        if entering:
            heard = max(tg.wall_received for tg in (pos, att) if tg is not None)
        else:
            heard = self.last_setpoint_wall
        return self.wall_now - heard < self.settings["offboard_timeout_s"]

    def _offboard_task(self):
        pos, att = self.offboard_pos, self.offboard_att
        if att is not None and (pos is None or att.wall_received >= pos.wall_received):
            return AttitudeStream(att)
        return PositionStream(pos)

    def _stamp(self, time_boot_ms: int) -> float:
        """The simulation time a setpoint is meant for: its stamp, or now for 0 and for a stamp
        more than MAX_EXTRAPOLATION_S away from our clock (a sender on its own clock, such as
        MAVSDK, which stamps with its own uptime)."""
        t = time_boot_ms / 1000.0
        if time_boot_ms <= 0 or abs(t - self.meas.t) > MAX_EXTRAPOLATION_S:
            return self.meas.t
        return t

    def _schedule(self, stamp: float, apply) -> tuple[bool, str]:
        """Apply a setpoint now, or at its stamp if that lies ahead (within MAX_EXTRAPOLATION_S).

        A stamp ahead of the simulation is the time the sender means the setpoint for: queued,
        it takes effect in the first step at or after that time. A sender that keeps ahead of a
        faster-than-real-time simulation thus gives the same flight at any speed.
        """
        if stamp <= self.meas.t + STAMP_TOLERANCE_S:
            self.last_setpoint_wall = self.wall_now
            self._horizon = max(self._horizon, stamp)
            apply(self.wall_now)
            return True, ""
        pending = self._pending
        i = bisect.bisect_left(pending, (stamp,))
        if i < len(pending) and abs(pending[i][0] - stamp) <= STAMP_TOLERANCE_S:
            del pending[i]          # a resend for the same time replaces the one queued
        elif len(pending) >= MAX_PENDING_SETPOINTS:
            return False, f"{MAX_PENDING_SETPOINTS} setpoints already queued ahead of time"
        self.last_setpoint_wall = self.wall_now
        self._horizon = max(self._horizon, stamp)
        self._arrivals += 1
        bisect.insort(pending, (stamp, self._arrivals, apply, self.wall_now))
        return True, ""

    def _activate_due(self, t: float) -> None:
        pending = self._pending
        while pending and pending[0][0] <= t + STAMP_TOLERANCE_S:
            _, _, apply, wall_received = pending.pop(0)
            apply(wall_received)

    def position_target(self, time_boot_ms, type_mask, pos_ned_m, vel_ned_m_s, acc_ned_m_s2,
                        yaw_rad, yaw_rate_rad_s):
        if self.meas is None:
            return False, "no HIL data yet"
        pos = frames.ned_to_enu(*pos_ned_m)
        vel = frames.ned_to_enu(*vel_ned_m_s)
        acc = frames.ned_to_enu(*acc_ned_m_s2)
        yaw = math.pi / 2 - yaw_rad if math.isfinite(yaw_rad) else math.nan
        rate = -yaw_rate_rad_s if math.isfinite(yaw_rate_rad_s) else math.nan
        stamp = self._stamp(time_boot_ms)

        def apply(wall_received):
            # Ignored components are anchored to the state when the setpoint takes effect.
            self.offboard_pos = PositionTarget.anchored(stamp, pos, vel, acc, yaw, rate,
                                                        self.meas, wall_received)
            if self.main_mode == MainMode.OFFBOARD:
                self.task = PositionStream(self.offboard_pos)
        return self._schedule(stamp, apply)

    def attitude_target(self, time_boot_ms, type_mask, q_ned_frd, rates_frd_rad_s, thrust):
        if self.meas is None:
            return False, "no HIL data yet"
        euler_given = (None if q_ned_frd is None else
                       frames.euler_ned_frd_to_enu_flu(*frames.quat_to_euler(*q_ned_frd)))
        thrust_n = thrust * self.fc.vehicle.u1_max if math.isfinite(thrust) else None
        stamp = self._stamp(time_boot_ms)

        def apply(wall_received):
            euler = self.meas.euler_rad if euler_given is None else euler_given
            previous = self.offboard_att
            if previous is not None and self.main_mode == MainMode.OFFBOARD:
                hold_z = previous.hold_z
            else:
                ref = self._ref_pos()
                hold_z = ref[2] if ref is not None else self.meas.pos_m[2]
            self.offboard_att = AttitudeTarget(stamp, euler, thrust_n, hold_z, wall_received)
            if self.main_mode == MainMode.OFFBOARD:
                self.task = AttitudeStream(self.offboard_att)
        return self._schedule(stamp, apply)

    # -- home ---------------------------------------------------------------------------------
    def set_home(self, lat_deg: float, lon_deg: float, alt_m: float) -> None:
        """Fix home (the local origin); done once, from the first HIL state."""
        self.home = (lat_deg, lon_deg, alt_m)
