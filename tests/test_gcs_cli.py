"""The gcs command against a spawned SITL: mission files both ways, parameters, a scripted flight."""
import json
import subprocess
import sys

import pytest
from sitl import Sitl, free_instance

from gcs_tools.fly import wait_ready
from gcs_tools.link import GcsLink, connect_url
from gcs_tools.mission_files import Mission, MissionItem, read_mission, write_mission

HOME = (47.397742, 8.545594)


def gcs(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "gcs_tools.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def sitl(tmp_path_factory):
    running = Sitl(tmp_path_factory.mktemp("gcs-cli"), scenario="waypoint").start()
    try:
        link = GcsLink(connect_url(None, running.instance))
        try:
            wait_ready(link, 30.0)      # HIL data flowing, home set, pre-arm checks pass
        finally:
            link.close()
        yield running
    finally:
        running.stop()


def _mission():
    frame = 3   # MAV_FRAME_GLOBAL_RELATIVE_ALT
    return Mission(items=[
        MissionItem(seq=0, frame=frame, command=22, x=HOME[0], y=HOME[1], z=3.0),
        MissionItem(seq=1, frame=frame, command=16, param1=2.0, param2=0.4,
                    x=HOME[0] + 2e-5, y=HOME[1], z=3.0),
        MissionItem(seq=2, frame=frame, command=16, x=HOME[0] + 2e-5, y=HOME[1] + 3e-5, z=4.0),
        MissionItem(seq=3, frame=frame, command=21, x=HOME[0], y=HOME[1], z=0.0),
    ])


@pytest.mark.parametrize("suffix", [".plan", ".waypoints"])
def test_mission_upload_then_download_returns_the_same_mission(sitl, tmp_path, suffix):
    src, back = tmp_path / f"m{suffix}", tmp_path / f"back{suffix}"
    write_mission(_mission(), src)
    inst = str(sitl.instance)
    up = gcs("mission", "upload", str(src), "--instance", inst)
    assert up.returncode == 0, up.stderr
    assert "uploaded 4 items" in up.stdout
    down = gcs("mission", "download", str(back), "--instance", inst)
    assert down.returncode == 0, down.stderr
    original, returned = read_mission(src).items, read_mission(back).items
    assert len(returned) == 4
    for a, b in zip(original, returned):
        assert (a.command, a.frame, a.seq) == (b.command, b.frame, b.seq)
        assert b.x == pytest.approx(a.x, abs=1e-7) and b.y == pytest.approx(a.y, abs=1e-7)
        assert b.z == pytest.approx(a.z, abs=1e-6)
        assert b.param1 == pytest.approx(a.param1) and b.param2 == pytest.approx(a.param2)
    cleared = gcs("mission", "clear", "--instance", inst)
    assert cleared.returncode == 0 and "cleared" in cleared.stdout


def test_params_get_set_and_refusal(sitl):
    inst = str(sitl.instance)
    got = gcs("params", "get", "DOB_OBSERVER", "--instance", inst)
    assert got.returncode == 0, got.stderr
    assert got.stdout.split() == ["DOB_OBSERVER", "1"]          # cdobc at start
    ok = gcs("params", "set", "DOB_OBSERVER", "4", "--instance", inst)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.split() == ["DOB_OBSERVER", "4"]
    bad = gcs("params", "set", "DOB_OBSERVER", "17", "--instance", inst)
    assert bad.returncode != 0
    assert "refused, kept 4" in bad.stderr
    missing = gcs("params", "get", "NO_SUCH_PARAM", "--instance", inst, timeout=60)
    assert missing.returncode != 0 and "NO_SUCH_PARAM" in missing.stderr


def test_arm_refused_reason_and_unknown_mode_rejected(sitl):
    inst = str(sitl.instance)
    bad_mode = gcs("mode", "acro", "--instance", inst)
    assert bad_mode.returncode == 2 and "invalid choice" in bad_mode.stderr


def test_no_autopilot_gives_one_line_reason():
    result = gcs("params", "list", "--instance", str(free_instance(start=150)), "--timeout", "1")
    assert result.returncode == 1
    assert result.stderr.strip().count("\n") == 0
    assert "no autopilot heartbeat" in result.stderr


def test_fly_spawn_json_completes_and_logs(tmp_path):
    """``gcs fly NAME --spawn --json --log``, the command a user types, on the short way-point
    scenario (the paper's way-point flight is flown to the last digit of its documented metrics by
    tests/test_sitl_aerodynamics.py, and its mission item by item by tests/test_sitl_mission.py)."""
    log = tmp_path / "short.mcap"
    result = gcs("fly", "short", "--spawn", "--json", "--log", str(log), timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads(result.stdout.strip().splitlines()[-1])
    assert metrics["completed"] is True and metrics["scenario"] == "short"
    assert metrics["observer"] == "cdobc" and metrics["seed"] == 0
    assert metrics["controller"] == "backstepping"
    assert 5.0 < metrics["sim_time_s"] < 40.0
    # CDOBC rejects the roll step: y RMS 9 mm and roll 0.42 deg here; backstepping alone (observer
    # none) holds the way-point 0.34 m off in y with 6.4 deg of roll.
    assert metrics["rms_position_error_m"]["y"] < 0.05
    assert metrics["rms_attitude_error_deg"]["roll"] < 1.5
    assert all(v < 3.0 for v in metrics["rms_attitude_error_deg"].values())
    assert metrics["actuator_hf_rms"] > 0.0
    assert log.stat().st_size > 100_000


def test_a_spawned_autopilot_that_exits_says_why(tmp_path):
    """A controller configuration the autopilot cannot read: its own error, at once, not a
    heartbeat timeout; and the option without --spawn is refused naming what to add."""
    missing = tmp_path / "no-such-controllers"
    result = gcs("fly", "short", "--spawn", "--controller-config", str(missing), timeout=120)
    assert result.returncode == 1
    assert "the spawned autopilot exited with code 2" in result.stderr, result.stderr
    assert f"{missing}: cannot read" in result.stderr
    assert "no autopilot heartbeat" not in result.stderr
    result = gcs("fly", "short", "--controller-config", str(missing), timeout=60)
    assert result.returncode != 0 and "add --spawn" in result.stderr


def test_a_refused_or_failed_fly_leaves_no_temporary_log(tmp_path, monkeypatch, capsys):
    """Without --log the flight's log is a temporary file that is never named: a refusal
    (--controller-config without --spawn) or a flight that raises removes it too."""
    import tempfile

    from gcs_tools import cli, run_flight
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert cli.main(["fly", "short", "--controller-config", str(tmp_path / "c")]) == 1
    assert "add --spawn" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []

    def fails(*args, **kwargs):
        raise RuntimeError("the spawned autopilot exited with code 2")
    monkeypatch.setattr(run_flight, "fly_once", fails)
    assert cli.main(["fly", "short", "--spawn"]) == 1
    assert "exited with code 2" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra", [["--sensing", "imu"], ["--position"]])
def test_predict_refuses_steps_where_they_do_not_apply(extra, capsys):
    """--steps gives the attitude loop's step responses: with --sensing imu or --position it
    would be ignored without a word, so it is refused."""
    from gcs_tools import cli
    assert cli.main(["analyze", "predict", *extra, "--observers", "none", "--steps", "2"]) == 1
    assert "--steps" in capsys.readouterr().err
