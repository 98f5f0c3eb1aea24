"""One JSON-able dict of metrics per flight, from the log reader's tables.

Definitions, units and the reasons for each choice are in ``docs/metrics.md``. In
short: every tracking error is evaluated at the truth's sample times (50 Hz), with
the reference linearly interpolated onto them, inside the analysis window (by
default from arming to the end of the flight, where references exist). A metric
that cannot be computed (its signals are missing from the log, the window is too short for
it) is ``None``, and the result's ``missing`` says why; it is never NaN.

Example
-------
>>> from gcs_tools.logreader import read_log                    # doctest: +SKIP
>>> tables = read_log("flight.mcap", names=MESSAGES).merged_tables()  # doctest: +SKIP
>>> flight_metrics(tables, scenario="attitude", observer="cdobc",
...                seed=1, completed=True)["rms_attitude_error_deg"]  # doctest: +SKIP
{'roll': 0.41, 'pitch': 0.39, 'yaw': 0.12}
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy import signal as sps

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_vehicle
from gcs_tools.analysis import estimation, response
from gcs_tools.analysis import flight_data as fd
from gcs_tools.logreader import Table

__all__ = [
    "MESSAGES",
    "DEFAULTS",
    "flight_metrics",
    "attitude_errors",
    "position_errors",
    "estimate_errors",
    "actuator_hf_rms",
    "envelope_violations",
    "analysis_window",
]

#: The message types :func:`flight_metrics` reads (the signals' and the estimate's):
#: ``read_log(path, names=MESSAGES)`` skips decoding the rest, such as the raw sensors relayed
#: on the imu rung (half an imu-rung log's decoding time).
MESSAGES = fd.MESSAGES + estimation.MESSAGES

#: Choices behind the metrics (docs/metrics.md says why each value).
DEFAULTS = {
    "hf_cutoff_hz": 5.0,  # above the control band (~1 Hz) and the rotor corner (3.2 Hz)
    "hf_filter_order": 4,  # Butterworth, run forwards and backwards (zero phase)
    "hf_min_periods": 10.0,  # the window holds 10 cut-off periods at least (2 s at 5 Hz)
    "min_altitude_m": -0.5,  # envelope: truth z (ENU) never below
    "max_tilt_deg": 60.0,  # envelope: |roll| and |pitch| never above
    "max_position_error_m": 5.0,  # envelope: no position component off by more
}
_AXES_ATT = ("roll", "pitch", "yaw")
_AXES_POS = ("x", "y", "z")


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def _in_window(t_s: np.ndarray, window_s: tuple[float, float] | None) -> np.ndarray:
    if window_s is None:
        return np.ones(len(t_s), dtype=bool)
    return (t_s >= window_s[0]) & (t_s <= window_s[1])


def _optional(compute: Callable[[], Any], name: str | None = None,
              missing: dict[str, str] | None = None) -> Any:
    # A metric that cannot be computed is None, not an exception: a log of the baseline
    # controller has no disturbance estimate worth scoring, and so on. Its reason goes into
    # ``missing[name]``, so that a report can say why the value is not there.
    try:
        return compute()
    except fd.MissingSignalError as exc:
        if missing is not None:
            missing[name] = str(exc)
        return None


def attitude_errors(
    tables: dict[str, Table], window_s: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Truth minus reference attitude at the truth's sample times.

    Parameters
    ----------
    tables : dict of str to Table
        The flight's tables: :meth:`~gcs_tools.logreader.FlightLog.merged_tables`
        for a log of both links, :meth:`~gcs_tools.logreader.FlightLog.tables_for`
        for one link that carries every signal.
    window_s : (float, float), optional
        Only samples in this simulation-time window, s.

    Returns
    -------
    t_s : ndarray, shape (n,)
    error_rad : ndarray, shape (n, 3)
        (roll, pitch, yaw) error, rad, yaw wrapped to [-pi, pi); NaN where there is
        no reference.
    """
    truth = fd.truth_attitude(tables)
    reference = fd.interpolate(fd.attitude_reference(tables), truth.t_s)
    error = truth.values - reference
    error[:, 2] = frames.wrap_pi(error[:, 2])
    keep = _in_window(truth.t_s, window_s)
    return truth.t_s[keep], error[keep]


