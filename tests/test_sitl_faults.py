"""End to end (issue 23): a scenario's payload reaches the simulator's plant, and the autopilot's
observer sees its torque.

The short scenario without its disturbance or noise, with a centre of mass (1.5, -1) mm off from
3 s: a CDOBC vehicle taking off to 1 m and holding there reports over MAVLink (DIST_EST) an
estimate of (-y_c m g, x_c m g) = (2.7e-4, 4.1e-4) N m within 5 %, none before the offset, and the
simulator's start-up line names the payload. One flight of 9 s of simulation time.
"""
import numpy as np
import pytest
import yaml
from sitl import spawned

from dobc_sitl_shared.config import configs_dir, load_vehicle

OFFSET_M = (0.0015, -0.001)
ONSET_S, FROM_S, TO_S = 3.0, 7.0, 9.0


@pytest.fixture
def offset_scenario(tmp_path):
    spec = yaml.safe_load((configs_dir() / "scenarios" / "short.yaml").read_text())
    spec.update(name="short-offset", disturbance={}, noise={"enabled": False},
                payload=[{"kind": "com_offset", "offset_m": list(OFFSET_M), "start_s": ONSET_S}])
    path = tmp_path / "short-offset.yaml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


def test_an_offset_centre_of_mass_is_estimated_through_the_sitl(tmp_path, offset_scenario):
    v = load_vehicle()
    expected = np.array([-OFFSET_M[1] * v.m * v.g, OFFSET_M[0] * v.m * v.g])
    with spawned(tmp_path, scenario=offset_scenario, observer="cdobc") as (sitl, gcs):
        truth, est = gcs.messages["TRUTH"], gcs.messages["DIST_EST"]
        gcs.takeoff(1.0)
        gcs.link.arm()
        gcs.wait(lambda: truth and truth[-1].data[20] >= ONSET_S - 0.5,
                 f"scenario time {ONSET_S - 0.5} s", ONSET_S + 10.0)
        before = np.array([m.data[:2] for m in est[-20:]])
        gcs.wait(lambda: truth[-1].data[20] >= FROM_S, f"scenario time {FROM_S} s", 20.0)
        first = len(est)
        gcs.wait(lambda: truth[-1].data[20] >= TO_S, f"scenario time {TO_S} s", 20.0)
        held = np.array([m.data[:2] for m in est[first:]])
        log = sitl.sim_log()
    assert "faults and payload: centre of mass (1.5, -1) mm off from 3 s" in log, log[-2000:]
    assert abs(before).max() < 0.05 * expected.min()
    assert len(held) > 20
    assert held.mean(axis=0) == pytest.approx(expected, rel=0.05)
