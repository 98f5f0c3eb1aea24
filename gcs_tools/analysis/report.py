"""Write ``report.md`` (metrics table, figures) and ``metrics.json`` for a set of flights.

The table has one row per flight, sorted by scenario, observer and seed, so the
observers of one scenario sit together; a metric that could not be computed is a dash
there, and the report says why under "Missing values". ``metrics.json`` is the list of
metrics dicts exactly as :func:`gcs_tools.analysis.metrics.flight_metrics` made them
(``null`` with its reason in ``missing``), strict JSON (:mod:`gcs_tools.strict_json`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .. import strict_json

__all__ = ["COLUMNS", "flight_label", "write_report"]

#: (header, path into the metrics dict, scale) of the report table's columns.
COLUMNS: tuple[tuple[str, tuple[str, ...], float], ...] = (
    ("RMS roll err [deg]", ("rms_attitude_error_deg", "roll"), 1.0),
    ("RMS pitch err [deg]", ("rms_attitude_error_deg", "pitch"), 1.0),
    ("RMS yaw err [deg]", ("rms_attitude_error_deg", "yaw"), 1.0),
    ("RMS pos err [m]", ("rms_position_error_m", "norm"), 1.0),
    ("RMS z err [m]", ("rms_position_error_m", "z"), 1.0),
    ("max pos err [m]", ("max_position_error_m",), 1.0),
    ("RMS d̂_φ err [µN m]", ("disturbance_estimate_rms_error", "roll"), 1e6),
    ("RMS d̂_θ err [µN m]", ("disturbance_estimate_rms_error", "pitch"), 1e6),
    ("RMS d̂_ψ err [µN m]", ("disturbance_estimate_rms_error", "yaw"), 1e6),
    ("rotor HF RMS [rad/s]", ("actuator_hf_rms",), 1.0),
)
_MISSING = "–"


def _lookup(metrics: Mapping[str, Any], path: tuple[str, ...]) -> Any:
    value: Any = metrics
    for key in path:
        value = value.get(key) if isinstance(value, Mapping) else None
    return value


def _cell(value: Any, scale: float) -> str:
    return _MISSING if value is None else f"{value * scale:.4g}"


def flight_label(m: Mapping[str, Any]) -> str:
    """A flight's controller and observer as the table and the figures name them: the observer
    alone for the paper's backstepping (or a metrics object that names no controller, as the
    paper's tables do), ``<controller>`` for a baseline without an observer, and
    ``<controller>+<observer>`` for a baseline with one (``docs/baselines.md``).

    Examples
    --------
    >>> flight_label({"observer": "cdobc", "controller": "backstepping"})
    'cdobc'
    >>> flight_label({"observer": "none", "controller": "pid"})
    'pid'
    >>> flight_label({"observer": "udebc", "controller": "se3"})
    'se3+udebc'
    """
    observer, controller = str(m.get("observer")), m.get("controller")
    if controller in (None, "backstepping"):
        return observer
    return str(controller) if observer == "none" else f"{controller}+{observer}"


def _table(metrics: Sequence[Mapping[str, Any]]) -> list[str]:
    baselines = any(m.get("controller") not in (None, "backstepping") for m in metrics)
    headers = ["scenario", "controller+observer" if baselines else "observer", "seed",
               "completed", "sim time [s]"] + [
        c[0] for c in COLUMNS
    ]
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    order = sorted(
        metrics, key=lambda m: (str(m.get("scenario")), flight_label(m), str(m.get("seed")))
    )
    for m in order:
        cells = [
            str(m.get("scenario")),
            flight_label(m),
            _MISSING if m.get("seed") is None else str(m["seed"]),
            "yes" if m.get("completed") else "**no**",
            _cell(m.get("sim_time_s"), 1.0),
        ] + [_cell(_lookup(m, path), scale) for _, path, scale in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _violations(metrics: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = []
    for m in metrics:
        for text in m.get("envelope_violations") or []:
            lines.append(
                f"- {m.get('scenario')} / {flight_label(m)} / seed {m.get('seed')}: {text}"
            )
    return ["", "## Envelope violations", "", *lines] if lines else []


def _missing(metrics: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = []
    for m in metrics:
        by_reason: dict[str, list[str]] = {}
        for metric, why in (m.get("missing") or {}).items():
            by_reason.setdefault(why, []).append(f"`{metric}`")
        for why, names in by_reason.items():
            lines.append(
                f"- {m.get('scenario')} / {flight_label(m)} / seed {m.get('seed')}: "
                f"{', '.join(names)}: {why}"
            )
    return ["", "## Missing values", "", *lines] if lines else []


def write_report(
    metrics: Sequence[Mapping[str, Any]],
    figures: Sequence[str | os.PathLike] | Mapping[str, Sequence[str | os.PathLike]],
    out_dir: str | os.PathLike,
    title: str = "Flight report",
) -> tuple[Path, Path]:
    """Write ``report.md`` and ``metrics.json`` into ``out_dir``.

    Parameters
    ----------
    metrics : sequence of dict
        One :func:`~gcs_tools.analysis.metrics.flight_metrics` dict per flight.
    figures : sequence of path, or mapping of section title to paths
        PNGs to embed (linked relative to ``out_dir``), e.g. ``{"attitude
        scenario": [...], "waypoint scenario": [...]}``.
    out_dir : path-like
        Created if missing.
    title : str
        The report's heading.

    Returns
    -------
    report_md, metrics_json : Path

    Raises
    ------
    strict_json.NonFiniteError
        A NaN or infinity in ``metrics`` (naming where), before anything is written.
    """
    out = Path(out_dir)
    metrics_json = out / "metrics.json"
    # First, so that a value JSON cannot hold stops the report before either file is written.
    metrics_text = strict_json.dumps(list(metrics), what=str(metrics_json), indent=2) + "\n"
    out.mkdir(parents=True, exist_ok=True)
    sections = {"Figures": figures} if not isinstance(figures, Mapping) else figures
    cutoffs = sorted(
        {m["actuator_hf_cutoff_hz"] for m in metrics if m.get("actuator_hf_cutoff_hz") is not None}
    )
    cutoff_text = ", ".join(f"{c:g}" for c in cutoffs) or _MISSING
    lines = [
        f"# {title}",
        "",
        f"{len(metrics)} flights. Definitions, frames and units: `docs/metrics.md`. "
        f"Rotor HF RMS: rotor-speed commands high-passed at {cutoff_text} Hz. "
        f"{_MISSING}: not available in that flight (why, where a metric could not be computed: "
        "Missing values).",
        "",
        *_table(metrics),
        *_violations(metrics),
        *_missing(metrics),
    ]
    for section, paths in sections.items():
        lines += ["", f"## {section}", ""]
        for path in paths:
            rel = Path(os.path.relpath(Path(path).resolve(), out.resolve())).as_posix()
            lines += [f"![{Path(path).stem}]({rel})", ""]
    report_md = out / "report.md"
    report_md.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    metrics_json.write_text(metrics_text, encoding="utf-8")
    return report_md, metrics_json
