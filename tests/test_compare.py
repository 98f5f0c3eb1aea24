"""``gcs compare`` (``gcs_tools/compare.py``): a real comparison, one spawned SITL, its outputs.

The scenario is one second long (``tests/scenarios/one-second.yaml``), shorter than the 2 s the
rotor high-frequency metric needs: that metric must be ``null`` in ``metrics.json`` (strict JSON,
no NaN), with its reason in the metrics and in ``report.md``.
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_tools.analysis.estimation import NO_ESTIMATE

ROOT = Path(__file__).resolve().parent.parent
ONE_SECOND = Path(__file__).parent / "scenarios" / "one-second.yaml"
REASON = ("the analysis window holds 0.51 s of rotor commands, shorter than the 2 s "
          "high-frequency window (10 periods of the 5 Hz cut-off)")


def _strict(text: str):
    """json.loads refusing NaN and infinities (Python's parser takes them by default)."""
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "compare", "--observers", "cdobc",
                          "--scenarios", str(ONE_SECOND), "--out", str(out), "--json"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-2000:]
    return out, run


def test_a_scenario_shorter_than_the_hf_window_gives_null_with_its_reason(compared):
    out, run = compared
    (metrics,) = _strict((out / "metrics.json").read_text())
    assert metrics["completed"] is True and metrics["scenario"] == "one-second"
    assert metrics["window_s"][1] - metrics["window_s"][0] == pytest.approx(0.5, abs=1e-9)
    assert metrics["actuator_hf_rms"] is None and metrics["actuator_hf_rms_per_rotor"] is None
    no_gust = "the scenario has no gust (wind.gusts)"
    assert metrics["missing"] == {"actuator_hf_rms": REASON, "actuator_hf_rms_per_rotor": REASON,
                                  "gust_peak_deviation_m": no_gust, "gust_recovery_time_s": no_gust,
                                  "estimation_error": NO_ESTIMATE,     # a paper-rung flight
                                  **{key: "the vehicle never rose to 0.15 m"   # one second
                                     for key in ("landing_final_descent_s", "landing_rebound_m",
                                                 "landing_touchdown_speed_m_s")}}
    # The other metrics of the same window are there: level references, no disturbance.
    assert 0.0 <= metrics["rms_attitude_error_deg"]["roll"] < 1e-3
    assert metrics["rms_position_error_m"]["z"] > 0.0
    # The partial file written as flights finish, and --json's line, are strict JSON too.
    assert _strict((out / "metrics.partial.json").read_text()) == [metrics]
    assert _strict(run.stdout.strip().splitlines()[-1]) == [metrics]


def test_the_report_says_why_the_value_is_missing(compared):
    out, _ = compared
    report = (out / "report.md").read_text()
    row = next(line for line in report.splitlines() if line.startswith("| one-second | cdobc |"))
    assert row.rstrip(" |").endswith("–")                 # the table's last column: rotor HF RMS
    # One line a reason under the heading (the estimator's and the gust's come with it).
    missing = report.split("## Missing values\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert ("- one-second / cdobc / seed 0: `actuator_hf_rms`, "
            f"`actuator_hf_rms_per_rotor`: {REASON}") in missing
    assert ("- one-second / cdobc / seed 0: `gust_peak_deviation_m`, `gust_recovery_time_s`: "
            "the scenario has no gust (wind.gusts)") in missing
