"""Physical signals of one flight, in the paper's frames, from the log reader's tables.

Metrics and plots both start here, so each message is interpreted in one place:

=====================  ==============================  =================================
signal                 source (docs/contracts.md)      frame, unit
=====================  ==============================  =================================
truth attitude         SIM_STATE q1..q4                ZYX Euler of FLU body in ENU, rad
attitude reference     ATTITUDE_TARGET q               same
truth position         DEBUG_FLOAT_ARRAY TRUTH [8:11]  ENU, m
position reference     POSITION_TARGET_LOCAL_NED x,y,z ENU (converted from NED), m
true disturbance       TRUTH [0:3]                     paper's axes, N m
disturbance estimate   DEBUG_FLOAT_ARRAY DIST_EST[0:3]  paper's axes, N m
rotor commands         ACTUATOR_OUTPUT_STATUS [0:4]    rad/s, paper's rotor numbering
true rotor speeds      TRUTH [4:8]                     rad/s
scenario time          TRUTH [20]                      s since arming, -1 before
=====================  ==============================  =================================

Every signal is a :class:`Signal` of times (log time = simulation time, s) and values
(one row per sample). Components the sender marked "ignore" in a type mask are NaN.
The position reference and the truth position are assumed to share their origin
(the autopilot's local origin is the simulator's home).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dobc_sitl_shared import frames
from dobc_sitl_shared.arrays import (
    DIST_EST,
    DIST_EST_NAME,
    TRUTH_DIST,
    TRUTH_NAME,
    TRUTH_OMEGA,
    TRUTH_POS_ENU,
    TRUTH_SCENARIO_TIME,
    TRUTH_VEL_ENU,
)
from gcs_tools.logreader import LogError, Table, debug_array

__all__ = [
    "MESSAGES",
    "MissingSignalError",
    "Signal",
    "truth_attitude",
    "attitude_reference",
    "truth_position",
    "truth_vertical",
    "position_reference",
    "true_disturbance",
    "disturbance_estimate",
    "rotor_commands",
    "true_rotor_speeds",
    "scenario_time",
    "interpolate",
]

#: The message types every signal here comes from: ``read_log(path, names=MESSAGES)``
#: skips decoding the rest (the 1 kHz HIL traffic is most of a log).
MESSAGES = (
    "SIM_STATE",
    "ATTITUDE_TARGET",
    "POSITION_TARGET_LOCAL_NED",
    "DEBUG_FLOAT_ARRAY",
    "ACTUATOR_OUTPUT_STATUS",
)

_ROTORS = 4
_ATTITUDE_IGNORE = 128  # ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_POSITION_IGNORE_BITS = (1, 2, 4)  # POSITION_TARGET_TYPEMASK X, Y, Z ignore (NED order)
_MAV_FRAME_LOCAL_NED = 1


class MissingSignalError(LogError):
    """The log does not carry a signal (message type absent or empty)."""


class Signal(NamedTuple):
    """Samples of a signal.

    Attributes
    ----------
    t_s : ndarray, shape (n,)
        Simulation time, s, non-decreasing.
    values : ndarray, shape (n, k)
        One row per sample; NaN where the sender gave no value.
    """

    t_s: np.ndarray
    values: np.ndarray


def _table(tables: dict[str, Table], name: str) -> Table:
    table = tables.get(name)
    if table is None or len(table["t_s"]) == 0:
        raise MissingSignalError(f"the log has no {name} messages")
    return table


def _sorted(t_s: np.ndarray, values: np.ndarray) -> Signal:
    # Messages are logged in arrival order; interpolation needs time order.
    order = np.argsort(t_s, kind="stable")
    return Signal(t_s[order], values[order])


def _paper_euler(quats_ned_frd: np.ndarray) -> np.ndarray:
    """Rows of MAVLink quaternions (w, x, y, z) -> rows of paper Euler angles, rad."""
    return np.array(
        [
            frames.euler_ned_frd_to_enu_flu(*frames.quat_to_euler(*q))
            for q in quats_ned_frd.tolist()
        ],
        dtype=np.float64,
    ).reshape(-1, 3)


def _unwrap_yaw(euler: np.ndarray) -> np.ndarray:
    # A continuous yaw interpolates and plots without 360-degree jumps; NaN rows
    # (ignored references) are skipped rather than spreading NaN through np.unwrap.
    finite = np.isfinite(euler[:, 2])
    euler[finite, 2] = np.unwrap(euler[finite, 2])
    return euler


def truth_attitude(tables: dict[str, Table]) -> Signal:
    """True attitude from SIM_STATE: (roll, pitch, yaw) of FLU in ENU, rad, yaw unwrapped."""
    table = _table(tables, "SIM_STATE")
    quats = np.column_stack([table["q1"], table["q2"], table["q3"], table["q4"]])
    t_s, euler = _sorted(table["t_s"], _paper_euler(quats))
    return Signal(t_s, _unwrap_yaw(euler))


def attitude_reference(tables: dict[str, Table]) -> Signal:
    """Attitude reference from ATTITUDE_TARGET: as :func:`truth_attitude`, NaN where ignored."""
    table = _table(tables, "ATTITUDE_TARGET")
    euler = _paper_euler(table["q"])
    euler[(table["type_mask"] & _ATTITUDE_IGNORE) != 0] = np.nan
    t_s, euler = _sorted(table["t_s"], euler)
    return Signal(t_s, _unwrap_yaw(euler))


def truth_position(tables: dict[str, Table]) -> Signal:
    """True position from the TRUTH array: (x East, y North, z Up), m."""
    t_s, data = _debug(tables, TRUTH_NAME)
    return _sorted(t_s, data[:, TRUTH_POS_ENU])


def truth_vertical(tables: dict[str, Table]) -> Signal:
    """True height and vertical speed from the TRUTH array: (z Up m, vz Up m/s)."""
    t_s, data = _debug(tables, TRUTH_NAME)
    return _sorted(t_s, np.column_stack([data[:, TRUTH_POS_ENU][:, 2],
                                         data[:, TRUTH_VEL_ENU][:, 2]]))


def position_reference(tables: dict[str, Table]) -> Signal:
    """Position reference from POSITION_TARGET_LOCAL_NED, in ENU, m.

    Components flagged "ignore" in ``type_mask`` are NaN, and so are rows in another
    coordinate frame than MAV_FRAME_LOCAL_NED (body or offset frames are not a
    position in the world).
    """
    table = _table(tables, "POSITION_TARGET_LOCAL_NED")
    ned = np.column_stack([table["x"], table["y"], table["z"]])
    for axis, bit in enumerate(_POSITION_IGNORE_BITS):
        ned[(table["type_mask"] & bit) != 0, axis] = np.nan
    ned[table["coordinate_frame"] != _MAV_FRAME_LOCAL_NED] = np.nan
    enu = np.column_stack([ned[:, 1], ned[:, 0], -ned[:, 2]])  # frames.ned_to_enu, by columns
    return _sorted(table["t_s"], enu)


def true_disturbance(tables: dict[str, Table]) -> Signal:
    """Applied rotational disturbance (d_phi, d_theta, d_psi) from TRUTH, N m."""
    t_s, data = _debug(tables, TRUTH_NAME)
    return _sorted(t_s, data[:, TRUTH_DIST])


def disturbance_estimate(tables: dict[str, Table]) -> Signal:
    """The observer's estimate (d_phi_hat, d_theta_hat, d_psi_hat) from DIST_EST, N m."""
    t_s, data = _debug(tables, DIST_EST_NAME)
    return _sorted(t_s, data[:, DIST_EST])


