"""The baseline controllers through the SITL (issue 25): each one hovers, flies a short
way-point mission, lands and disarms; the controller is chosen over MAVLink (``CTRL_TYPE``)
while landed, and switching it while armed is refused with the reason.

One spawned simulator and autopilot (observer ``none``: each baseline as its own design flies
it), four short missions (DO_CHANGE_SPEED 0.5 m/s, take-off to 1.2 m, 1 m north, 0.6 m east,
land), the ground truth from the simulator's TRUTH arrays. The cruise speed is lowered from the
navigator's 2 m/s: its legs start and end with a velocity step, which the firmware's Mellinger
gains (0.2 N/(m/s) on a 28 g vehicle) and RotorPy's SE(3) gains turn into tilts beyond 50 deg
at 2 m/s (Mellinger then tumbles with the paper's 50 ms rotor lag; ``docs/baselines.md``);
0.5 m/s is also within the PID's 1 m/s and 20 deg limits.
"""
import dataclasses
import math

from pymavlink.dialects.v20 import common as mavlink
from sitl import ARMED, AUTO, MISSION, LinkError, short_mission, spawned, truth_rows

from dobc_sitl_shared.config import load_scenario
from dobc_sitl_shared.controllers import CONTROLLERS
from gcs_tools.mission_files import MissionItem, item_to_message

RECORD = ("DEBUG_FLOAT_ARRAY", "MISSION_ITEM_REACHED", "STATUSTEXT")


def _fly(gcs, items, controller):
    """Upload, arm, refuse a controller switch while armed, fly to the end: the truth rows."""
    before = len(gcs.messages["TRUTH"])
    gcs.link.reached.clear()
    gcs.link.mission_upload([item_to_message(i) for i in items])
    gcs.link.arm()
    other = "pid" if controller != "pid" else "se3"
    try:
        gcs.link.param_set("CTRL_TYPE", CONTROLLERS.index(other))
        raise AssertionError("CTRL_TYPE was changed while armed")
    except LinkError as exc:
        # (the reason arrives as STATUSTEXT chunks of 50 characters, joined with spaces)
        assert f"cannotchangewhilearmed({controller}inuse)" in str(exc).replace(" ", ""), exc
    assert gcs.link.param_get("CTRL_TYPE") == CONTROLLERS.index(controller)
    gcs.link.set_mode(AUTO, MISSION)
    n = len(items)
    gcs.wait(lambda: len(gcs.link.reached) >= n, f"MISSION_ITEM_REACHED {n - 1}", 40.0)
    gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED,
                       "a disarmed heartbeat after the last item", sim_s=10.0)
    rows = truth_rows(gcs.messages["TRUTH"][before:])
    return [rows[k] for k in sorted(rows)]


def test_each_baseline_hovers_flies_a_mission_and_lands(tmp_path):
    scenario = load_scenario("waypoint")
    items = short_mission(scenario, alt_m=1.2, north_m=1.0, east_m=0.6)
    # first, so that the take-off's move over home (from where the last flight landed) is slow too
    speed = MissionItem(seq=0, frame=items[0].frame, command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
                        param1=1.0, param2=0.5, param3=-1.0, current=1)   # ground speed 0.5 m/s
    items = [speed, *(dataclasses.replace(i, seq=i.seq + 1, current=0) for i in items)]
    wps = [(0.0, 0.0, 1.2), (0.0, 1.0, 1.2), (0.6, 1.0, 1.2)]      # ENU of the three items
    with spawned(tmp_path, RECORD, scenario="waypoint", observer="none") as (sitl, gcs):
        for controller in ("se3", "pid", "mellinger", "indi"):
            assert gcs.link.param_set("CTRL_TYPE", CONTROLLERS.index(controller)) == \
                CONTROLLERS.index(controller)                       # landed: accepted
            rows = _fly(gcs, items, controller)
            pos = [r[8:11] for r in rows]
            tilt = max(max(abs(r[14]), abs(r[15])) for r in rows)   # true roll, pitch
            top = max(p[2] for p in pos)
            closest = [min(math.dist(p, wp) for p in pos) for wp in wps]
            print(f"{controller}: top {top:.3f} m, closest to the way-points "
                  + ", ".join(f"{c:.3f}" for c in closest) + f" m, tilt up to "
                  f"{math.degrees(tilt):.1f} deg, {len(rows)} truth rows")
            assert abs(top - 1.2) < 0.3, top
            assert max(closest) < 0.3 + 0.05, closest
            assert pos[-1][2] < 0.02 and math.dist(pos[-1][:2], wps[-1][:2]) < 0.3
            # pid: the firmware's 20 deg. The others have no tilt limit, and the legs' velocity
            # steps (the take-off's end, a leg's start) tilted them 22 to 46 deg in a few runs
            assert math.degrees(tilt) < (21.0 if controller == "pid" else 60.0)
            gcs.wait(lambda: gcs.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND,
                     "EXTENDED_SYS_STATE on the ground", 5.0)
        sitl.check_alive()


def test_se3_and_mellinger_fly_the_paper_spiral_through_the_sitl():
    """The paper's spiral (eqs 27 to 29, 9.4 m/s, its disturbances and Table 1's noise), flown
    by ``gcs fly trajectory --spawn --controller NAME`` as a user would: SE(3) and Mellinger use
    the stream's velocity and acceleration feed-forward and follow it (0.047 and 0.035 m RMS,
    seed 0). The firmware PID and INDI on its outer loops cannot (1.1 m/s, 20 deg: 15.8 m RMS,
    outside the envelope), as docs/baselines.md says; they are not flown here."""
    import json
    import subprocess
    import sys
    for controller, rms_m in (("se3", 0.047), ("mellinger", 0.035)):
        result = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "fly", "trajectory",
                                 "--spawn", "--controller", controller, "--json", "--quiet"],
                                capture_output=True, text=True, timeout=900)
        assert result.returncode == 0, result.stderr[-2000:]
        metrics = json.loads(result.stdout.strip().splitlines()[-1])
        assert metrics["controller"] == controller and metrics["observer"] == "none"
        assert metrics["completed"] is True, metrics.get("reason")
        # The documented figure to 3 digits: a scripted flight is the same at any speed or load.
        assert round(metrics["rms_position_error_m"]["norm"], 3) == rms_m, metrics
        assert metrics["peak_tilt_deg"] < 60.0
