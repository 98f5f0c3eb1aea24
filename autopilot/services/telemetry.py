"""Telemetry streams in simulation time, and the builders of each message from the vehicle.

:class:`Telemetry` schedules one stream per message id, each with an interval in microseconds of
simulation time, so a log replays the same rates whatever the speed-up. Defaults suit a 1 kHz
SITL (see :data:`DEFAULT_INTERVALS_US`); SET_MESSAGE_INTERVAL changes a stream (-1 disables it, 0
restores the default) and REQUEST_MESSAGE sends one message now (:meth:`Telemetry.request`).
The scheduler runs every control step, so its "nothing due" path is one chained comparison.
A stream falling behind (a poll later than its due time) sends once and resynchronises rather
than bursting; simulation time going backwards (a restarted simulator) restarts every stream.

:class:`MessageBuilders` turns the vehicle's snapshots (NED/FRD, SI) into MAVLink units. State
messages carry the state's own timestamp; every time field is simulation time since the
simulator started (``docs/contracts.md``). SYSTEM_TIME's ``time_unix_usec`` is 0: the autopilot
has no Unix clock, only simulation time.
"""
from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.vehicle_api import Vehicle
from dobc_sitl_shared import frames
from dobc_sitl_shared.arrays import DIST_EST_ARRAY_ID, DIST_EST_NAME

__all__ = ["Telemetry", "MessageBuilders", "DEFAULT_INTERVALS_US", "CAPABILITIES", "Builder"]

Builder = Callable[[int], "mavlink.MAVLink_message | None"]
"""``builder(now_sim_us) -> message``, or ``None`` while the data does not exist yet."""

_M = mavlink
DEFAULT_INTERVALS_US: dict[int, int] = {
    _M.MAVLINK_MSG_ID_ATTITUDE: 20_000,
    _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 100_000,
    _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 20_000,
    _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 100_000,
    _M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 20_000,
    _M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 20_000,
    _M.MAVLINK_MSG_ID_SYS_STATUS: 500_000,
    _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 500_000,
    _M.MAVLINK_MSG_ID_HOME_POSITION: 2_000_000,
    _M.MAVLINK_MSG_ID_SYSTEM_TIME: 1_000_000,
    _M.MAVLINK_MSG_ID_MISSION_CURRENT: 1_000_000,
    _M.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY: 20_000,          # DIST_EST
    _M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 10_000,
    _M.MAVLINK_MSG_ID_ODOMETRY: 20_000,                   # the estimate, imu rung only
    _M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: -1,              # on request only
}
"""Default stream intervals, us of simulation time (-1: only on request)."""

