"""Figures and report from synthetic logs: files exist, are real PNGs, report links them."""

import json
import math

import numpy as np
import pytest
from flight_synth import Flight, write_flight

from gcs_tools.analysis.flight_data import MissingSignalError
from gcs_tools.analysis.metrics import flight_metrics
from gcs_tools.analysis.plots import plot_all, plot_disturbance, plot_roll_zoom, spread_centre
from gcs_tools.analysis.report import write_report
from gcs_tools.strict_json import NonFiniteError

pytest.importorskip("matplotlib")

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("plots")
    return {
        "cdobc": write_flight(
            d / "a.mcap", Flight(duration_s=4.0, attitude_offset_rad=(0.02, 0.0, 0.0))
        ),
        "udebc": write_flight(
            d / "b.mcap", Flight(duration_s=4.0, rotor_sine=(30.0, 25.0), with_estimate=False)
        ),
    }


@pytest.fixture(scope="module")
def figures(logs, tmp_path_factory):
    return plot_all(logs, tmp_path_factory.mktemp("figs"))


def test_all_figures_are_written_as_pngs(figures):
    names = [p.name for p in figures]
    assert names == [
        "attitude_altitude.png",
        "roll_zoom.png",
        "rotor_speeds.png",
        "position.png",
        "position_3d.png",
        "disturbance.png",
    ]
    for path in figures:
        data = path.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000  # drawn, not an empty canvas


def test_figures_need_their_signals(logs, tmp_path):
    with pytest.raises(MissingSignalError):
        plot_disturbance({"udebc": logs["udebc"]}, tmp_path)  # that log has no estimate
    assert [p.name for p in plot_all({"udebc": logs["udebc"]}, tmp_path)][-1] == "position_3d.png"
    assert plot_roll_zoom(logs, tmp_path, window_s=(1.0, 2.0)).stat().st_size > 10_000


def test_report_embeds_figures_and_writes_metrics(logs, figures, tmp_path):
    metrics = [
        flight_metrics(tables, scenario="attitude", observer=label, seed=1, completed=True)
        for label, tables in logs.items()
    ]
    out = figures[0].parent / "report"
    report, metrics_json = write_report(metrics, {"attitude scenario": figures}, out)
    text = report.read_text()
    assert "![attitude_altitude](../attitude_altitude.png)" in text
    rows = [line for line in text.splitlines() if line.startswith("| attitude |")]
    assert [row.split(" | ")[1] for row in rows] == ["cdobc", "udebc"]
    roll_column = text.splitlines()[4].split(" | ").index("RMS roll err [deg]")
    assert float(rows[0].split(" | ")[roll_column]) == pytest.approx(math.degrees(0.02), rel=1e-3)
    assert rows[1].split(" | ")[roll_column + 6] == "–"  # udebc logged no estimate
    # and the report says so: each flight's missing values are listed (both flights miss the
    # imu rung's estimation error and the gust's metrics), the estimate's for udebc only.
    missing = text.split("\n## Missing values\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    estimate = [line for line in missing if "`disturbance_estimate_rms_error`: " in line]
    assert [line.split(":")[0] for line in estimate] == ["- attitude / udebc / seed 1"]
    assert json.loads(metrics_json.read_text()) == metrics


def test_a_nan_in_the_metrics_is_refused_naming_it_before_anything_is_written(logs, tmp_path):
    metrics = [flight_metrics(tables, scenario="attitude", observer=label, seed=1, completed=True)
               for label, tables in logs.items()]
    metrics[1]["rms_position_error_m"]["z"] = math.nan
    out = tmp_path / "report"
    with pytest.raises(NonFiniteError) as err:
        write_report(metrics, {}, out)
    assert str(err.value) == (f"{out / 'metrics.json'}: [1].rms_position_error_m.z is nan: JSON has "
                              "no NaN or infinity (a value that cannot be computed is None, with "
                              "its reason)")
    assert not out.exists()


def test_roll_zoom_centres_where_the_observers_differ_most():
    t = np.arange(0.0, 20.0, 0.005)
    base = 0.01 * np.sin(t)
    spike = base + 0.05 * np.exp(-(((t - 7.3) / 0.05) ** 2))
    series = {
        "cdobc": (t, base),
        "udebc": (t[::2], spike[::2]),  # another sampling: compared on a common grid
        "none": (t, base + 0.3 * (t > 15.0)),  # its offset is larger, and left out
    }
    assert spread_centre(series) == pytest.approx(7.3, abs=0.011)
    assert spread_centre({"udebc": series["udebc"]}) == pytest.approx(7.3, abs=0.011)
    assert spread_centre({}) == 0.0
