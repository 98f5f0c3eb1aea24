"""COMMAND_LONG and COMMAND_INT -> COMMAND_ACK, PX4 semantics.

Supported (anything else: MAV_RESULT_UNSUPPORTED):

=============================== ============================================================
COMPONENT_ARM_DISARM (400)      p1 1 arm / 0 disarm, p2 21196 forces (skips the pre-arm checks,
                                or disarms in the air). Refusals: DENIED and the reason as
                                STATUSTEXT. Arming when armed (or disarming when disarmed) is
                                ACCEPTED without asking the vehicle.
DO_SET_MODE (176)               p1 must carry MAV_MODE_FLAG_CUSTOM_MODE_ENABLED (other base-mode
                                bits are ignored, as PX4 does), p2 PX4 main mode, p3 sub mode
                                (AUTO only; 0 for the others). What MAVSDK and QGroundControl send.
NAV_TAKEOFF (22)                p7 altitude: AMSL in COMMAND_LONG (PX4's meaning; NaN = the
                                vehicle's default); in COMMAND_INT z in its frame (GLOBAL(_INT)
                                AMSL, GLOBAL_RELATIVE_ALT(_INT) above home). Must end above home.
                                Yaw and position params are ignored: it climbs where it is.
NAV_LAND (21)                   Land where the vehicle is (position params ignored).
NAV_RETURN_TO_LAUNCH (20)       Return home and land.
MISSION_START (300)             p1 first item (integer); p2 (last item) is ignored: run to the end.
DO_SET_MISSION_CURRENT (224)    p1 item (-1: no change); also answered with MISSION_CURRENT.
SET_MESSAGE_INTERVAL (511)      p1 message id, p2 interval us (-1 off, 0 default).
REQUEST_MESSAGE (512)           p1 message id (p2 for MESSAGE_INTERVAL: the id asked about); the
                                message follows the ACK.
REQUEST_AUTOPILOT_CAPABILITIES  -> AUTOPILOT_VERSION after the ACK.
(520)
GET_HOME_POSITION (410)         -> HOME_POSITION after the ACK (TEMPORARILY_REJECTED before home).
=============================== ============================================================

Retransmissions: a GCS that missed our ACK re-sends the command with ``confirmation``
incremented. Such a repeat (same sender, command and parameters within ``repeat_window_s`` of
wall time) gets the first answer again without acting twice, so a retried takeoff does not
restart the climb. Queries (the last four rows) are simply answered again, since the GCS retries
them precisely because the answer was lost.
"""
from __future__ import annotations

import math
import struct
from typing import Callable, NamedTuple

from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.mission_protocol import MissionProtocol
from autopilot.services.statustext import StatusText
from autopilot.services.telemetry import Telemetry
from autopilot.services.vehicle_api import AutoSubMode, MainMode, Vehicle

__all__ = ["CommandService", "FORCE_MAGIC"]

FORCE_MAGIC = 21196.0
"""COMPONENT_ARM_DISARM param2 that forces arming or disarming."""

_M = mavlink
_QUERIES = frozenset({_M.MAV_CMD_SET_MESSAGE_INTERVAL, _M.MAV_CMD_REQUEST_MESSAGE,
                      _M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, _M.MAV_CMD_GET_HOME_POSITION})
