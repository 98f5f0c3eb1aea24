"""``gcs compare``: fly every controller x observer x scenario x seed through spawned SITLs and
report.

A small campaign on the campaign engine (:func:`gcs_tools.campaign.engine.run_on_cluster`: a Dask
LocalCluster of ``--jobs`` worker processes), so there is one way to fly many flights. Each
flight has its own simulator and autopilot on private ports (``gcs_tools/spawn.py``), so ``--jobs
N`` flights proceed side by side (on this 2-core machine two at once is the useful maximum: each
SITL keeps about one core busy in lockstep). Outputs in DIR:
``logs/<scenario>-<observer>-s<seed>.mcap`` (``<scenario>-<controller>-<observer>-s<seed>.mcap``
for a baseline controller), ``figures/<scenario>/*.png`` (one line per controller and observer,
first seed), ``report.md`` and ``metrics.json``.

Controllers (``--controllers``, default ``backstepping``): each is set as ``CTRL_TYPE`` before
arming, as ``gcs fly --controller`` does, and flown with each observer; a controller that takes
no observer (``indi``) is refused beside any observer but ``none``, as a campaign SPEC is. The
table and the figures label a flight ``<observer>`` for backstepping (today's reports,
unchanged), ``<controller>`` or ``<controller>+<observer>`` for a baseline
(:func:`gcs_tools.analysis.report.flight_label`).
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from dobc_sitl_shared.controllers import CONTROLLERS, CTRL_TYPE
from dobc_sitl_shared.observers import OBSERVERS

from . import strict_json
from .analysis.report import flight_label
from .run_flight import fly_once

__all__ = ["run_comparison", "OBSERVERS", "CONTROLLERS", "SCENARIOS"]

SCENARIOS = ("attitude", "waypoint", "trajectory")


def _choose(text: str, known: tuple[str, ...], what: str, files: bool = True) -> list[str]:
    if text == "all":
        return list(known)
    chosen = [t.strip() for t in text.split(",") if t.strip()]
    unknown = [c for c in chosen
               if c not in known and not (files and c.endswith((".yaml", ".yml")))]
    if unknown or not chosen:
        raise ValueError(f"unknown {what} {', '.join(unknown) or '(none given)'}; "
                         f"choose from {', '.join(known)} or 'all'")
    return chosen


def _fly(job):
    """Worker: one flight; returns its metrics (or a failed record with the reason)."""
    scenario, controller, observer, seed, speed, log_path = job
    params = None if controller == "backstepping" else {CTRL_TYPE: CONTROLLERS.index(controller)}
    try:
        return fly_once(scenario, observer, seed, speed, log_path, spawn=True, quiet=True,
                        params=params)
    except Exception as exc:   # one failed flight must not lose the others: record it
        return _failed(scenario, controller, observer, seed, exc, log_path)


def _failed(scenario, controller, observer, seed, exc, log_path) -> dict:
    return {"scenario": Path(scenario).stem, "observer": observer, "controller": controller,
            "seed": seed, "completed": False, "reason": f"{type(exc).__name__}: {exc}",
            "log": log_path}


def _check_pairs(controllers: list[str], observers: list[str]) -> None:
    """Refuse a controller that takes no observer beside an observer, with the reason (the
    autopilot's own refusal, ``autopilot/flight_controller.py``, as ``gcs campaign`` does)."""
    from autopilot.control.registry import IMPLEMENTED, check
    from autopilot.parameters import ParamError
    flown = [o for o in observers if o != "none"]
    for name in controllers:
        try:
            check(name)
        except ParamError as exc:
            raise ValueError(exc.reason) from None
        refusal = getattr(IMPLEMENTED[name], "observer_refusal", "")
        if refusal and flown:
            raise ValueError(f"controller {name} takes no observer ({flown[0]} is listed): "
                             f"{refusal}; compare it with --observers none")


def _log_name(scenario: str, controller: str, observer: str, seed: int) -> str:
    stem = Path(scenario).stem
    if controller == "backstepping":
        return f"{stem}-{observer}-s{seed}.mcap"
    return f"{stem}-{controller}-{observer}-s{seed}.mcap"


def run_comparison(observers: str, scenarios: str, seeds: int, jobs: int, speed: str,
                   out_dir: str, stream=sys.stderr, controllers: str = "backstepping") -> list[dict]:
    """Fly the combinations, write figures, logs, ``report.md`` and ``metrics.json``.

    Returns the list of metrics objects, in a stable order (scenario, controller, observer,
    seed).
    """
    chosen_obs = _choose(observers, OBSERVERS, "observer")
    chosen_ctrl = _choose(controllers, CONTROLLERS, "controller", files=False)
    _check_pairs(chosen_ctrl, chosen_obs)
    chosen_sc = _choose(scenarios, SCENARIOS, "scenario")
    if seeds < 1 or jobs < 1:
        raise ValueError("--seeds and --jobs must be at least 1")
    out = Path(out_dir)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    combos = [(sc, ct, ob, seed) for sc in chosen_sc for ct in chosen_ctrl for ob in chosen_obs
              for seed in range(seeds)]
    results: dict[tuple, dict] = {}
    wall0 = time.monotonic()
    jobs_list = [(sc, ct, ob, seed, speed, str(out / "logs" / _log_name(sc, ct, ob, seed)))
                 for sc, ct, ob, seed in combos]

    def collect(i, metrics, client):
        key = combos[i]
        if isinstance(metrics, Exception):     # _fly records failures itself; this is the cluster
            metrics = _failed(*key, metrics, jobs_list[i][5])
        results[key] = metrics
        done = len(results)
        pos = (metrics.get("rms_position_error_m") or {}).get("norm")
        att = (metrics.get("rms_attitude_error_deg") or {}).get("roll")
        state = "completed" if metrics.get("completed") else \
            f"NOT completed ({metrics.get('reason', 'see metrics')})"
        print(f"[{done}/{len(combos)}] {key[0]} / {flight_label(metrics)} / seed {key[3]}: {state}; "
              f"rms roll {att if att is None else round(att, 3)} deg, rms position "
              f"{pos if pos is None else round(pos, 3)} m  ({time.monotonic() - wall0:.0f} s)",
              file=stream, flush=True)
        # Written as flights finish, so an interrupted comparison keeps what it flew.
        partial = out / "metrics.partial.json"
        partial.write_text(strict_json.dumps(list(results.values()), what=str(partial), indent=1))

    from .campaign.engine import run_on_cluster
    run_on_cluster(_fly, jobs_list, "local", min(jobs, len(combos)), stream=stream,
                   on_result=collect)
    ordered = [results[k] for k in combos]
    figures = _figures(ordered, out)
    from .analysis.report import write_report
    title = "Observer comparison" if chosen_ctrl == ["backstepping"] else \
        "Controller and observer comparison"
    write_report(ordered, figures, out, title=title)
    return ordered


def _figures(metrics: list[dict], out: Path) -> dict[str, list]:
    """Per scenario, the paper's figures with one line per controller and observer (first seed
    of each), labelled as the table labels them."""
    from .analysis.plots import plot_all
    from .logreader import read_log
    by_scenario: dict[str, dict] = {}
    for m in metrics:
        if m.get("log") and os.path.exists(m["log"]) and flight_label(m) not in \
                by_scenario.setdefault(m["scenario"], {}):
            try:
                by_scenario[m["scenario"]][flight_label(m)] = read_log(m["log"]).tables_for("gcs")
            except ValueError:
                continue
    sections = {}
    for scenario, logs in by_scenario.items():
        if logs:
            sections[f"{scenario} scenario"] = plot_all(logs, out / "figures" / scenario)
    return sections
