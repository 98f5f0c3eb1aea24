"""``gcs compare --controllers`` (issue 25): the baselines flown beside backstepping, each flight's
metrics naming the controller the autopilot reported (``CTRL_TYPE`` read over MAVLink before
arming), the table and the figures labelling controller and observer.

One flight through a spawned SITL: the one-second scenario (``tests/scenarios/one-second.yaml``)
flown by the firmware's PID with CDOBC (backstepping's flights, labelled and named as before, are
``tests/test_compare.py``'s).
"""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from gcs_tools.analysis.report import flight_label
from gcs_tools.compare import run_comparison

ROOT = Path(__file__).resolve().parent.parent
ONE_SECOND = Path(__file__).parent / "scenarios" / "one-second.yaml"


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "compare", "--controllers",
                          "pid", "--observers", "cdobc", "--scenarios",
                          str(ONE_SECOND), "--out", str(out)],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-2000:]
    return out


def test_each_flight_names_the_controller_the_autopilot_flew(compared):
    (flight,) = json.loads((compared / "metrics.json").read_text())
    assert (flight["controller"], flight["observer"]) == ("pid", "cdobc")
    assert flight["completed"] is True, flight.get("reason")
    # keys in the order of docs/results/metrics.json: the controller next to the observer
    assert list(flight)[:4] == ["scenario", "observer", "controller", "seed"]
    assert Path(flight["log"]).name == "one-second-pid-cdobc-s0.mcap"
    from gcs_tools.logreader import read_log
    assert read_log(flight["log"]).metadata["autopilot"]["controller"] == "pid"
    # and the metrics recomputed from the log name it too
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "log", "metrics", flight["log"],
                          "--json"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-2000:]
    again = json.loads(run.stdout.strip().splitlines()[-1])
    assert (again["controller"], again["observer"]) == ("pid", "cdobc")
    assert list(again)[:3] == ["scenario", "observer", "controller"]


def test_the_report_labels_controller_and_observer(compared):
    report = (compared / "report.md").read_text()
    assert report.startswith("# Controller and observer comparison")
    assert "| scenario | controller+observer | seed |" in report
    rows = [line.split(" | ")[1] for line in report.splitlines() if line.startswith("| one-second")]
    assert rows == ["pid+cdobc"]


def test_labels():
    assert flight_label({"observer": "cdobc"}) == "cdobc"           # the paper's tables
    assert flight_label({"observer": "cdobc", "controller": "backstepping"}) == "cdobc"
    assert flight_label({"observer": "none", "controller": "se3"}) == "se3"
    assert flight_label({"observer": "udebc", "controller": "pid"}) == "pid+udebc"


@pytest.mark.parametrize("controllers, observers, message", [
    ("lqr", "none", "unknown controller lqr; choose from backstepping, pid, mellinger, indi, se3 "
                    "or 'all'"),
    ("indi", "none,cdobc", "controller indi takes no observer (cdobc is listed): "),
])
def test_a_bad_choice_is_refused_before_any_flight(tmp_path, controllers, observers, message):
    with pytest.raises(ValueError) as err:
        run_comparison(observers, str(ONE_SECOND), 1, 1, "max", str(tmp_path / "out"),
                       controllers=controllers)
    assert str(err.value).startswith(message), err.value
    assert not (tmp_path / "out").exists()
