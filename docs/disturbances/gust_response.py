"""The gust metrics of a gust campaign's flights, measured over the gust and the hold after it
only (docs/disturbances.md, "A 2 m/s gust on a held way-point").

The campaign's own ``gust_peak_deviation_m`` and ``gust_recovery_time_s`` take the largest
deviation from the gust's start to the end of the flight's analysis window, and that window
holds the landing, whose deviation (about 0.29 m at touchdown on configs/scenarios/waypoint-gust.yaml)
is larger than the gust's. This script computes the same metrics with the same code
(:func:`gcs_tools.analysis.metrics.flight_metrics`, its gust response and its defaults: the 5 s
pre-gust RMS, twice it, for 1 s) from each kept log, over a window from arming to
``--after`` seconds past the gust's start, and checks that the position reference is the held
way-point from the pre-gust window to that end (a flight whose hold ends earlier is reported, not
measured). It writes ``DIR/gust_response.csv`` and prints a table per observer and force observer.

    python docs/disturbances/gust_response.py docs/results/gust [--after 20]
"""
import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from dobc_sitl_shared.config import load_scenario
from gcs_tools.analysis import flight_data as fd
from gcs_tools.analysis.metrics import analysis_window, flight_metrics
from gcs_tools.analysis.response import GUST_DEFAULTS, first_gust_s
from gcs_tools.logreader import read_log

HELD_M = 1e-6   # the position reference moves less than this over the measured stretch: held


def measure(log_path: Path, scenario: str, observer: str, seed: int, gust_s: float,
            after_s: float) -> dict:
    """The gust metrics of one kept log over arming .. gust + ``after_s`` (scenario time)."""
    log = read_log(log_path, names=fd.MESSAGES)
    tables = log.tables_for("gcs" if "gcs" in log.tables else None)
    start = analysis_window(tables)[0]           # the arming instant: scenario time 0
    window = (start, start + gust_s + after_s)
    reference = fd.position_reference(tables)
    t_ref = reference.t_s - start
    stretch = (t_ref >= gust_s - GUST_DEFAULTS["pre_s"]) & (t_ref <= gust_s + after_s)
    spread = float(np.ptp(reference.values[stretch], axis=0).max()) if stretch.any() else np.inf
    if spread > HELD_M:
        return {"held": False, "why": f"the reference moves {spread:.3g} m over the stretch"}
    m = flight_metrics(tables, scenario=scenario, observer=observer, seed=seed, completed=True,
                       window_s=window, gust_start_s=gust_s)
    return {"held": True, "why": m.get("missing", {}).get("gust_recovery_time_s", ""),
            "gust_peak_deviation_m": m["gust_peak_deviation_m"],
            "gust_recovery_time_s": m["gust_recovery_time_s"]}


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dir", type=Path, help="the campaign's --out folder (logs kept)")
    parser.add_argument("--after", type=float, default=20.0,
                        help="s after the gust's start the window ends (default 20)")
    args = parser.parse_args(argv)
    rows = pd.read_csv(args.dir / "results.csv")
    out = []
    for row in rows.itertuples(index=False):
        base = {"task_id": row.task_id, "scenario": row.scenario, "observer": row.observer,
                "seed": row.seed, "force_observer": row.force_observer,
                "completed": row.completed}
        log = "" if pd.isna(row.log) else str(row.log)
        if not log or not Path(log).exists():
            out.append({**base, "held": False, "why": f"no log ({log or 'not kept'})"})
            continue
        gust_s = first_gust_s(load_scenario(row.scenario).wind)
        out.append({**base, **measure(Path(log), row.scenario, row.observer, int(row.seed),
                                      gust_s, args.after)})
    frame = pd.DataFrame(out)
    frame.to_csv(args.dir / "gust_response.csv", index=False, float_format="%.17g")
    table = frame.groupby(["observer", "force_observer"], sort=False).agg(
        flights=("task_id", "size"), measured=("held", "sum"),
        peak_m=("gust_peak_deviation_m", "mean"), recovery_s=("gust_recovery_time_s", "mean"))
    print(table.to_string(float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main(sys.argv[1:])