def position_errors(
    tables: dict[str, Table], window_s: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Truth minus reference position (ENU) at the truth's sample times.

    Parameters
    ----------
    tables : dict of str to Table
    window_s : (float, float), optional

    Returns
    -------
    t_s : ndarray, shape (n,)
    error_m : ndarray, shape (n, 3)
        (x East, y North, z Up) error, m; NaN where that component has no reference.
    """
    truth = fd.truth_position(tables)
    error = truth.values - fd.interpolate(fd.position_reference(tables), truth.t_s)
    keep = _in_window(truth.t_s, window_s)
    return truth.t_s[keep], error[keep]


def estimate_errors(
    tables: dict[str, Table], window_s: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Disturbance estimate minus true disturbance at the truth's sample times.

    Parameters
    ----------
    tables : dict of str to Table
    window_s : (float, float), optional

    Returns
    -------
    t_s : ndarray, shape (n,)
    error_n_m : ndarray, shape (n, 3)
        (d_phi, d_theta, d_psi) estimate error, N m.
    """
    truth = fd.true_disturbance(tables)
    error = fd.interpolate(fd.disturbance_estimate(tables), truth.t_s) - truth.values
    keep = _in_window(truth.t_s, window_s)
    return truth.t_s[keep], error[keep]


def actuator_hf_rms(
    tables: dict[str, Table],
    window_s: tuple[float, float] | None = None,
    cutoff_hz: float = DEFAULTS["hf_cutoff_hz"],
    order: int = DEFAULTS["hf_filter_order"],
    min_periods: float = DEFAULTS["hf_min_periods"],
) -> tuple[float, list[float]]:
    """RMS of the high-passed rotor-speed commands, rad/s.

    The commands inside the window are resampled onto a uniform grid at their median
    interval (a lost UDP packet must not bend the filter), padded by three cut-off
    periods (odd extension, so the edges add no step), high-passed with a zero-phase
    Butterworth (``sosfiltfilt``: the -6 dB point is at ``cutoff_hz``), and the RMS is
    taken over the grid. Filtering only the window keeps the arming step (zero to
    hover speed) out when the window starts at arming, as the default one does.

    The commands must span ``min_periods`` periods of the cut-off (the high-frequency
    window, 2 s by default): the three periods at each end are where the padding stands
    in for what was not recorded, and they must be the minority of the record; and the
    slowest content passed, at the cut-off, then averages to its RMS within
    1 / (4 pi min_periods), 0.8 %, whatever its phase (``docs/metrics.md``).

    Parameters
    ----------
    tables : dict of str to Table
    window_s : (float, float), optional
    cutoff_hz : float
        High-pass cut-off, Hz.
    order : int
        Butterworth order (each pass).
    min_periods : float
        Shortest record, in periods of the cut-off.

    Returns
    -------
    all_rotors : float
        sqrt of the mean square over the four rotors and all samples, rad/s (a sine
        of amplitude A on every rotor gives A / sqrt(2)).
    per_rotor : list of float
        The same per rotor 1..4, rad/s.

    Raises
    ------
    MissingSignalError
        No commands, a record shorter than ``min_periods`` periods of the cut-off or too
        few samples to filter, or a command that is not a finite number (the filter
        would spread it over the whole record); the message says which.
    ValueError
        ``cutoff_hz`` at or above the Nyquist frequency of the commands.
    """
    commands = fd.rotor_commands(tables)
    keep = _in_window(commands.t_s, window_s)
    commands = fd.Signal(commands.t_s[keep], commands.values[keep])
    if len(commands.t_s) < 2:
        raise fd.MissingSignalError("too few rotor commands inside the analysis window to filter")
    dt_s = float(np.median(np.diff(commands.t_s)))
    fs_hz = 1.0 / dt_s
    if cutoff_hz >= fs_hz / 2:
        raise ValueError(
            f"cut-off {cutoff_hz} Hz is not below the Nyquist frequency {fs_hz / 2:.1f} Hz"
        )
    record_s = commands.t_s[-1] - commands.t_s[0] + dt_s      # n samples of dt each
    need_s = min_periods / cutoff_hz
    if record_s < need_s - dt_s / 2:
        raise fd.MissingSignalError(
            f"the analysis window holds {record_s:.3g} s of rotor commands, shorter than the "
            f"{need_s:g} s high-frequency window ({min_periods:g} periods of the {cutoff_hz:g} Hz "
            "cut-off)"
        )
    bad = int(np.count_nonzero(~np.isfinite(commands.values).all(axis=1)))
    if bad:
        raise fd.MissingSignalError(
            f"rotor commands in the analysis window that are not finite numbers: {bad} (the "
            "filter would spread them over the whole record)"
        )
    t_uniform = np.arange(commands.t_s[0], commands.t_s[-1] + dt_s / 2, dt_s)
    # arange's rounding can put the last point just past the last sample (seen at 1 kHz), where
    # interpolation gives NaN and the zero-phase filter would spread it over the whole record.
    t_uniform = t_uniform[t_uniform <= commands.t_s[-1]]
    uniform = fd.interpolate(commands, t_uniform)
    sos = sps.butter(order, cutoff_hz, btype="highpass", fs=fs_hz, output="sos")
    if len(t_uniform) <= 3 * (2 * len(sos) + 1):  # below sosfiltfilt's own minimum padding
        raise fd.MissingSignalError(f"{len(t_uniform)} rotor-command samples are too few to filter")
    # Pad by three periods of the cut-off, not scipy's 27 samples: the filter's
    # start-up transient then dies out in the padding instead of the record.
    pad = min(len(t_uniform) - 1, math.ceil(3 * fs_hz / cutoff_hz))
    high = sps.sosfiltfilt(sos, uniform, axis=0, padlen=pad)
    per_rotor = [float(np.sqrt(np.mean(high[:, k] ** 2))) for k in range(high.shape[1])]
    return float(np.sqrt(np.mean(high**2))), per_rotor


def envelope_violations(
    tables: dict[str, Table],
    window_s: tuple[float, float] | None = None,
    limits: dict[str, float] | None = None,
) -> list[str]:
    """Sanity-envelope breaches of a flight, empty when it looks like a flight.

    Checks over the whole log: truth altitude never below ``min_altitude_m``, truth
    roll and pitch never beyond ``max_tilt_deg``; inside the window: no position
    component off its reference by more than ``max_position_error_m``. A log without
    truth fails (nothing says it did not crash).

    Parameters
    ----------
    tables : dict of str to Table
    window_s : (float, float), optional
    limits : dict, optional
        Keys as in :data:`DEFAULTS`; default :data:`DEFAULTS`.

    Returns
    -------
    list of str
        One sentence per breach.
    """
    limits = DEFAULTS if limits is None else {**DEFAULTS, **limits}
    out = []
    try:
        z_min = float(np.nanmin(fd.truth_position(tables).values[:, 2]))
        if z_min < limits["min_altitude_m"]:
            out.append(f"altitude {z_min:.2f} m is below {limits['min_altitude_m']} m")
        tilt = np.degrees(np.nanmax(np.abs(fd.truth_attitude(tables).values[:, :2])))
        if tilt > limits["max_tilt_deg"]:
            out.append(f"tilt {tilt:.1f} deg is beyond {limits['max_tilt_deg']} deg")
    except fd.MissingSignalError as exc:
        return [f"no ground truth: {exc}"]
    position_error = _optional(lambda: position_errors(tables, window_s)[1])
    if position_error is not None and np.isfinite(position_error).any():
        worst = float(np.nanmax(np.abs(position_error)))
        if worst > limits["max_position_error_m"]:
            out.append(f"position error {worst:.2f} m is beyond {limits['max_position_error_m']} m")
    return out


def _default_hover_rad_s() -> float:
    """The hover speed of ``configs/vehicle/crazyflie2.yaml``: eq. (6) with U_z = m g."""
    v = load_vehicle()
    return math.sqrt(v.m * v.g / (4.0 * v.k_f))


def _span(times: list[np.ndarray]) -> tuple[float, float] | None:
    times = [t for t in times if len(t)]
    if not times:
        return None
    return float(min(t.min() for t in times)), float(max(t.max() for t in times))


def analysis_window(tables: dict[str, Table]) -> tuple[float, float] | None:
    """The default analysis window: references published and rotors commanded.

    The reference span runs from the first to the last ATTITUDE_TARGET or
    POSITION_TARGET_LOCAL_NED; the autopilot publishes them from start-up, armed or
    not. The rotors are commanded zero while disarmed, so the span of non-zero
    ACTUATOR_OUTPUT_STATUS commands is the armed flight: the window is where both
    hold, and it starts at arming, the origin of scenario time (configs/scenarios).

    Parameters
    ----------
    tables : dict of str to Table

    Returns
    -------
    (float, float) or None
        Simulation times, s; either span alone where the other is missing, None
        without both (or where they do not overlap).
    """
    references = _span(
        [tables[n]["t_s"] for n in ("ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED") if n in tables]
    )
    try:
        commands = fd.rotor_commands(tables)
        flying = _span([commands.t_s[(commands.values > 0).any(axis=1)]])
    except fd.MissingSignalError:
        flying = None
    if references is None or flying is None:
        return references or flying
    start, end = max(references[0], flying[0]), min(references[1], flying[1])
    return (start, end) if start < end else None


def _from_window_start(
    tables: dict[str, Table], window_s: tuple[float, float] | None
) -> tuple[dict[str, Table], tuple[float, float] | None]:
    """The tables with their times counted from the window's start, exactly, and the window.

    Log times are whole nanoseconds; counted from the window's start in whole nanoseconds before
    they become seconds again, the same flight gives the same times to the bit whenever it was
    armed, and so the same window edges and interpolation weights: its metrics do not depend on
    how long the vehicle sat on the ground first (in absolute float seconds they did, in the last
    digits, and at a reference step by a whole sample).
    """
    if window_s is None:
        return tables, None
    start_ns = round(window_s[0] * 1e9)

    def since_start(t_s: np.ndarray) -> np.ndarray:
        return (np.round(t_s * 1e9) - start_ns) / 1e9

    shifted = {name: {**table, "t_s": since_start(table["t_s"])} for name, table in tables.items()}
    return shifted, (0.0, (round(window_s[1] * 1e9) - start_ns) / 1e9)


def _span_s(tables: dict[str, Table], column: str) -> float:
    values = [t[column] for t in tables.values() if len(t[column])]
    return float(max(v.max() for v in values) - min(v.min() for v in values)) if values else 0.0


def _by_axis(
    values: list[float | None] | None, axes: tuple[str, ...]
) -> dict[str, float | None] | None:
    return None if values is None else dict(zip(axes, values))


def flight_metrics(
    tables: dict[str, Table],
    *,
    scenario: str,
    observer: str,
    seed: int | None,
    completed: bool,
    wall_time_s: float | None = None,
    window_s: tuple[float, float] | None = None,
    hf_cutoff_hz: float = DEFAULTS["hf_cutoff_hz"],
    gust_start_s: float | None = None,
    hover_rad_s: float | None = None,
) -> dict[str, Any]:
    """All metrics of one flight.

    Parameters
    ----------
    tables : dict of str to Table
        The flight's tables (see :func:`attitude_errors`).
    scenario, observer : str
        Copied into the result.
    seed : int or None
        Noise seed, copied.
    completed : bool
        The caller's verdict (mission finished, no timeout); the result's
        ``completed`` is this and an empty envelope check.
    wall_time_s : float, optional
        Wall-clock duration; default the span of the recording's wall times.
    window_s : (float, float), optional
        Simulation-time window for tracking, estimate and actuator metrics, s.
        Default: :func:`analysis_window`.
    hf_cutoff_hz : float
        High-pass cut-off for ``actuator_hf_rms``, Hz.
    gust_start_s : float, optional
        The (first) gust's start in scenario time (s since arming, the simulator's clock in
        TRUTH): the gust metrics are measured from it. None: no gust, and they are None.
    hover_rad_s : float, optional
        The hover speed ``control_effort_rad2_s`` counts deviations from, rad/s; default that of
        ``configs/vehicle/crazyflie2.yaml``, ``sqrt(m g / (4 K_F))`` (eq. 6 at U_z = m g).

    Returns
    -------
    dict
        JSON-able: numbers are finite floats, unavailable metrics are None. Keys:
        ``scenario, observer, seed, completed, envelope_violations, sim_time_s,
        wall_time_s, window_s, rms_attitude_error_deg {roll, pitch, yaw},
        rms_position_error_m {x, y, z, norm}, max_position_error_m,
        disturbance_estimate_rms_error {roll, pitch, yaw} (N m),
        actuator_hf_rms (rad/s), actuator_hf_rms_per_rotor, actuator_hf_cutoff_hz,
        estimation_error {attitude_rms_deg, rate_rms_deg_s, position_rms_m, samples}`` (the
        imu rung's estimate against the truth, :mod:`gcs_tools.analysis.estimation`; None on the
        paper rung), the
        response metrics ``iae_position_m_s, itae_position_m_s2 {x, y, z, norm},
        iae_attitude_deg_s, itae_attitude_deg_s2 {roll, pitch, yaw}, control_effort_rad2_s,
        peak_tilt_deg, gust_peak_deviation_m, gust_recovery_time_s``, the landing's
        ``landing_final_descent_s, landing_touchdown_speed_m_s, landing_rebound_m`` (the whole
        flight, not the window: :func:`gcs_tools.analysis.response.landing`), and
        ``missing`` ({metric: why it is None}) when a metric could not be computed (a
        position component without a reference is None without an entry: nothing was
        asked of it).
    """
    absolute = window_s if window_s is not None else analysis_window(tables)
    all_tables = tables
    tables, window = _from_window_start(tables, absolute)

    def attitude() -> list[float | None]:
        error = attitude_errors(tables, window)[1]
        return [None if (r := _rms(error[:, k])) is None else math.degrees(r) for k in range(3)]

    def position() -> tuple[list[float | None], float | None, float | None]:
        error = position_errors(tables, window)[1]
        complete_rows = np.isfinite(error).all(axis=1)
        distance = np.linalg.norm(error[complete_rows], axis=1)
        worst = float(distance.max()) if distance.size else None
        return [_rms(error[:, k]) for k in range(3)], _rms(distance), worst

    def estimate() -> list[float | None]:
        error = estimate_errors(tables, window)[1]
        return [_rms(error[:, k]) for k in range(3)]

    def position_integrals() -> tuple:
        t_s, error = position_errors(tables, window)
        norm = np.linalg.norm(error, axis=1)      # NaN unless all three have a reference
        error = np.column_stack([error, norm])
        return tuple(response.integral_abs(t_s, error, weighted) for weighted in (False, True))

    def attitude_integrals() -> tuple:
        t_s, error = attitude_errors(tables, window)
        return tuple(response.integral_abs(t_s, np.degrees(error), weighted)
                     for weighted in (False, True))

    def effort() -> float | None:
        commands = fd.rotor_commands(tables)
        keep = _in_window(commands.t_s, window)
        hover = hover_rad_s if hover_rad_s is not None else _default_hover_rad_s()
        return response.control_effort(commands.t_s[keep], commands.values[keep], hover)

    def tilt() -> float | None:
        truth = fd.truth_attitude(tables)
        return response.peak_tilt_deg(truth.values[_in_window(truth.t_s, window)])

    def gust() -> tuple:
        clock = fd.scenario_time(tables)
        armed = np.flatnonzero(clock.values[:, 0] >= 0.0)
        if not armed.size:
            raise fd.MissingSignalError("no TRUTH sample after arming to place the gust on")
        at = clock.t_s[armed[0]] - clock.values[armed[0], 0] + gust_start_s
        t_pos, e_pos = position_errors(tables, window)
        asked = np.isfinite(e_pos).any(axis=0)
        if not asked.any():
            raise fd.MissingSignalError("no position reference in the window")
        deviation = np.linalg.norm(e_pos[:, asked], axis=1)
        end = float(t_pos[-1]) if window is None else window[1]
        reference = fd.interpolate(fd.position_reference(tables), t_pos)
        return response.gust_response(t_pos, deviation, at,
                                      response.gust_end_s(t_pos, reference, at, end))

    def landed() -> tuple:
        vertical = fd.truth_vertical(all_tables)
        return response.landing(vertical.t_s, vertical.values[:, 0], vertical.values[:, 1])

    violations = envelope_violations(tables, window)
    missing: dict[str, str] = {}
    att = _optional(attitude, "rms_attitude_error_deg", missing)
    pos = _optional(position, "rms_position_error_m", missing)
    est = _optional(estimate, "disturbance_estimate_rms_error", missing)
    state_est = _optional(lambda: estimation.estimation_errors(tables, window), "estimation_error",
                          missing)
    hf = _optional(lambda: actuator_hf_rms(tables, window, hf_cutoff_hz), "actuator_hf_rms",
                   missing)
    pos_int = _optional(position_integrals, "iae_position_m_s", missing)
    if pos_int is None:
        missing["itae_position_m_s2"] = missing["iae_position_m_s"]
    att_int = _optional(attitude_integrals, "iae_attitude_deg_s", missing)
    if att_int is None:
        missing["itae_attitude_deg_s2"] = missing["iae_attitude_deg_s"]
    work = _optional(effort, "control_effort_rad2_s", missing)
    peak_tilt = _optional(tilt, "peak_tilt_deg", missing)
    if gust_start_s is None:
        gusty = None
        missing["gust_peak_deviation_m"] = "the scenario has no gust (wind.gusts)"
    else:
        gusty = _optional(gust, "gust_peak_deviation_m", missing)
    if gusty is None:
        missing["gust_recovery_time_s"] = missing["gust_peak_deviation_m"]
    elif gusty[2]:
        missing["gust_recovery_time_s"] = gusty[2]
    land = _optional(landed, "landing_final_descent_s", missing)
    if land is None:
        missing["landing_touchdown_speed_m_s"] = missing["landing_final_descent_s"]
        missing["landing_rebound_m"] = missing["landing_final_descent_s"]
    if pos is None:
        missing["max_position_error_m"] = missing["rms_position_error_m"]
    if hf is None:
        missing["actuator_hf_rms_per_rotor"] = missing["actuator_hf_rms"]
    metrics = {
        "scenario": scenario,
        "observer": observer,
        "seed": seed,
        "completed": bool(completed) and not violations,
        "envelope_violations": violations,
        "sim_time_s": _span_s(all_tables, "t_s"),
        "wall_time_s": float(wall_time_s)
        if wall_time_s is not None
        else _span_s(all_tables, "wall_time_s"),
        "window_s": None if absolute is None else list(absolute),
        "rms_attitude_error_deg": _by_axis(att, _AXES_ATT),
        "rms_position_error_m": None
        if pos is None
        else {**dict(zip(_AXES_POS, pos[0])), "norm": pos[1]},
        "max_position_error_m": None if pos is None else pos[2],
        "disturbance_estimate_rms_error": _by_axis(est, _AXES_ATT),
        "actuator_hf_rms": None if hf is None else hf[0],
        "actuator_hf_rms_per_rotor": None if hf is None else hf[1],
        "actuator_hf_cutoff_hz": float(hf_cutoff_hz),
        "estimation_error": state_est,
        "iae_position_m_s": _by_axis(pos_int and pos_int[0], (*_AXES_POS, "norm")),
        "itae_position_m_s2": _by_axis(pos_int and pos_int[1], (*_AXES_POS, "norm")),
        "iae_attitude_deg_s": _by_axis(att_int and att_int[0], _AXES_ATT),
        "itae_attitude_deg_s2": _by_axis(att_int and att_int[1], _AXES_ATT),
        "control_effort_rad2_s": work,
        "peak_tilt_deg": peak_tilt,
        "gust_peak_deviation_m": None if gusty is None else gusty[0],
        "gust_recovery_time_s": None if gusty is None else gusty[1],
        "landing_final_descent_s": None if land is None else land[0],
        "landing_touchdown_speed_m_s": None if land is None else land[1],
        "landing_rebound_m": None if land is None else land[2],
    }
    if missing:      # only then (a flight without a gust always has the gust metrics' reason)
        metrics["missing"] = missing
    return metrics
