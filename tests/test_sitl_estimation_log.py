"""One real flight on the imu rung with the EKF (the ``short`` scenario, seed 0, cdobc): it
completes without a divergence report, and its ground-station log carries the estimate, the truth
and the raw sensors side by side, from which ``gcs log metrics`` computes the estimation errors
(``docs/logs.md``, "The imu rung's estimate and sensors"; ``docs/design.md``, "The divergence
check in closed loop").

The flight is the product's own path (``gcs_tools.run_flight.fly_once`` spawning a simulator and
an autopilot, lockstep at full speed), so its times are simulation time and every count below is
of simulation time.
"""
from __future__ import annotations

import numpy as np
import yaml
from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared.arrays import TRUTH_NAME
from dobc_sitl_shared.config import configs_dir
from gcs_tools.analysis.estimation import ESTIMATOR_TYPE, estimation_errors
from gcs_tools.analysis.metrics import MESSAGES as METRICS_READ
from gcs_tools.analysis.metrics import flight_metrics
from gcs_tools.logreader import debug_array, read_log
from gcs_tools.run_flight import fly_once


def _short_on_the_imu_rung(tmp_path):
    scenario = yaml.safe_load((configs_dir() / "scenarios" / "short.yaml").read_text())
    scenario["sensing"] = "imu"          # the estimator defaults to ekf there
    path = tmp_path / "short-imu.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return path


def _rate_hz(t_s: np.ndarray) -> float:
    return (len(t_s) - 1) / (t_s[-1] - t_s[0])


def test_a_short_flight_on_the_ekf_completes_and_logs_estimate_truth_and_sensors(tmp_path):
    log_path = tmp_path / "gcs.mcap"
    metrics = fly_once(str(_short_on_the_imu_rung(tmp_path)), "cdobc", 0, "max", str(log_path),
                       quiet=True)
    tables = read_log(str(log_path)).tables_for("gcs")
    texts = " ".join(tables["STATUSTEXT"]["text"])
    assert "diverged" not in texts, texts
    assert metrics["completed"], metrics.get("reason")

    # Side by side: the estimate (ODOMETRY from the autopilot, 50 Hz), the truth (TRUTH), and
    # the raw sensors relayed (the motion capture's ODOMETRY, 100 Hz; HIL_SENSOR, 100 Hz), at
    # those rates over the flight (before it the link's budget thins them).
    start, end = metrics["window_s"]
    odometry = tables["ODOMETRY"]
    kinds = np.asarray(odometry["estimator_type"])
    ours, mocap = kinds == ESTIMATOR_TYPE, kinds == mavlink.MAV_ESTIMATOR_TYPE_MOCAP
    assert ours.sum() + mocap.sum() == len(kinds)
    flying = (odometry["t_s"] >= start) & (odometry["t_s"] <= end)
    assert 49.0 < _rate_hz(odometry["t_s"][ours & flying]) < 51.0
    assert 99.0 < _rate_hz(odometry["t_s"][mocap & flying]) < 101.0
    sensor = tables["HIL_SENSOR"]
    flying = (sensor["t_s"] >= start) & (sensor["t_s"] <= end)
    assert 99.0 < _rate_hz(sensor["t_s"][flying]) < 101.0
    t_truth, _ = debug_array(tables, TRUTH_NAME)
    assert len(t_truth) > 0.9 * 50.0 * metrics["sim_time_s"]
    # At rest before arming the accelerometer reads (0, 0, -g) within its turn-on bias (80 mg).
    first = sensor["t_s"] < 0.5
    assert np.abs(sensor["zacc"][first].mean() + 9.81) < 0.8
    assert np.abs(sensor["xacc"][first].mean()) < 0.6

    # The metrics' estimation errors, bounded by what the EKF measured in this flight when it was
    # written (attitude 0.11 deg, rates 1.7 deg/s, position 5.0 mm RMS): a wrong frame or sign
    # in the log or the metrics gives degrees and decimetres.
    errors = metrics["estimation_error"]
    print("estimation errors:", errors)
    assert errors == estimation_errors(tables, tuple(metrics["window_s"]))
    assert errors["samples"] > 400
    assert errors["attitude_rms_deg"] < 0.3
    assert errors["rate_rms_deg_s"] < 4.0
    assert errors["position_rms_m"] < 0.012
    assert "estimation_error" not in metrics.get("missing", {})
    # fly_once reads only the message types the metrics read (not the relayed raw sensors):
    # the metrics are those of the whole log, to the last digit, but for sim_time_s. That one is
    # the span of the tables read, so it moves with which types are read (21.295 against 21.3 s
    # in one CI run: the log's last message was a relayed sensor), and fly_once replaces it with
    # the flight's own (below), so it is not compared here.
    def metrics_of(tables):
        got = flight_metrics(tables, scenario=metrics["scenario"], observer=metrics["observer"],
                             seed=0, completed=metrics["completed"],
                             wall_time_s=metrics["wall_time_s"], window_s=tuple(metrics["window_s"]))
        del got["sim_time_s"]
        return got
    whole = metrics_of(tables)
    assert metrics_of(read_log(str(log_path), names=METRICS_READ).tables_for("gcs")) == whole
    assert len(whole) > 12 and "HIL_SENSOR" not in METRICS_READ
    # and fly_once's are they (its sim_time_s is the flight's, not the log's last sample)
    assert whole == {k: v for k, v in metrics.items() if k in whole}
