"""The paper's figures from one flight log or several (one line per observer).

Each function takes ``{label: tables}`` (each flight's tables, from
:meth:`gcs_tools.logreader.FlightLog.merged_tables` or ``tables_for``) and an output
directory, writes one PNG and returns its path. Matplotlib is imported when a figure
is drawn, through its object API on the Agg canvas (no pyplot, no global backend
switch), so the rest of ``gcs_tools`` works without it.

Angles are drawn in degrees in the paper's frames (ZYX Euler of FLU in ENU), positions
in ENU metres, torques in mN m, rotor speeds in rad/s. Time runs from the start of
each flight's analysis window (arming: ``metrics.analysis_window``), which is scenario
time: flights that armed at different simulation times overlay, and their
disturbances line up. References (dashed black) come from the first log that has
them: the flights compared share a scenario.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from gcs_tools.analysis import flight_data as fd
from gcs_tools.analysis.metrics import analysis_window, attitude_errors
from gcs_tools.logreader import Table

__all__ = [
    "plot_attitude_altitude",
    "plot_roll_zoom",
    "plot_rotor_speeds",
    "plot_position",
    "plot_position_3d",
    "plot_disturbance",
    "plot_all",
]

Logs = dict[str, dict[str, Table]]
_TIME_LABEL = "flight time [s] (0: arming)"
_REFERENCE_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.0, "label": "reference"}
_DPI = 120


def _figure(
    rows: int, cols: int = 1, height_per_row: float = 2.2, **subplot_kw: Any
) -> tuple[Any, Any]:
    from matplotlib.figure import Figure  # lazy: matplotlib is an optional dependency

    fig = Figure(figsize=(9.0, 1.0 + height_per_row * rows), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False, subplot_kw=subplot_kw or None)
    return fig, axes[:, 0]


def _save(fig: Any, out_dir: str | os.PathLike, name: str) -> Path:
    path = Path(out_dir) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    return path


def _origin(tables: dict[str, Table]) -> float:
    window = analysis_window(tables)
    return 0.0 if window is None else window[0]


def _series(logs: Logs, get: Callable[[dict[str, Table]], fd.Signal]) -> dict[str, fd.Signal]:
    """Each log's signal, time-shifted to its origin; logs without it are left out."""
    out = {}
    for label, tables in logs.items():
        try:
            sig = get(tables)
        except fd.MissingSignalError:
            continue
        out[label] = fd.Signal(sig.t_s - _origin(tables), sig.values)
    return out


def _clip(sig: fd.Signal, window_s: tuple[float, float]) -> fd.Signal:
    inside = (sig.t_s >= window_s[0]) & (sig.t_s <= window_s[1])
    return fd.Signal(sig.t_s[inside], sig.values[inside])


def _first(series: dict[str, fd.Signal]) -> fd.Signal | None:
    return next(iter(series.values()), None)


def _require(series: dict[str, fd.Signal], what: str) -> None:
    if not series:
        raise fd.MissingSignalError(f"no log has {what}")


def _time_plot(
    logs: Logs,
    out_dir: str | os.PathLike,
    name: str,
    title: str,
    get: Callable[[dict[str, Table]], fd.Signal],
    rows: list[tuple[int, str, float]],
    reference: Callable[[dict[str, Table]], fd.Signal] | None = None,
    window_s: tuple[float, float] | None = None,
) -> Path:
    """One subplot per (column, y label, scale) of ``get``'s values, against time."""
    series = _series(logs, get)
    _require(series, title.lower())
    ref = _first(_series(logs, reference)) if reference else None
    if window_s is not None:
        # Drop what is outside, so that the y axis scales to what is shown.
        series = {label: _clip(sig, window_s) for label, sig in series.items()}
        ref = None if ref is None else _clip(ref, window_s)
    fig, axes = _figure(len(rows))
    for ax, (column, ylabel, scale) in zip(axes, rows):
        for label, sig in series.items():
            ax.plot(sig.t_s, sig.values[:, column] * scale, linewidth=1.0, label=label)
        if ref is not None:
            ax.plot(ref.t_s, ref.values[:, column] * scale, **_REFERENCE_STYLE)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(_TIME_LABEL)
    axes[0].legend(loc="upper right", fontsize="small", ncols=min(4, len(series) + 1))
    fig.suptitle(title)
    return _save(fig, out_dir, name)


