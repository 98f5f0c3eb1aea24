"""The autopilot's side of the HIL link: MAVLink state in, paper-frame state out, and back.

Decodes HIL_STATE_QUATERNION (NED / FRD, MAVLink units) into the controller's MeasuredState (ENU /
FLU, SI) and encodes the answer, HIL_ACTUATOR_CONTROLS: time_usec echoed, controls[0..3] =
Omega_d / Omega_max in [0, 1] in the paper's rotor order, zeros while disarmed, ``mode`` with the
armed flag, ``flags`` bit 0 (lockstep). A repeated state (the simulator's watchdog resent it) is
answered from a cache without running the controller again, so a resend never changes the flight.

On the imu sensing rung (``docs/protocol.md``, "HIL link, imu rung") HIL_SENSOR is the step's
trigger instead: :func:`sensor_sample` and :func:`mocap_sample` unpack it and ODOMETRY for the
estimator, :func:`flow_sample` and :func:`distance_sample` the Flow deck's HIL_OPTICAL_FLOW and
DISTANCE_SENSOR when it is the position source (``autopilot/estimation``), and
:func:`estimate_snapshot` turns the estimate into the snapshot telemetry reads, so every ground
station sees what the controllers fly on.
"""
from __future__ import annotations

import struct

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.hil_codec import ACTUATORS, STATE, FastFrame, clamp_unit

from .. import native
from ..core_types import MeasuredState

__all__ = ["HilLink", "decode_state", "estimate_snapshot", "sensor_sample", "sensor_step",
           "mocap_sample", "flow_sample", "distance_sample", "SENSOR", "ODOMETRY", "OPTICAL_FLOW", "DISTANCE",
           "FIELDS_BARO"]

LOCKSTEP_FLAG = 1
ARMED_MODE = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
DISARMED_MODE = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
# HIL_ACTUATOR_CONTROLS' wire layout with controls[4..15] always 0.0 (zero bytes): time_usec,
# flags, controls[0..3], 12 unused controls, mode. The codec test checks it against pymavlink's.
_ANSWER = struct.Struct("<QQ4f48xB")
assert _ANSWER.size == ACTUATORS.size
SENSOR = FastFrame(mavlink.MAVLink_hil_sensor_message)
ODOMETRY = FastFrame(mavlink.MAVLink_odometry_message)
OPTICAL_FLOW = FastFrame(mavlink.MAVLink_hil_optical_flow_message)
DISTANCE = FastFrame(mavlink.MAVLink_distance_sensor_message)
FIELDS_BARO = 512 | 2048 | 4096      # abs_pressure, pressure_alt, temperature (PX4's test)


def sensor_sample(fields, epoch_us: int = 0):
    """HIL_SENSOR fields (wire order) -> (t_s since ``epoch_us``, gyro FRD rad/s, accel FRD
    m/s^2, baro altitude m or None when this sample has no new barometer reading)."""
    baro = fields[12] if fields[14] & FIELDS_BARO == FIELDS_BARO else None
    return (fields[0] - epoch_us) * 1e-6, fields[4:7], fields[1:4], baro


def sensor_step(estimator, fields, epoch_us: int, stamp_s: float) -> MeasuredState:
    """The imu rung's step input with one estimator fed (in flight): HIL_SENSOR's fields
    (:func:`sensor_sample`) into ``estimator``, its estimate at the sample's time stamped
    ``stamp_s`` out. The reference of the compiled EKF's ``sensor_twin`` (``autopilot/_native.c``
    ``ekf_sensor``)."""
    t_s, gyro, accel, baro_alt = sensor_sample(fields, epoch_us)
    estimator.imu(t_s, gyro, accel)
    if baro_alt is not None:
        estimator.baro(t_s, baro_alt)
    return estimator.state_stamped(t_s, stamp_s)


def mocap_sample(fields, epoch_us: int = 0):
    """ODOMETRY fields (wire order) -> (time measured, s since ``epoch_us``, position NED m,
    quaternion FRD in NED or None when it carries no attitude)."""
    q = fields[4:8]
    return (fields[0] - epoch_us) * 1e-6, fields[1:4], (None if q[0] != q[0] else q)


def flow_sample(fields, epoch_us: int = 0):
    """HIL_OPTICAL_FLOW fields (wire order) -> (end of the integration, s since ``epoch_us``,
    integration time s, integrated_x, integrated_y rad, quality)."""
    return ((fields[0] - epoch_us) * 1e-6, fields[1] * 1e-6, fields[2], fields[3], fields[11])


def distance_sample(fields, epoch_us: int = 0):
    """DISTANCE_SENSOR fields (wire order) -> (time measured, s since ``epoch_us``, distance,
    min_distance, max_distance m)."""
    return ((fields[0] * 1000 - epoch_us) * 1e-6, fields[3] * 0.01, fields[1] * 0.01,
            fields[2] * 0.01)


