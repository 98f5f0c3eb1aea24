"""Synthetic flight logs with known answers, built from real messages through the recorder.

The truth is the reference plus chosen offsets, so every metric has a closed-form value.
Rates follow docs/contracts.md: truth (TRUTH, SIM_STATE) at 50 Hz, rotor commands at
200 Hz; references at 100 Hz, offset by 3 ms so that alignment really interpolates.
"""

from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.recorder import Recorder
from gcs_tools.logreader import read_log

HOVER_RAD_S = 1500.0
NO_LANDING = {key: "no touchdown after the last time at 0.15 m" for key in (
    "landing_final_descent_s", "landing_touchdown_speed_m_s", "landing_rebound_m")}
"""The landing metrics' reason in a synthetic flight (it hovers at 3 m throughout)."""


@dataclass
class Flight:
    """What to put in the log (paper frames, SI units)."""

    duration_s: float = 6.0
    position_offset_enu_m: tuple = (0.0, 0.0, 0.0)  # truth minus reference
    attitude_offset_rad: tuple = (0.0, 0.0, 0.0)  # truth minus reference
    estimate_bias_n_m: tuple = (0.0, 0.0, 0.0)  # estimate minus truth
    rotor_sine: tuple = (0.0, 30.0)  # (amplitude rad/s, frequency Hz) on every rotor
    rotor_slow: tuple = (200.0, 0.5)  # legitimate control action, below the cut-off
    yaw_rate_rad_s: float = 1.0  # the yaw reference sweeps through +-pi
    altitude_dip_m: float | None = None  # truth z at the middle of the flight (a crash)
    with_estimate: bool = True
    position_mask: int = 0  # POSITION_TARGET_LOCAL_NED type_mask (1 X, 2 Y, 4 Z ignore)
    armed_at_s: float = 0.0  # rotor commands are zero before
    rotor_nan_at_s: float | None = None  # one rotor command that is NaN (null in the log)
    position_offset_fn: object = None  # t -> ENU offset added to the truth (a gust's bump)


def reference_attitude(t):
    return 0.2 * np.sin(0.7 * t), -0.15 * np.cos(0.4 * t), np.pi - 0.5 + 1.0 * t


def reference_position(t):
    return 1.0 + 0.5 * np.sin(0.3 * t), -2.0 + 0.2 * t, 3.0 + 0.1 * np.cos(0.5 * t)


def true_disturbance(t):
    return 1e-4 * np.sin(0.5 * t), -2e-4, 5e-5 * np.cos(0.2 * t)


def _quat_ned(euler_paper):
    return frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(*euler_paper))


def write_flight(path, flight: Flight, metadata=None):
    """Record the flight's messages to ``path`` on link "gcs"; return the parsed tables."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    events = []  # (time s, message)
    for t in np.arange(0.0, flight.duration_s, 0.02):  # truth at 50 Hz
        ref_att = np.array(reference_attitude(t))
        att = ref_att + np.array(flight.attitude_offset_rad)
        pos = np.array(reference_position(t)) + np.array(flight.position_offset_enu_m)
        if flight.position_offset_fn is not None:
            pos = pos + np.array(flight.position_offset_fn(t))
        if flight.altitude_dip_m is not None and abs(t - flight.duration_s / 2) < 0.05:
            pos[2] = flight.altitude_dip_m
        dist = np.array(true_disturbance(t))
        rotor = [HOVER_RAD_S] * 4
        q = _quat_ned(att)
        lat, lon, alt = frames.ned_to_geodetic(*frames.enu_to_ned(*pos), 47.0, 8.0, 500.0)
        n, e, d = frames.euler_enu_flu_to_ned_frd(*att)
        events.append(
            (
                t,
                mavlink.MAVLink_sim_state_message(
                    *q,
                    n,
                    e,
                    d,
                    0,
                    0,
                    -9.8,
                    0,
                    0,
                    0,
                    lat,
                    lon,
                    alt,
                    0,
                    0,
                    0,
                    0,
                    0,
                    int(lat * 1e7),
                    int(lon * 1e7),
                ),
            )
        )
        truth = list(dist) + [0.0] + rotor + list(pos) + [0.0] * 9
        truth.append(t - flight.armed_at_s if t >= flight.armed_at_s else -1.0)  # scenario time
        events.append(
            (
                t,
                mavlink.MAVLink_debug_float_array_message(
                    int(t * 1e6), b"TRUTH", 1, truth + [0.0] * 37
                ),
            )
        )
        if flight.with_estimate:
            est = list(dist + np.array(flight.estimate_bias_n_m))
            events.append(
                (
                    t,
                    mavlink.MAVLink_debug_float_array_message(
                        int(t * 1e6), b"DIST_EST", 2, est + [0.0] * 55
                    ),
                )
            )
    for t in np.arange(0.003, flight.duration_s, 0.01):  # references at 100 Hz, 3 ms late
        ms = round(t * 1000)
        events.append(
            (
                t,
                mavlink.MAVLink_attitude_target_message(
                    ms, 7, _quat_ned(reference_attitude(t)), 0, 0, 0, 0.5
                ),
            )
        )
        n, e, d = frames.enu_to_ned(*reference_position(t))
        events.append(
            (
                t,
                mavlink.MAVLink_position_target_local_ned_message(
                    ms, 1, flight.position_mask, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0
                ),
            )
        )
    for t in np.arange(0.0, flight.duration_s, 0.005):  # rotor commands at 200 Hz
        a, f = flight.rotor_sine
        slow_a, slow_f = flight.rotor_slow
        omega = (
            HOVER_RAD_S + slow_a * np.sin(2 * np.pi * slow_f * t) + a * np.sin(2 * np.pi * f * t)
        )
        if t < flight.armed_at_s:
            omega = 0.0  # disarmed: rotors commanded zero
        if flight.rotor_nan_at_s is not None and abs(t - flight.rotor_nan_at_s) < 0.0025:
            omega = float("nan")
        events.append(
            (
                t,
                mavlink.MAVLink_actuator_output_status_message(
                    int(t * 1e6), 15, [omega] * 4 + [0.0] * 28
                ),
            )
        )
    events.sort(key=lambda e: e[0])
    with Recorder(path, metadata=metadata) as rec:
        for t, msg in events:
            msg.pack(mav)
            rec.record(msg, "gcs", log_time_ns=round(t * 1e9))
    return read_log(path).tables_for("gcs")
