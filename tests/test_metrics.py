"""Metrics on synthetic logs (real messages through the recorder) with known answers."""

import json
import math

import pytest
from flight_synth import NO_LANDING, Flight, write_flight

from gcs_tools import strict_json
from gcs_tools.analysis.estimation import NO_ESTIMATE
from gcs_tools.analysis.metrics import actuator_hf_rms, flight_metrics

# A flight with no gust has no gust metrics, and says why (docs/metrics.md).
NO_GUST = {key: "the scenario has no gust (wind.gusts)"
           for key in ("gust_peak_deviation_m", "gust_recovery_time_s")}


def metrics_of(tmp_path, completed=True, **flight):
    tables = write_flight(tmp_path / "f.mcap", Flight(**flight))
    return flight_metrics(
        tables, scenario="synthetic", observer="cdobc", seed=3, completed=completed
    )


@pytest.fixture(scope="module")
def offsets(tmp_path_factory):
    """One flight with every offset at once (they do not interact)."""
    return metrics_of(
        tmp_path_factory.mktemp("m"),
        position_offset_enu_m=(0.1, -0.05, 0.0),
        attitude_offset_rad=(math.radians(2.0), 0.0, math.radians(-1.0)),
        estimate_bias_n_m=(3e-5, 0.0, -4e-5),
        rotor_sine=(20.0, 30.0),
    )


def test_constant_position_offset(offsets):
    rms = offsets["rms_position_error_m"]
    assert rms["x"] == pytest.approx(0.1, rel=1e-4)
    assert rms["y"] == pytest.approx(0.05, rel=1e-4)
    assert rms["z"] == pytest.approx(0.0, abs=1e-5)
    assert rms["norm"] == pytest.approx(math.hypot(0.1, 0.05), rel=1e-4)
    assert offsets["max_position_error_m"] == pytest.approx(math.hypot(0.1, 0.05), rel=1e-3)


def test_attitude_offset_with_yaw_through_pi(offsets):
    # The yaw reference sweeps from pi - 0.5 through +-pi: wrapping must not count 360 deg.
    rms = offsets["rms_attitude_error_deg"]
    assert rms["roll"] == pytest.approx(2.0, rel=1e-3)
    assert rms["pitch"] == pytest.approx(0.0, abs=1e-3)
    assert rms["yaw"] == pytest.approx(1.0, rel=1e-3)


def test_estimate_error(offsets):
    rms = offsets["disturbance_estimate_rms_error"]
    assert rms["roll"] == pytest.approx(3e-5, rel=1e-3)
    assert rms["pitch"] == pytest.approx(0.0, abs=1e-9)
    assert rms["yaw"] == pytest.approx(4e-5, rel=1e-3)


def test_actuator_hf_rms_is_amplitude_over_sqrt2(offsets):
    # 20 rad/s at 30 Hz rides on a 200 rad/s control action at 0.5 Hz, which the
    # 5 Hz high-pass must remove.
    assert offsets["actuator_hf_rms"] == pytest.approx(20.0 / math.sqrt(2.0), rel=0.005)
    assert offsets["actuator_hf_rms_per_rotor"] == pytest.approx(
        [20.0 / math.sqrt(2.0)] * 4, rel=0.005
    )


def test_metadata_times_and_json(offsets):
    assert (offsets["scenario"], offsets["observer"], offsets["seed"]) == ("synthetic", "cdobc", 3)
    assert offsets["completed"] is True and offsets["envelope_violations"] == []
    assert offsets["sim_time_s"] == pytest.approx(6.0 - 0.005, abs=1e-6)  # first to last message
    assert offsets["window_s"] == pytest.approx([0.003, 5.993], abs=1e-6)
    assert 0.0 < offsets["wall_time_s"] < 60.0
    json.dumps(offsets, allow_nan=False)  # strictly JSON-able


def test_slow_control_action_alone_is_not_high_frequency(tmp_path):
    tables = write_flight(
        tmp_path / "f.mcap", Flight(rotor_sine=(0.0, 30.0), rotor_slow=(300.0, 0.5))
    )
    all_rotors, _ = actuator_hf_rms(tables)
    assert all_rotors < 0.01  # of 300 rad/s at 0.5 Hz, less than 0.005 % leaks through


