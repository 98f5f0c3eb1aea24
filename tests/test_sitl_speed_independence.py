"""Trajectory tracking does not depend on the simulation speed (setpoints stamped in sim time)."""
import yaml

from dobc_sitl_shared.config import configs_dir
from gcs_tools.run_flight import fly_once


def test_tracking_error_same_at_max_speed_and_real_time(tmp_path):
    spec = yaml.safe_load((configs_dir() / "scenarios" / "trajectory.yaml").read_text())
    # The spiral's first 12 s (eqs 27-29 from t = 0), then the landing (about 20 s more). The
    # real-time flight costs all of it in wall time: 30 s of spiral took about a minute of the
    # suite; 12 s tests the same thing (every setpoint held to its stamp) in about 45 s.
    spec["duration_s"] = 12.0
    spec["name"] = "trajectory12"
    path = tmp_path / "trajectory12.yaml"
    path.write_text(yaml.safe_dump(spec))
    errors = {}
    for speed in ("max", "1"):
        metrics = fly_once(str(path), "cdobc", 0, speed, str(tmp_path / f"{speed}.mcap"),
                           quiet=True)
        assert metrics["completed"], metrics.get("reason")
        errors[speed] = metrics["rms_position_error_m"]["norm"]
        rtf = metrics["sim_time_s"] / metrics["wall_time_s"]
        if speed == "1":
            assert rtf < 1.05            # it really was paced to real time
    assert errors["max"] > 0.0
    # The issue asks for 5 %; setpoints sent ahead and held to their stamps give the same flight
    # (equal to the last digit on a quiet machine), so hold it to 1 %.
    assert abs(errors["max"] - errors["1"]) / errors["1"] < 0.01, errors