def plot_attitude_altitude(logs: Logs, out_dir: str | os.PathLike) -> Path:
    """Roll, pitch, yaw and altitude against their references (paper Figs 10, 15, 19)."""
    deg = 180.0 / np.pi

    def with_altitude(attitude: fd.Signal, position: Callable[[], fd.Signal]) -> fd.Signal:
        try:
            z = fd.interpolate(position(), attitude.t_s)[:, 2:3]
        except fd.MissingSignalError:
            z = np.full((len(attitude.t_s), 1), np.nan)  # still draw the attitude
        return fd.Signal(attitude.t_s, np.hstack([attitude.values, z]))

    def truth(tables: dict[str, Table]) -> fd.Signal:
        return with_altitude(fd.truth_attitude(tables), lambda: fd.truth_position(tables))

    def reference(tables: dict[str, Table]) -> fd.Signal:
        return with_altitude(fd.attitude_reference(tables), lambda: fd.position_reference(tables))

    rows = [
        (0, "roll φ [deg]", deg),
        (1, "pitch θ [deg]", deg),
        (2, "yaw ψ [deg]", deg),
        (3, "altitude z [m]", 1.0),
    ]
    return _time_plot(
        logs,
        out_dir,
        "attitude_altitude.png",
        "Attitude and altitude (paper Figs 10, 15, 19)",
        truth,
        rows,
        reference,
    )


def plot_roll_zoom(
    logs: Logs, out_dir: str | os.PathLike, window_s: tuple[float, float] | None = None
) -> Path:
    """Roll against its reference over a short window (paper Fig. 11).

    Parameters
    ----------
    logs : dict of str to tables
    out_dir : path-like
    window_s : (float, float), optional
        Window in plot time (s since arming). Default: 4 s around the instant
        where the roll errors of the observers differ most (backstepping alone,
        ``none``, left out of the choice when observers are present: its steady
        offset would always win).
    """
    if window_s is None:
        window_s = _widest_spread_window(logs, half_width_s=2.0)
    rows = [(0, "roll φ [deg]", 180.0 / np.pi)]
    return _time_plot(
        logs,
        out_dir,
        "roll_zoom.png",
        "Roll, zoomed (paper Fig. 11)",
        fd.truth_attitude,
        rows,
        fd.attitude_reference,
        window_s,
    )


def _widest_spread_window(logs: Logs, half_width_s: float) -> tuple[float, float]:
    """Window around the largest spread of roll error between logs, on a common 100 Hz grid."""
    series = {}
    for label, tables in logs.items():
        try:
            t_s, error = attitude_errors(tables)
        except fd.MissingSignalError:
            continue
        if len(t_s) >= 2:
            series[label] = (t_s - _origin(tables), np.nan_to_num(error[:, 0]))
    centre = spread_centre(series)
    return (centre - half_width_s, centre + half_width_s)


def spread_centre(series: dict[str, tuple[np.ndarray, np.ndarray]]) -> float:
    """The time at which the roll errors of ``{label: (t_s, roll)}`` differ most.

    ``none`` (backstepping alone) is left out when observers are present; one series gives the
    time of its largest error; no series gives 0.
    """
    observers = {k: v for k, v in series.items() if k != "none"}
    series = observers or series
    if not series:
        return 0.0
    if len(series) == 1:
        ((t, roll),) = series.values()
        return float(t[np.abs(roll).argmax()])
    start = max(float(t[0]) for t, _ in series.values())
    end = min(float(t[-1]) for t, _ in series.values())
    if end <= start:
        return start
    grid = np.arange(start, end, 0.01)
    stack = np.array([np.interp(grid, t, roll) for t, roll in series.values()])
    return float(grid[(stack.max(axis=0) - stack.min(axis=0)).argmax()])


