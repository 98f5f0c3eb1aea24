"""How far the autopilot's estimate was from the truth, on the imu rung.

On the imu rung the controllers fly on an estimator's state (``EST_TYPE`` 1 or 2), which the
autopilot sends as ODOMETRY with ``estimator_type`` AUTOPILOT (``docs/protocol.md``); the truth is
the simulator's TRUTH array, relayed. :func:`estimation_errors` compares the two at the
estimate's times (the truth interpolated linearly, its yaw unwrapped first), over the metrics'
window:

- ``attitude_rms_deg``: RMS of the angle of the rotation from the true attitude to the estimated
  one (``|log(R_true^T R_est)|``), deg;
- ``rate_rms_deg_s``: RMS of the norm of the body-rate error (the filtered gyro the controllers
  use, FLU), deg/s;
- ``position_rms_m``: RMS of the norm of the position error, m;
- ``samples``: how many estimates were compared.

On the paper rung there is no such ODOMETRY (the state is the simulator's own, with Table 1's
noise), and :func:`estimation_errors` raises :class:`~gcs_tools.analysis.flight_data.
MissingSignalError` saying so: the metrics then carry ``estimation_error: null`` and the reason in
``missing``.
"""
from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from scipy.spatial.transform import Rotation

from dobc_sitl_shared.arrays import TRUTH_EULER, TRUTH_NAME, TRUTH_POS_ENU, TRUTH_RATES
from gcs_tools.analysis import flight_data as fd
from gcs_tools.logreader import LogError, Table, debug_array

__all__ = ["ESTIMATOR_TYPE", "MESSAGES", "NO_ESTIMATE", "estimate", "estimation_errors"]

#: The message types the estimate comes from (the truth is among ``flight_data.MESSAGES``).
MESSAGES = ("ODOMETRY",)

ESTIMATOR_TYPE = mavlink.MAV_ESTIMATOR_TYPE_AUTOPILOT
"""ODOMETRY's ``estimator_type`` of the autopilot's estimate (the motion capture's is MOCAP)."""

NO_ESTIMATE = ("no estimate in the log (ODOMETRY with estimator_type AUTOPILOT): the flight ran "
               "on the paper rung, where the controllers fly on the simulator's state")
"""Why ``estimation_error`` is None for a flight on the paper rung (its ``missing`` entry)."""

_NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
_FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])


def estimate(tables: dict[str, Table]) -> tuple[np.ndarray, np.ndarray, Rotation, np.ndarray]:
    """The autopilot's estimate from its ODOMETRY: times (s), position ENU (m), attitude (FLU
    body in ENU) and body rates FLU (rad/s), in time order.

    Raises
    ------
    MissingSignalError
        No ODOMETRY from the autopilot in the log.
    """
    table = tables.get("ODOMETRY")
    rows = (np.zeros(0, dtype=bool) if table is None
            else np.asarray(table["estimator_type"]) == ESTIMATOR_TYPE)
    if not rows.any():
        raise fd.MissingSignalError(NO_ESTIMATE)
    order = np.argsort(table["t_s"][rows], kind="stable")
    t_s = table["t_s"][rows][order]
    ned = np.column_stack([table[k][rows][order] for k in ("x", "y", "z")])
    q = np.asarray(table["q"])[rows][order]             # (w, x, y, z), FRD body in NED
    r_ned_frd = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    rot = Rotation.from_matrix(_NED_TO_ENU @ r_ned_frd.as_matrix() @ _FLU_TO_FRD)
    frd = np.column_stack([table[k][rows][order] for k in
                           ("rollspeed", "pitchspeed", "yawspeed")])
    return t_s, ned @ _NED_TO_ENU.T, rot, frd @ _FLU_TO_FRD


def estimation_errors(tables: dict[str, Table],
                      window_s: tuple[float, float] | None = None) -> dict[str, float | int]:
    """The estimate's RMS errors against the truth over ``window_s`` (simulation time, s).

    Raises
    ------
    MissingSignalError
        No estimate (the paper rung), no TRUTH, or no estimate inside the truth's span and the
        window.
    """
    t_s, pos, rot, rates = estimate(tables)
    try:
        t_true, truth = debug_array(tables, TRUTH_NAME)
    except LogError as exc:
        raise fd.MissingSignalError(f"no truth to compare the estimate with: {exc}") from None
    order = np.argsort(t_true, kind="stable")
    t_true, truth = t_true[order], truth[order]
    keep = (t_s >= t_true[0]) & (t_s <= t_true[-1]) if len(t_true) else np.zeros(len(t_s), bool)
    if window_s is not None:
        keep &= (t_s >= window_s[0]) & (t_s <= window_s[1])
    if not keep.any():
        raise fd.MissingSignalError("no estimate inside the truth's time span and the window")
    t = t_s[keep]
    euler = truth[:, TRUTH_EULER].copy()
    euler[:, 2] = np.unwrap(euler[:, 2])

    def at(values: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_true, values[:, k]) for k in range(3)])

    phi, theta, psi = at(euler).T
    r_true = Rotation.from_euler("ZYX", np.column_stack([psi, theta, phi]))
    angle = (r_true.inv() * rot[keep]).magnitude()
    rate_error = np.linalg.norm(rates[keep] - at(truth[:, TRUTH_RATES]), axis=1)
    position_error = np.linalg.norm(pos[keep] - at(truth[:, TRUTH_POS_ENU]), axis=1)

    def rms(x: np.ndarray) -> float:
        x = x[np.isfinite(x)]
        return float(np.sqrt(np.mean(x * x))) if x.size else math.nan

    return {"attitude_rms_deg": math.degrees(rms(angle)),
            "rate_rms_deg_s": math.degrees(rms(rate_error)),
            "position_rms_m": rms(position_error),
            "samples": int(keep.sum())}