CAPABILITIES = (
    _M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT            # legacy MISSION_ITEM accepted and served
    | _M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT            # float parameters as REAL32
    | _M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | _M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | _M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE  # integer parameters, PX4 style
    | _M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | _M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | _M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
"""AUTOPILOT_VERSION.capabilities: what the services implement, nothing more (no fence, rally,
FTP, terrain, global position targets)."""

# SYS_STATUS bits. The "sensors" are the simulator's HIL state (attitude, rates, position): present
# and enabled always, healthy while it arrives. The control functions are present always and
# enabled while armed. MAVSDK reads GPS for position health and PREARM_CHECK for "armable".
_SENSORS = (_M.MAV_SYS_STATUS_SENSOR_3D_GYRO | _M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | _M.MAV_SYS_STATUS_SENSOR_3D_MAG | _M.MAV_SYS_STATUS_SENSOR_GPS
            | _M.MAV_SYS_STATUS_AHRS)
_CONTROL = (_M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | _M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | _M.MAV_SYS_STATUS_SENSOR_YAW_POSITION
            | _M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
            | _M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | _M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
_PREARM = _M.MAV_SYS_STATUS_PREARM_CHECK

_POS_IGNORE = (_M.POSITION_TARGET_TYPEMASK_X_IGNORE, _M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
               _M.POSITION_TARGET_TYPEMASK_Z_IGNORE, _M.POSITION_TARGET_TYPEMASK_VX_IGNORE,
               _M.POSITION_TARGET_TYPEMASK_VY_IGNORE, _M.POSITION_TARGET_TYPEMASK_VZ_IGNORE,
               _M.POSITION_TARGET_TYPEMASK_AX_IGNORE, _M.POSITION_TARGET_TYPEMASK_AY_IGNORE,
               _M.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
_RATE_IGNORE = (_M.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE,
                _M.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
                _M.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
_DEBUG_ARRAY_LEN = 58
_ACTUATOR_LEN = 32
_DIST_EST_NAME = DIST_EST_NAME.encode()
_NAN_21 = [math.nan] * 21


def _ms(time_usec: int) -> int:
    """time_boot_ms (uint32, wraps after 49.7 days) from a time in us."""
    return (time_usec // 1000) & 0xFFFFFFFF


def _int16(value: float) -> int:
    return max(-32768, min(32767, round(value)))


class MessageBuilders:
    """Builds each telemetry message from the vehicle's current snapshots.

    Parameters
    ----------
    vehicle : Vehicle
        The source of state, targets and status.
    flight_sw_version : tuple of 3 int
        ``(major, minor, patch)`` reported in AUTOPILOT_VERSION.
    uid : int
        AUTOPILOT_VERSION.uid: distinguishes instances (e.g. 1000 + instance number).
    """

    def __init__(self, vehicle: Vehicle, flight_sw_version: tuple[int, int, int] = (0, 1, 0),
                 uid: int = 0):
        self._v = vehicle
        major, minor, patch = flight_sw_version
        self._sw_version = (major << 24 | minor << 16 | patch << 8
                            | _M.FIRMWARE_VERSION_TYPE_OFFICIAL)
        self._uid = uid

    def builders(self) -> dict[int, Builder]:
        """Builder of every message id in :data:`DEFAULT_INTERVALS_US` except MISSION_CURRENT."""
        return {
            _M.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            _M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            _M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            _M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            _M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self.position_target_local_ned,
            _M.MAVLINK_MSG_ID_ATTITUDE_TARGET: self.attitude_target,
            _M.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            _M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            _M.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            _M.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            _M.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY: self.dist_est,
            _M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: self.actuator_output_status,
            _M.MAVLINK_MSG_ID_ODOMETRY: self.odometry,
            _M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.autopilot_version,
        }

    def attitude(self, now_sim_us: int):
        """ATTITUDE: Euler angles of FRD in NED, rad; body rates, rad/s."""
        s = self._v.state()
        if s is None:
            return None
        return _M.MAVLink_attitude_message(_ms(s.time_usec), *s.euler_ned_frd_rad,
                                           *s.rates_frd_rad_s)

    def attitude_quaternion(self, now_sim_us: int):
        """ATTITUDE_QUATERNION: q = (w, x, y, z) of FRD in NED; body rates, rad/s."""
        s = self._v.state()
        if s is None:
            return None
        return _M.MAVLink_attitude_quaternion_message(_ms(s.time_usec), *s.q_ned_frd,
                                                      *s.rates_frd_rad_s, [0.0, 0.0, 0.0, 0.0])

    def local_position_ned(self, now_sim_us: int):
        """LOCAL_POSITION_NED: position about home and velocity, NED, m and m/s."""
        s = self._v.state()
        if s is None:
            return None
        return _M.MAVLink_local_position_ned_message(_ms(s.time_usec), *s.pos_ned_m, *s.vel_ned_m_s)

    def global_position_int(self, now_sim_us: int):
        """GLOBAL_POSITION_INT: degE7, mm (AMSL and above home), cm/s NED, heading cdeg."""
        s, home = self._v.state(), self._v.home
        if s is None or home is None:
            return None
        vn, ve, vd = s.vel_ned_m_s
        heading_cdeg = round(math.degrees(s.euler_ned_frd_rad[2]) * 100.0) % 36000
        return _M.MAVLink_global_position_int_message(
            _ms(s.time_usec), round(s.lat_deg * 1e7), round(s.lon_deg * 1e7), round(s.alt_m * 1e3),
            round((s.alt_m - home[2]) * 1e3), _int16(vn * 100.0), _int16(ve * 100.0),
            _int16(vd * 100.0), heading_cdeg)

    def position_target_local_ned(self, now_sim_us: int):
        """POSITION_TARGET_LOCAL_NED: the controller's reference; NaN components flagged ignored."""
        t = self._v.targets()
        if t is None:
            return None
        values = (*t.pos_ned_m, *t.vel_ned_m_s, *t.acc_ned_m_s2)
        mask = 0
        for bit, value in zip(_POS_IGNORE, values):
            if math.isnan(value):
                mask |= bit
        if math.isnan(t.yaw_rad):
            mask |= _M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
        if math.isnan(t.yaw_rate_rad_s):
            mask |= _M.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
        return _M.MAVLink_position_target_local_ned_message(
            _ms(t.time_usec), _M.MAV_FRAME_LOCAL_NED, mask, *values, t.yaw_rad, t.yaw_rate_rad_s)

    def attitude_target(self, now_sim_us: int):
        """ATTITUDE_TARGET: attitude reference (FRD in NED), body rates, thrust in [0, 1]."""
        t = self._v.targets()
        if t is None:
            return None
        mask = 0
        for bit, value in zip(_RATE_IGNORE, t.rates_frd_rad_s):
            if math.isnan(value):
                mask |= bit
        if math.isnan(t.thrust):
            mask |= _M.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
        if any(math.isnan(c) for c in t.q_ned_frd):
            mask |= _M.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
        return _M.MAVLink_attitude_target_message(_ms(t.time_usec), mask, list(t.q_ned_frd),
                                                  *t.rates_frd_rad_s, t.thrust)

    def sys_status(self, now_sim_us: int):
        """SYS_STATUS: HIL-state "sensors", control functions, pre-arm check; no battery."""
        v = self._v
        present = _SENSORS | _CONTROL | _PREARM
        enabled = _SENSORS | _PREARM | (_CONTROL if v.armed else 0)
        health = ((_SENSORS if v.has_hil_data else 0) | _CONTROL
                  | (_PREARM if v.armed or v.prearm_ok else 0))   # always healthy when armed
        return _M.MAVLink_sys_status_message(present, enabled, health, 0, 0xFFFF, -1, -1,
                                             0, 0, 0, 0, 0, 0, 0, 0, 0)

    def extended_sys_state(self, now_sim_us: int):
        """EXTENDED_SYS_STATE: not a VTOL; the vehicle's landed state."""
        return _M.MAVLink_extended_sys_state_message(_M.MAV_VTOL_STATE_UNDEFINED,
                                                     self._v.landed_state)

    def home_position(self, now_sim_us: int):
        """HOME_POSITION: home, and its local x, y, z about the origin (0 until a DO_SET_HOME)."""
        home = self._v.home_position
        if home is None:
            return None
        lat, lon, alt, north, east, down = home
        return _M.MAVLink_home_position_message(
            round(lat * 1e7), round(lon * 1e7), round(alt * 1e3), north, east, down,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, now_sim_us)

    def system_time(self, now_sim_us: int):
        """SYSTEM_TIME: simulation time; no Unix time (0)."""
        return _M.MAVLink_system_time_message(0, _ms(now_sim_us))

    def dist_est(self, now_sim_us: int):
        """DEBUG_FLOAT_ARRAY 'DIST_EST' (array_id 2): [d_phi, d_theta, d_psi] estimates, N m, then
        the force observer's [d_x, d_y], N (``dobc_sitl_shared/arrays.py``)."""
        data = [*self._v.dist_estimate(), *self._v.force_estimate(),
                *([0.0] * (_DEBUG_ARRAY_LEN - 5))]
        return _M.MAVLink_debug_float_array_message(now_sim_us, _DIST_EST_NAME,
                                                    DIST_EST_ARRAY_ID, data)

    def odometry(self, now_sim_us: int):
        """ODOMETRY: the estimator's state on the imu rung (``EST_TYPE`` 1 or 2), as PX4 sends
        it: position about home in LOCAL_NED, attitude of BODY_FRD, velocity in BODY_FRD, body
        rates; no covariance (NaN); ``estimator_type`` AUTOPILOT. None on the paper rung, where
        the state is the simulator's (ATTITUDE and LOCAL_POSITION_NED carry it)."""
        source = getattr(self._v, "source", None)
        s = self._v.state()
        if s is None or source is None or source.uses_truth:
            return None
        q = s.q_ned_frd
        vel = frames.world_to_body(*q, *s.vel_ned_m_s)
        return _M.MAVLink_odometry_message(
            s.time_usec, _M.MAV_FRAME_LOCAL_NED, _M.MAV_FRAME_BODY_FRD, *s.pos_ned_m, list(q),
            *vel, *s.rates_frd_rad_s, _NAN_21, _NAN_21, 0, _M.MAV_ESTIMATOR_TYPE_AUTOPILOT, 100)

    def actuator_output_status(self, now_sim_us: int):
        """ACTUATOR_OUTPUT_STATUS: commanded rotor speeds 1..4, rad/s."""
        data = [*self._v.rotor_speed_cmd(), *([0.0] * (_ACTUATOR_LEN - 4))]
        return _M.MAVLink_actuator_output_status_message(now_sim_us, 4, data)

    def autopilot_version(self, now_sim_us: int):
        """AUTOPILOT_VERSION with the honest :data:`CAPABILITIES`."""
        zeros8 = [0] * 8
        return _M.MAVLink_autopilot_version_message(CAPABILITIES, self._sw_version, 0, 0, 0, zeros8,
                                                    zeros8, zeros8, 0, 0, self._uid, [0] * 18)


class _Stream:
    __slots__ = ("msg_id", "build", "default_us", "interval_us", "next_us")

    def __init__(self, msg_id: int, build: Builder, default_us: int):
        self.msg_id, self.build, self.default_us = msg_id, build, default_us
        self.interval_us, self.next_us = default_us, 0


class Telemetry:
    """Scheduler of message streams in simulation time.

    Parameters
    ----------
    send : callable
        ``send(msg)`` with a pymavlink message object.
    builders : dict
        ``{message id: builder}``; every id here is requestable.
    default_intervals_us : dict
        ``{message id: interval}``, us; -1 (or absent): not streamed unless asked.
    """

    def __init__(self, send: Callable[[mavlink.MAVLink_message], None],
                 builders: dict[int, Builder],
                 default_intervals_us: dict[int, int] = DEFAULT_INTERVALS_US):
        self._send = send
        self._streams = {i: _Stream(i, b, default_intervals_us.get(i, -1))
                         for i, b in builders.items()}
        self._active: list[_Stream] = [s for s in self._streams.values() if s.interval_us > 0]
        self._next_due_us = -math.inf      # first poll sends every stream
        self._floor_us = -math.inf

    def interval_us(self, msg_id: int) -> int:
        """Current interval of ``msg_id``, us (-1 disabled, 0 unknown message)."""
        stream = self._streams.get(msg_id)
        return 0 if stream is None else stream.interval_us

    def poll(self, now_sim_us: int) -> None:
        """Send every message due at simulation time ``now_sim_us``, us."""
        if self._floor_us <= now_sim_us < self._next_due_us:
            return
        if now_sim_us < self._floor_us:        # time went backwards: a new simulation
            for stream in self._active:
                stream.next_us = now_sim_us
        next_due, shortest = math.inf, math.inf
        for stream in self._active:
            if now_sim_us >= stream.next_us:
                msg = stream.build(now_sim_us)
                if msg is not None:
                    self._send(msg)
                stream.next_us += stream.interval_us
                if stream.next_us <= now_sim_us:       # behind (first poll, slow caller): resync
                    stream.next_us = now_sim_us + stream.interval_us
            next_due = min(next_due, stream.next_us)
            shortest = min(shortest, stream.interval_us)
        # Every stream's next time lies within one interval of now, so a poll earlier than
        # next_due - shortest can only mean the clock went backwards.
        self._next_due_us, self._floor_us = next_due, next_due - shortest

    def restart_phase(self, now_sim_us: int) -> None:
        """Start every stream's schedule afresh at ``now_sim_us`` (done at arming).

        Each stream then samples the flight at arming + n intervals: two flights of the same
        seed give the same telemetry samples, however long each waited on the ground.
        """
        for stream in self._active:
            stream.next_us = now_sim_us
        self._next_due_us, self._floor_us = now_sim_us, -math.inf

    def set_interval(self, msg_id: int, interval_us: int, now_sim_us: int) -> int:
        """SET_MESSAGE_INTERVAL: -1 disable, 0 default, > 0 that interval (us, at most once a poll).

        Returns
        -------
        int
            ``MAV_RESULT``: ACCEPTED, or DENIED for a message we do not produce or an interval
            below -1.
        """
        stream = self._streams.get(msg_id)
        if stream is None or interval_us < -1:
            return _M.MAV_RESULT_DENIED
        stream.interval_us = stream.default_us if interval_us == 0 else interval_us
        stream.next_us = now_sim_us        # a newly (re)configured stream starts at once
        self._active = [s for s in self._streams.values() if s.interval_us > 0]
        self._next_due_us = -math.inf      # reschedule at the next poll
        return _M.MAV_RESULT_ACCEPTED

    def request(self, msg_id: int, now_sim_us: int, param2: float = 0.0):
        """REQUEST_MESSAGE: ``(MAV_RESULT, message or None)`` to send after the COMMAND_ACK.

        ``MESSAGE_INTERVAL`` is answered for the message id in ``param2``. A message whose data
        does not exist yet (HOME_POSITION before the first HIL state) is TEMPORARILY_REJECTED; an
        unknown id is DENIED.
        """
        if msg_id == _M.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            if not (math.isfinite(param2) and param2 == int(param2) and 0 <= param2 <= 0xFFFF):
                return _M.MAV_RESULT_DENIED, None
            asked = int(param2)
            reply = _M.MAVLink_message_interval_message(asked, self.interval_us(asked))
            return _M.MAV_RESULT_ACCEPTED, reply
        stream = self._streams.get(msg_id)
        if stream is None:
            return _M.MAV_RESULT_DENIED, None
        msg = stream.build(now_sim_us)
        if msg is None:
            return _M.MAV_RESULT_TEMPORARILY_REJECTED, None
        return _M.MAV_RESULT_ACCEPTED, msg