def plot_rotor_speeds(logs: Logs, out_dir: str | os.PathLike) -> Path:
    """Commanded rotor speeds 1..4 (paper Figs 12, 16, 20)."""
    rows = [(k, f"Ω_d{k + 1} [rad/s]", 1.0) for k in range(4)]
    return _time_plot(
        logs,
        out_dir,
        "rotor_speeds.png",
        "Rotor speed commands (paper Figs 12, 16, 20)",
        fd.rotor_commands,
        rows,
    )


def plot_position(logs: Logs, out_dir: str | os.PathLike) -> Path:
    """x, y, z against their references in time (paper Figs 17, 21)."""
    rows = [(0, "x (East) [m]", 1.0), (1, "y (North) [m]", 1.0), (2, "z (Up) [m]", 1.0)]
    return _time_plot(
        logs,
        out_dir,
        "position.png",
        "Position (paper Figs 17, 21)",
        fd.truth_position,
        rows,
        fd.position_reference,
    )


def plot_disturbance(logs: Logs, out_dir: str | os.PathLike) -> Path:
    """Disturbance estimates against the true disturbance (dashed black)."""
    series = _series(logs, fd.disturbance_estimate)
    _require(series, "a disturbance estimate")
    truth = _first(_series(logs, fd.true_disturbance))
    fig, axes = _figure(3)
    milli = 1e3  # the Crazyflie's torques are below 1e-3 N m (tau_max, Table A1)
    for ax, k, symbol in zip(axes, range(3), ("φ", "θ", "ψ")):
        for label, sig in series.items():
            ax.plot(sig.t_s, sig.values[:, k] * milli, linewidth=1.0, label=f"{label} estimate")
        if truth is not None:
            ax.plot(
                truth.t_s,
                truth.values[:, k] * milli,
                **{**_REFERENCE_STYLE, "label": "true disturbance"},
            )
        ax.set_ylabel(f"d_{symbol} [mN m]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(_TIME_LABEL)
    axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle("Disturbance estimate against the true disturbance")
    return _save(fig, out_dir, "disturbance.png")


def plot_position_3d(logs: Logs, out_dir: str | os.PathLike) -> Path:
    """The trajectory in 3D against the reference path (paper Figs 18, 22)."""
    series = _series(logs, fd.truth_position)
    _require(series, "a truth position")
    ref = _first(_series(logs, fd.position_reference))
    from matplotlib.figure import Figure  # lazy: matplotlib is an optional dependency

    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for label, sig in series.items():
        ax.plot(sig.values[:, 0], sig.values[:, 1], sig.values[:, 2], linewidth=1.0, label=label)
    if ref is not None:
        ax.plot(ref.values[:, 0], ref.values[:, 1], ref.values[:, 2], **_REFERENCE_STYLE)
    ax.set_xlabel("x (East) [m]")
    ax.set_ylabel("y (North) [m]")
    ax.set_zlabel("z (Up) [m]")
    ax.legend(loc="upper left", fontsize="small")
    fig.suptitle("Trajectory (paper Figs 18, 22)")
    return _save(fig, out_dir, "position_3d.png")


def plot_all(logs: Logs, out_dir: str | os.PathLike) -> list[Path]:
    """Every figure whose signals at least one log carries.

    Parameters
    ----------
    logs : dict of str to tables
        ``{label: tables}``, e.g. ``{"cdobc": ..., "udebc": ...}``.
    out_dir : path-like
        Created if missing.

    Returns
    -------
    list of Path
        The PNGs written, in the order above.
    """
    paths = []
    for plot in (
        plot_attitude_altitude,
        plot_roll_zoom,
        plot_rotor_speeds,
        plot_position,
        plot_position_3d,
        plot_disturbance,
    ):
        try:
            paths.append(plot(logs, out_dir))
        except fd.MissingSignalError:
            continue
    return paths
