"""The force observer through the whole SITL (issue 23): one short flight, set by the ground station.

``gcs fly SCENARIO --spawn --force-observer``, the command a user types, spawns a simulator and an
autopilot, sets ``FOBS_ENABLE`` 1 over MAVLink before arming, and flies a take-off to 1 m, a 9 s
hold at (0, 0, 1) and a landing in a steady 3 m/s wind from the West through the plant's rotor
drag, with Table 1's measurement noise. The log's DIST_EST carries the estimate: during the hold
it is the drag (4 Omega_hover W k_d = 0.0254 N East, tests/test_aerodynamics.py) and the vehicle
holds the set point, where without the observer it would sit 0.30 m downwind
(tests/test_force_observer.py, in one process).
"""
import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from sitl import ROOT

from dobc_sitl_shared.arrays import DIST_EST_FORCE, TRUTH_POS_ENU, TRUTH_SCENARIO_TIME
from gcs_tools.logreader import debug_array, read_log

DRAG_N = 0.0254
SCENARIO = {
    "name": "hover-wind", "description": "Hover at 1 m in a steady 3 m/s wind, rotor drag on",
    "kind": "waypoint", "duration_s": 16.0,
    "noise": {"enabled": True, "var_pos_m2": 0.001, "var_vel_m2_s2": 0.001, "hold_s": 0.1},
    "aerodynamics": {"rotor_drag": True},
    "wind": {"mean_enu_m_s": [3.0, 0.0, 0.0]},
    "reference": {"takeoff_alt_m": 1.0, "land": True,
                  "waypoints": [{"enu_m": [0.0, 0.0, 1.0], "hold_s": 9.0, "acceptance_m": 0.5}]},
}


def test_a_hover_in_wind_with_the_force_observer_set_over_mavlink(tmp_path):
    scenario = tmp_path / "hover-wind.yaml"
    scenario.write_text(yaml.safe_dump(SCENARIO))
    log = tmp_path / "flight.mcap"
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "fly", str(scenario), "--spawn",
                          "--force-observer", "--json", "--quiet", "--log", str(log)],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-2000:]
    metrics = json.loads(run.stdout.strip().splitlines()[-1])
    assert metrics["completed"] and metrics["observer"] == "cdobc", metrics
    tables = read_log(log).tables_for("gcs")
    t_est, est = debug_array(tables, "DIST_EST")
    t_truth, truth = debug_array(tables, "TRUTH")
    # The hold: scenario time 4 to 10 s (take-off done by 2 s, the landing starts after 10.5 s).
    since_arming = truth[:, TRUTH_SCENARIO_TIME]
    hold = (since_arming >= 4.0) & (since_arming <= 10.0)
    pos = truth[hold][:, TRUTH_POS_ENU]
    assert np.all(np.abs(pos[:, 2] - 1.0) < 0.1)
    in_hold = (t_est >= t_truth[hold][0]) & (t_est <= t_truth[hold][-1])
    force = est[in_hold][:, DIST_EST_FORCE]
    assert len(force) > 250                                   # 50 Hz for 6 s
    assert force[:, 0].mean() == pytest.approx(DRAG_N, rel=0.10)
    assert abs(force[:, 1].mean()) < 0.1 * DRAG_N
    # Held on the set point: the mean offset downwind a sixth of the 0.30 m without.
    assert abs(pos[:, 0].mean()) < 0.05 and abs(pos[:, 1].mean()) < 0.05