def test_sine_below_cutoff_is_rejected_above_is_kept(tmp_path):
    # 34 s: ten periods of the 0.3 Hz cut-off, the shortest record the metric takes.
    tables = write_flight(
        tmp_path / "f.mcap", Flight(duration_s=34.0, rotor_sine=(10.0, 1.0), rotor_slow=(0.0, 0.5))
    )
    assert actuator_hf_rms(tables)[0] < 0.1
    assert actuator_hf_rms(tables, cutoff_hz=0.3)[0] == pytest.approx(
        10.0 / math.sqrt(2.0), rel=0.03
    )


def test_window_starts_at_arming_and_keeps_the_arming_step_out(tmp_path):
    metrics = metrics_of(tmp_path, armed_at_s=1.5, rotor_sine=(20.0, 30.0))
    assert metrics["window_s"][0] == pytest.approx(1.5)
    # A step of 1500 rad/s at arming would swamp the 20 rad/s sine if it were filtered.
    assert metrics["actuator_hf_rms"] == pytest.approx(20.0 / math.sqrt(2.0), rel=0.005)


def test_crash_fails_the_envelope(tmp_path):
    metrics = metrics_of(tmp_path, altitude_dip_m=-1.0)
    assert metrics["completed"] is False
    assert any("altitude -1.00 m" in v for v in metrics["envelope_violations"])


def test_tilt_and_caller_verdict(tmp_path):
    tilted = metrics_of(tmp_path, attitude_offset_rad=(math.radians(65.0), 0.0, 0.0))
    assert any("tilt" in v for v in tilted["envelope_violations"])
    fine_but_timed_out = metrics_of(tmp_path, completed=False)
    assert (
        fine_but_timed_out["completed"] is False and fine_but_timed_out["envelope_violations"] == []
    )


def test_missing_estimate_and_ignored_axes_are_none(tmp_path):
    # An attitude scenario: only the altitude is a position reference (X and Y ignored).
    metrics = metrics_of(
        tmp_path, with_estimate=False, position_mask=1 | 2, position_offset_enu_m=(5.0, 5.0, 0.2)
    )
    assert metrics["disturbance_estimate_rms_error"] is None
    rms = metrics["rms_position_error_m"]
    assert rms["x"] is None and rms["y"] is None and rms["norm"] is None
    assert rms["z"] == pytest.approx(0.2, rel=1e-4)
    assert metrics["completed"] is True  # ignored axes are not errors


def test_a_window_shorter_than_ten_cutoff_periods_has_no_hf_rms_and_says_why(tmp_path):
    short = metrics_of(tmp_path, duration_s=1.5, rotor_sine=(20.0, 30.0))
    assert short["actuator_hf_rms"] is None and short["actuator_hf_rms_per_rotor"] is None
    reason = ("the analysis window holds 1.49 s of rotor commands, shorter than the 2 s "
              "high-frequency window (10 periods of the 5 Hz cut-off)")
    assert short["missing"] == {"actuator_hf_rms": reason, "actuator_hf_rms_per_rotor": reason,
                                **NO_GUST, "estimation_error": NO_ESTIMATE, **NO_LANDING}
    assert short["rms_attitude_error_deg"]["roll"] == pytest.approx(0.0, abs=1e-3)   # the rest is there
    strict_json.dumps(short)
    # Just over the 2 s the window is long enough, and the number is the sine's.
    enough = metrics_of(tmp_path, duration_s=2.1, rotor_sine=(20.0, 30.0))
    assert enough["missing"] == NO_GUST | {"estimation_error": NO_ESTIMATE} | NO_LANDING
    assert enough["actuator_hf_rms"] == pytest.approx(20.0 / math.sqrt(2.0), rel=0.01)


def test_a_rotor_command_that_is_nan_gives_no_hf_rms_rather_than_nan(tmp_path):
    metrics = metrics_of(tmp_path, rotor_nan_at_s=3.0)
    assert metrics["actuator_hf_rms"] is None
    assert metrics["missing"]["actuator_hf_rms"] == (
        "rotor commands in the analysis window that are not finite numbers: 1 (the filter "
        "would spread them over the whole record)")
    strict_json.dumps(metrics)


def test_a_missing_signal_is_named_in_missing(tmp_path):
    metrics = metrics_of(tmp_path, with_estimate=False)
    assert metrics["disturbance_estimate_rms_error"] is None
    assert set(metrics["missing"]) == {"disturbance_estimate_rms_error", "estimation_error",
                                       *NO_GUST, *NO_LANDING}
    assert "DIST_EST" in metrics["missing"]["disturbance_estimate_rms_error"]
