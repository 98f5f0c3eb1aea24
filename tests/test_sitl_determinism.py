"""End to end: the lockstep SITL is deterministic, whatever the speed and whenever the GCS arms.

The scenario clock starts when the simulator first sees the armed flag, and a take-off chosen
while disarmed starts at arming, so the flight after arming must not depend on the wall clock:
two runs with the same seed, one as fast as possible and one paced at 5x real time and armed
later, must give the same ground truth (the simulator's TRUTH array, relayed by the autopilot)
sample for sample, to the last bit of the float32 it travels as.
"""
import numpy as np
import pytest
from sitl import spawned, truth_rows

SEED = 3
ALT_M = 2.0
FLIGHT_S = 17.0          # take-off, hold, and the waypoint scenario's first disturbance (15 s)
TRUTH_HZ = 50


def _flight(tmp_path, speed: str, seed: int, arm_delay_s: float, until_s: float,
            not_before_s: float = 0.0):
    """NAV_TAKEOFF while disarmed, wait ``arm_delay_s`` of simulation time and until the
    simulation time ``not_before_s`` at least, arm; record until the scenario time ``until_s``.
    Returns (truth rows, simulation time of arming, s).

    ``not_before_s``: another run's arming plus a delay, so that the two arm that far apart: the
    simulation time up to the take-off command is the start-up's and the commands' wall time
    times the speed, seconds apart between runs at 50-100x real time."""
    with spawned(tmp_path / f"{speed}-{seed}", scenario="waypoint", speed=speed, seed=seed) \
            as (sitl, gcs):
        gcs.takeoff(ALT_M)
        commanded_s = gcs.sim_s
        arm_s = max(commanded_s + arm_delay_s, not_before_s)
        gcs.wait(lambda: gcs.sim_s >= arm_s, "time passing", arm_s - commanded_s + 1)
        gcs.link.arm()
        armed_at_s = gcs.sim_s
        truth = gcs.messages["TRUTH"]
        gcs.wait(lambda: truth and truth[-1].data[20] >= until_s,
                 f"scenario time {until_s} s", until_s + 10.0)
        sitl.check_alive()
        return truth_rows(truth), armed_at_s


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory):
    return _flight(tmp_path_factory.mktemp("det"), "max", SEED, 0.0, FLIGHT_S)


def _aligned(a: dict, b: dict):
    common = sorted(set(a) & set(b))
    return common, np.array([a[k] for k in common]), np.array([b[k] for k in common])


def test_same_seed_same_history_at_max_speed_and_paced(tmp_path, fast_run):
    fast, fast_armed_s = fast_run
    slow, slow_armed_s = _flight(tmp_path, "5", SEED, 2.0, FLIGHT_S, fast_armed_s + 2.0)
    # The runs were armed at different simulation times, so the test means something.
    assert abs(slow_armed_s - fast_armed_s) > 0.1, (fast_armed_s, slow_armed_s)
    steps, a, b = _aligned(fast, slow)
    assert len(steps) >= 0.95 * FLIGHT_S * TRUTH_HZ, f"only {len(steps)} common samples"
    assert steps[-1] >= FLIGHT_S * 1000 - 20
    # The flight did something: it climbed, and the disturbance torque started at 15 s.
    assert a[:, 10].max() > 0.9 * ALT_M
    assert a[-1, 0] != 0.0 and a[0, 0] == 0.0
    mismatch = np.nonzero((a != b).any(axis=1))[0]
    if mismatch.size:
        first = mismatch[0]
        raise AssertionError(
            f"{mismatch.size} of {len(steps)} samples differ, the first at scenario time "
            f"{steps[first] / 1000:.3f} s in fields {np.nonzero(a[first] != b[first])[0]}, "
            f"max difference {np.abs(a - b).max():.3g}")


def test_another_seed_gives_another_history(tmp_path, fast_run):
    fast, _ = fast_run
    other, _ = _flight(tmp_path, "max", SEED + 1, 0.0, 3.0)
    steps, a, b = _aligned(fast, other)
    assert len(steps) >= 0.95 * 3.0 * TRUTH_HZ
    # Position noise moves the vehicle as soon as it flies: the comparison above can fail.
    assert np.abs(a[:, 8:10] - b[:, 8:10]).max() > 1e-4