_AMSL_FRAMES = frozenset({_M.MAV_FRAME_GLOBAL, _M.MAV_FRAME_GLOBAL_INT})
_RELATIVE_FRAMES = frozenset({_M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                              _M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
_PARAMS = struct.Struct("<7d")
_MAIN_MODES = frozenset(int(m) for m in MainMode)
_AUTO_SUB_MODES = frozenset(int(m) for m in AutoSubMode)


class _Command(NamedTuple):
    """A COMMAND_LONG or COMMAND_INT, normalised (x, y as floats; frame None for LONG)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int | None
    confirmation: int


class _Outcome(NamedTuple):
    result: int
    reason: str = ""                                   # sent as STATUSTEXT when not empty
    follow_up: "mavlink.MAVLink_message | None" = None  # sent after the ACK


def _integer(value: float, lo: int, hi: int) -> int | None:
    """``value`` as an int if it is an integer in ``[lo, hi]``, else None."""
    if math.isfinite(value) and value == int(value) and lo <= value <= hi:
        return int(value)
    return None


class CommandService:
    """Executes commands on the vehicle and acknowledges them.

    Parameters
    ----------
    vehicle : Vehicle
        Acts on arming, modes, takeoff, landing, RTL.
    send : callable
        ``send(msg)`` with a pymavlink message object.
    statustext : StatusText
        Where refusals are explained.
    telemetry : Telemetry
        For SET_MESSAGE_INTERVAL and the requested messages.
    mission : MissionProtocol
        For MISSION_START and DO_SET_MISSION_CURRENT.
    repeat_window_s : float
        Wall time within which a repeated command is answered from memory, s.
    """

    HANDLED = frozenset({"COMMAND_LONG", "COMMAND_INT"})
    """Message types :meth:`handle` takes."""

    def __init__(self, vehicle: Vehicle, send: Callable[[mavlink.MAVLink_message], None],
                 statustext: StatusText, telemetry: Telemetry, mission: MissionProtocol, *,
                 repeat_window_s: float = 3.0):
        self._vehicle = vehicle
        self._send = send
        self._text = statustext
        self._telemetry = telemetry
        self._mission = mission
        self._repeat_window_s = repeat_window_s
        self._recent: dict[tuple[int, int, int], tuple[tuple, int, float]] = {}
        self._handlers: dict[int, Callable[[_Command, int], _Outcome]] = {
            _M.MAV_CMD_COMPONENT_ARM_DISARM: self._arm_disarm,
            _M.MAV_CMD_DO_SET_MODE: self._set_mode,
            _M.MAV_CMD_NAV_TAKEOFF: self._takeoff,
            _M.MAV_CMD_NAV_LAND: lambda c, t: self._act("Land", self._vehicle.land()),
            _M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                lambda c, t: self._act("RTL", self._vehicle.return_to_launch()),
            _M.MAV_CMD_MISSION_START: self._mission_start,
            _M.MAV_CMD_DO_SET_MISSION_CURRENT: self._set_mission_current,
            _M.MAV_CMD_SET_MESSAGE_INTERVAL: self._set_message_interval,
            _M.MAV_CMD_REQUEST_MESSAGE: self._request_message,
            _M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                lambda c, t: self._telemetry_reply(_M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, t),
            _M.MAV_CMD_GET_HOME_POSITION:
                lambda c, t: self._telemetry_reply(_M.MAVLINK_MSG_ID_HOME_POSITION, t),
        }

    def handle(self, msg: mavlink.MAVLink_message, now_sim_us: int, now_wall_s: float) -> None:
        """Execute (or recognise as a repeat) one command addressed to us, and ACK it."""
        if msg.get_type() == "COMMAND_INT":
            cmd = _Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                         float(msg.x), float(msg.y), msg.z), msg.frame, 0)
        else:
            cmd = _Command(msg.command, (msg.param1, msg.param2, msg.param3, msg.param4,
                                         msg.param5, msg.param6, msg.param7),
                           None, msg.confirmation)
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        key = (*sender, cmd.command)
        # Compared as bytes: a repeat's NaN parameters must match too (NaN != NaN as floats).
        signature = (_PARAMS.pack(*cmd.params), cmd.frame)
        previous = self._recent.get(key)
        if (previous is not None and cmd.confirmation > 0 and cmd.command not in _QUERIES
                and previous[0] == signature
                and now_wall_s - previous[2] <= self._repeat_window_s):
            self._ack(cmd.command, previous[1], sender)
            return
        handler = self._handlers.get(cmd.command)
        outcome = handler(cmd, now_sim_us) if handler else _Outcome(_M.MAV_RESULT_UNSUPPORTED)
        self._remember(key, signature, outcome.result, now_wall_s)
        self._ack(cmd.command, outcome.result, sender)
        if outcome.reason:
            self._text(_M.MAV_SEVERITY_WARNING, outcome.reason)
        if outcome.follow_up is not None:
            self._send(outcome.follow_up)

    def _remember(self, key, signature, result: int, now_wall_s: float) -> None:
        horizon = now_wall_s - self._repeat_window_s
        self._recent = {k: v for k, v in self._recent.items() if v[2] >= horizon}
        self._recent[key] = (signature, result, now_wall_s)

    def _ack(self, command: int, result: int, sender: tuple[int, int]) -> None:
        self._send(_M.MAVLink_command_ack_message(command, result, 0, 0, sender[0], sender[1]))

    @staticmethod
    def _act(what: str, answer: tuple[bool, str]) -> _Outcome:
        """Outcome of a vehicle action: ACCEPTED, or DENIED with the vehicle's reason."""
        ok, reason = answer
        return _Outcome(_M.MAV_RESULT_ACCEPTED) if ok else _Outcome(
            _M.MAV_RESULT_DENIED, f"{what} denied: {reason}")

    # -- handlers (each returns an _Outcome) ------------------------------------------------------
    def _arm_disarm(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        p1, p2 = cmd.params[0], cmd.params[1]
        force = p2 == FORCE_MAGIC
        if p1 == 1.0:
            if self._vehicle.armed:
                return _Outcome(_M.MAV_RESULT_ACCEPTED)
            return self._act("Arming", self._vehicle.arm(force))
        if p1 == 0.0:
            if not self._vehicle.armed:
                return _Outcome(_M.MAV_RESULT_ACCEPTED)
            return self._act("Disarming", self._vehicle.disarm(force))
        return _Outcome(_M.MAV_RESULT_DENIED, f"Arm/disarm: param1 {p1:g} is neither 0 nor 1")

    def _set_mode(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        base, main, sub = cmd.params[0], cmd.params[1], cmd.params[2]
        flags = _integer(base, 0, 255)
        if flags is None or not flags & _M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return _Outcome(_M.MAV_RESULT_DENIED, "Set mode: only PX4 custom modes (p1 bit 0)")
        main_i, sub_i = _integer(main, 0, 255), _integer(sub, 0, 255)
        known = main_i in _MAIN_MODES and (
            sub_i in _AUTO_SUB_MODES if main_i == MainMode.AUTO else sub_i == 0)
        if not known:
            return _Outcome(_M.MAV_RESULT_DENIED, f"Set mode: unknown mode {main:g}/{sub:g}")
        if (self._vehicle.main_mode, self._vehicle.sub_mode) == (main_i, sub_i):
            return _Outcome(_M.MAV_RESULT_ACCEPTED)
        return self._act("Mode change", self._vehicle.set_mode(main_i, sub_i))

    def _takeoff(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        alt = cmd.params[6]
        if math.isnan(alt):
            return self._act("Takeoff", self._vehicle.takeoff(None))
        home = self._vehicle.home
        if home is None:
            return _Outcome(_M.MAV_RESULT_TEMPORARILY_REJECTED, "Takeoff: no home position yet")
        if cmd.frame is None or cmd.frame in _AMSL_FRAMES:
            rel = alt - home[2]
        elif cmd.frame in _RELATIVE_FRAMES:
            rel = alt
        else:
            return _Outcome(_M.MAV_RESULT_DENIED, f"Takeoff: frame {cmd.frame} unsupported")
        if not math.isfinite(rel) or rel <= 0.0:
            return _Outcome(_M.MAV_RESULT_DENIED,
                            f"Takeoff: altitude {rel:.1f} m above home (p7 is AMSL)")
        return self._act("Takeoff", self._vehicle.takeoff(rel))

    def _mission_start(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        first = _integer(cmd.params[0], 0, 0xFFFF)
        if first is None:
            return _Outcome(_M.MAV_RESULT_DENIED, f"Mission start: item {cmd.params[0]:g} invalid")
        return self._act("Mission start", self._mission.start(first))

    def _set_mission_current(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        if cmd.params[0] == -1.0:
            return _Outcome(_M.MAV_RESULT_ACCEPTED)
        seq = _integer(cmd.params[0], 0, 0xFFFF)
        if seq is None:
            return _Outcome(_M.MAV_RESULT_DENIED, f"Set current: item {cmd.params[0]:g} invalid")
        return self._act("Set current", self._mission.set_current(seq))

    def _set_message_interval(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        msg_id = _integer(cmd.params[0], 0, 2**24 - 1)
        interval = cmd.params[1]
        if msg_id is None or not math.isfinite(interval):
            return _Outcome(_M.MAV_RESULT_DENIED)
        return _Outcome(self._telemetry.set_interval(msg_id, round(interval), now_sim_us))

    def _request_message(self, cmd: _Command, now_sim_us: int) -> _Outcome:
        msg_id = _integer(cmd.params[0], 0, 2**24 - 1)
        if msg_id is None:
            return _Outcome(_M.MAV_RESULT_DENIED)
        result, msg = self._telemetry.request(msg_id, now_sim_us, cmd.params[1])
        return _Outcome(result, follow_up=msg)

    def _telemetry_reply(self, msg_id: int, now_sim_us: int) -> _Outcome:
        result, msg = self._telemetry.request(msg_id, now_sim_us)
        return _Outcome(result, follow_up=msg)