def estimate_snapshot(t_us: int, state: MeasuredState, home) -> tuple:
    """The snapshot (:func:`decode_state`'s layout) of an estimate ``state`` (ENU / FLU) at
    ``t_us``, about ``home`` (lat, lon deg, alt m)."""
    roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(*state.euler_rad)
    qw, qx, qy, qz = frames.euler_to_quat(roll, pitch, yaw)
    p, q, r = frames.flu_to_frd(*state.rates_rad_s)
    north, east, down = frames.enu_to_ned(*state.pos_m)
    vn, ve, vd = frames.enu_to_ned(*state.vel_m_s)
    lat, lon, alt = frames.ned_to_geodetic(north, east, down, *home)
    return (t_us, qw, qx, qy, qz, p, q, r, int(round(lat * 1e7)), int(round(lon * 1e7)),
            int(round(alt * 1e3)), vn, ve, vd, north, east, down)


def decode_state(fields, home) -> tuple[MeasuredState, tuple]:
    """HIL_STATE_QUATERNION fields (wire order) -> (MeasuredState, NED snapshot).

    The snapshot keeps what telemetry needs in MAVLink frames: (time_usec, q (4), rates FRD (3),
    lat degE7, lon degE7, alt mm, vn, ve, vd m/s, north, east, down m).
    """
    t_us, qw, qx, qy, qz, p_frd, q_frd, r_frd, lat, lon, alt_mm, vn_cm, ve_cm, vd_cm = fields[:14]
    roll, pitch, yaw = frames.quat_to_euler(qw, qx, qy, qz)
    north, east, down = frames.geodetic_to_ned(lat * 1e-7, lon * 1e-7, alt_mm * 1e-3, *home)
    vn, ve, vd = vn_cm * 0.01, ve_cm * 0.01, vd_cm * 0.01
    # Positional: MeasuredState(t, pos_m, vel_m_s, euler_rad, rates_rad_s).
    state = MeasuredState(t_us * 1e-6, frames.ned_to_enu(north, east, down),
                          frames.ned_to_enu(vn, ve, vd),
                          frames.euler_ned_frd_to_enu_flu(roll, pitch, yaw),
                          frames.frd_to_flu(p_frd, q_frd, r_frd))
    snapshot = (t_us, qw, qx, qy, qz, p_frd, q_frd, r_frd, lat, lon, alt_mm, vn, ve, vd,
                north, east, down)
    return state, snapshot


class HilLink:
    """Answers each state exactly once; repeats the cached answer for a repeated state.

    Parameters
    ----------
    omega_max : float
        Rotor speed (rad/s) that maps to control 1.0.
    compiled : bool or None
        Decode states with the C twin of :func:`decode_state` (``autopilot/_native.c``, the same
        numbers to the bit) or with the Python reference. None: the twin if it is built, transcribes
        today's Python and DOBC_PURE_PYTHON does not say otherwise (``autopilot/native.py``).
    """

    def __init__(self, omega_max: float, sysid: int = 1, compid: int = 1,
                 compiled: bool | None = None):
        self.scale = 1.0 / omega_max
        self.sysid, self.compid = sysid, compid
        self.last_usec = -1
        self.answer = b""
        self.compiled = native.TWIN.choose(compiled)
        self._native_decode = native.module.decode_state if self.compiled else None
        self._native_snapshot = native.module.estimate_snapshot if self.compiled else None
        self._home = self._terms = None
        self._snapshot_home = self._geo = None

    def decode(self, fields, home) -> tuple[MeasuredState, tuple]:
        """:func:`decode_state` of ``fields`` about ``home``, by the C twin if it is selected."""
        if self._native_decode is None:
            return decode_state(fields, home)
        if home is not self._home:
            self._home, self._terms = home, native.geodetic_to_ned_terms(*home)
        return self._native_decode(fields, self._terms, MeasuredState)

    def snapshot(self, t_us: int, state: MeasuredState, home) -> tuple:
        """:func:`estimate_snapshot` of an estimate, by the C twin if it is selected (the imu
        rung's step builds it before the controller runs)."""
        if self._native_snapshot is None:
            return estimate_snapshot(t_us, state, home)
        if home is not self._snapshot_home:
            self._snapshot_home, self._geo = home, native.ned_to_geodetic_terms(*home)
        return self._native_snapshot(t_us, state, self._geo)

    @staticmethod
    def parse(data: bytes):
        """Fields of a HIL_STATE_QUATERNION datagram, or None (then try pymavlink)."""
        return STATE.decode(data)

    def is_repeat(self, time_usec: int) -> bool:
        return time_usec == self.last_usec

    def encode(self, time_usec: int, omega_cmd, armed: bool) -> bytes:
        """Build and cache the answer to the state stamped ``time_usec``."""
        if armed:
            s = self.scale
            w0, w1, w2, w3 = omega_cmd
            payload = _ANSWER.pack(time_usec, LOCKSTEP_FLAG, clamp_unit(w0 * s),
                                   clamp_unit(w1 * s), clamp_unit(w2 * s), clamp_unit(w3 * s),
                                   ARMED_MODE)
        else:
            payload = _ANSWER.pack(time_usec, LOCKSTEP_FLAG, 0.0, 0.0, 0.0, 0.0, DISARMED_MODE)
        self.answer = ACTUATORS.frame(self.sysid, self.compid, payload)
        self.last_usec = time_usec
        return self.answer