def rotor_commands(tables: dict[str, Table]) -> Signal:
    """Commanded rotor speeds 1..4 from ACTUATOR_OUTPUT_STATUS, rad/s."""
    table = _table(tables, "ACTUATOR_OUTPUT_STATUS")
    return _sorted(table["t_s"], table["actuator"][:, :_ROTORS])


def true_rotor_speeds(tables: dict[str, Table]) -> Signal:
    """Actual rotor speeds 1..4 from TRUTH (after the rotor lag, eq. 7), rad/s."""
    t_s, data = _debug(tables, TRUTH_NAME)
    return _sorted(t_s, data[:, TRUTH_OMEGA])


def scenario_time(tables: dict[str, Table]) -> Signal:
    """The simulator's scenario clock from TRUTH (s since arming, -1 before), one column."""
    t_s, data = _debug(tables, TRUTH_NAME)
    return _sorted(t_s, data[:, [TRUTH_SCENARIO_TIME]])


def _debug(tables: dict[str, Table], name: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        return debug_array(tables, name)
    except LogError as exc:
        raise MissingSignalError(str(exc)) from None


def interpolate(signal: Signal, t_s: np.ndarray) -> np.ndarray:
    """Linear interpolation of a signal onto other times, NaN outside its time span.

    Parameters
    ----------
    signal : Signal
    t_s : ndarray, shape (m,)
        Times to evaluate at, s.

    Returns
    -------
    ndarray, shape (m, k)
        NaN outside ``[signal.t_s[0], signal.t_s[-1]]`` (no extrapolation) and next
        to NaN samples.
    """
    out = np.full((len(t_s), signal.values.shape[1]), np.nan)
    if len(signal.t_s) == 0:
        return out
    inside = (t_s >= signal.t_s[0]) & (t_s <= signal.t_s[-1])
    for k in range(signal.values.shape[1]):
        out[inside, k] = np.interp(t_s[inside], signal.t_s, signal.values[:, k])
    return out
