"""One task of a campaign, as a Dask worker runs it: one real flight through a spawned SITL.

The worker writes the task's scenario (the file's contents with the simulator factors applied)
to a private folder, flies it with :func:`gcs_tools.run_flight.fly_once` (a simulator and an
autopilot of its own, on ports the kernel gives it, the autopilot parameters set over MAVLink
before arming) and returns one row of the results table: the task's inputs, the metrics
flattened to columns, and ``diverged``. A flight that fails is a row too, with its reason: it
never raises, so one bad flight never stops a campaign.
"""
from __future__ import annotations

import math
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path

import numpy as np

from ..analysis import flight_data as fd
from ..logreader import read_log
from ..run_flight import fly_once
from .identity import scenario_text
from .spec import Task, project_version

__all__ = ["run_task", "flatten_metrics", "DIVERGED_TILT_DEG", "DIVERGED_POSITION_M"]

DIVERGED_TILT_DEG = 60.0
"""A flight whose true roll or pitch went beyond this diverged."""
DIVERGED_POSITION_M = 10.0
"""A flight whose position error (any axis, in the metrics window) went beyond this diverged."""


def flatten_metrics(metrics: dict) -> dict:
    """A metrics object as flat columns: ``rms_position_error_m.norm``, ``actuator_hf_rms``...

    Lists of numbers become ``name.0``, ``name.1``...; the envelope violations one string.
    """
    out = {}
    for key, value in metrics.items():
        if key in ("scenario", "observer", "seed", "window_s", "log"):
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                out[f"{key}.{sub}"] = v
        elif key == "envelope_violations":
            out[key] = "; ".join(value)
        elif isinstance(value, list):
            for i, v in enumerate(value):
                out[f"{key}.{i}"] = v
        else:
            out[key] = value
    return out


def _max_tilt_deg(tables=None, log_path: str | None = None) -> float | None:
    """Largest true |roll| or |pitch| of a flight, deg, from its tables (or its log)."""
    try:
        if tables is None:
            tables = read_log(log_path).tables_for("gcs")
        att = fd.truth_attitude(tables)
        return float(np.degrees(np.nanmax(np.abs(att.values[:, :2]))))
    except Exception:     # no truth in a log cut short: unknown, not zero
        return None


def _diverged(row: dict) -> bool:
    """Attitude beyond 60 deg, position error beyond 10 m, or a crash (the autopilot disarmed
    the vehicle before the end of its mission: it landed, or fell, where it should not have)."""
    tilt, pos = row.get("max_tilt_deg"), row.get("max_position_error_m")
    if tilt is not None and tilt > DIVERGED_TILT_DEG:
        return True
    if pos is not None and pos > DIVERGED_POSITION_M:
        return True
    return not row.get("completed") and "disarmed" in str(row.get("reason", ""))


def run_task(task: Task, out_dir: str | None = None) -> dict:
    """Fly ``task`` and return its row of the results table (never raises for a bad flight).

    Parameters
    ----------
    task : Task
    out_dir : str, optional
        The campaign's folder: kept logs are moved to ``out_dir/logs`` when this machine can
        write there (one machine, or a shared file system); else they stay in this machine's
        temporary folder, and the row's ``log`` says ``host:path``.

    Returns
    -------
    dict
        ``task_id``, ``scenario``, ``observer``, ``seed``, one column per factor, ``flight_id``
        (the flight's identity, :mod:`.identity`), ``completed``,
        ``diverged``, ``failed`` (an error, not a flight result), ``reason``, the metrics'
        columns, ``max_tilt_deg``, ``log``, ``host``, ``version``.
    """
    work = Path(tempfile.mkdtemp(prefix=f"campaign-{task.task_id}-"))
    row = {"task_id": task.task_id, "scenario": task.scenario, "observer": task.observer,
           "seed": task.seed, **task.factors, "flight_id": task.flight_id}
    wall0 = time.monotonic()
    log_path = work / f"{task.scenario}-{task.observer}-s{task.seed}-{task.task_id}.mcap"
    tilt = []
    try:
        scenario_path = work / f"{task.scenario}.yaml"
        scenario_path.write_text(scenario_text(task.scenario_yaml))
        metrics = fly_once(str(scenario_path), task.observer, task.seed, task.speed,
                           str(log_path), spawn=True, quiet=True, params=task.params,
                           on_tables=lambda tables: tilt.append(_max_tilt_deg(tables)))
        row.update(flatten_metrics(metrics))
        row["failed"] = False
        row["reason"] = metrics.get("reason", "")
    except Exception as exc:       # a failed flight is a result with its reason
        row.update(completed=False, failed=True, reason=f"{type(exc).__name__}: {exc}")
    row["task_wall_time_s"] = time.monotonic() - wall0
    if tilt:
        row["max_tilt_deg"] = tilt[0]
    else:        # the flight failed before its log was read: what the log has, if anything
        row["max_tilt_deg"] = _max_tilt_deg(log_path=str(log_path)) if log_path.exists() else None
    row["diverged"] = _diverged(row)
    keep = task.keep_logs == "all" or (task.keep_logs == "failed" and
                                       (not row.get("completed") or row["diverged"]))
    row["log"] = ""
    if keep and log_path.exists():
        row["log"] = _keep(log_path, out_dir)
    row["host"] = socket.gethostname()
    row["version"] = project_version()
    shutil.rmtree(work, ignore_errors=True)
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}


def _keep(log_path: Path, out_dir: str | None) -> str:
    if out_dir:
        try:
            dest = Path(out_dir) / "logs"
            dest.mkdir(parents=True, exist_ok=True)
            return str(shutil.move(str(log_path), dest / log_path.name))
        except OSError:
            pass
    keep_dir = Path(tempfile.gettempdir()) / "campaign-logs"
    keep_dir.mkdir(exist_ok=True)
    moved = shutil.move(str(log_path), keep_dir / log_path.name)
    return f"{socket.gethostname()}:{os.fspath(moved)}"
