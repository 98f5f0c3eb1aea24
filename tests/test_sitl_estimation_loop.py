"""The estimators in the loop on the imu rung (issue 22): real simulator and autopilot processes.

The simulator runs ``--sensing imu`` (HIL_SENSOR the lockstep trigger, HIL_STATE_QUATERNION
ground truth only); the autopilot flies on the estimator ``EST_TYPE`` selects. Checked here:
``EST_TYPE`` 0 fails the pre-arm check on this link, saying why; with the EKF arming is refused
until the gyro bias is calibrated (at least 1 s of samples at rest), and ``EST_TYPE`` is refused
while armed; a take-off, hover and landing on the EKF; a wrong HIL_STATE_QUATERNION
(``--corrupt-truth-state``) leaves the flight's TRUTH unchanged to the bit; two runs of one seed
armed at different simulation times give the same TRUTH after arming (the sensors and the
estimator restart for the flight), and so do two runs of a mission chosen while disarmed;
the step's batch sent one message a datagram, as a PX4
simulator would, flies the same as in one datagram; NaN and out-of-range IMU samples are
refused and counted while the hover holds level; a restarted simulator makes the estimator
calibrate again.
"""
from __future__ import annotations

import re
import signal
from contextlib import contextmanager

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from sitl import AUTO, MISSION, PREARM, STARTUP_WALL_S, Client, LinkError, Sitl, short_mission, truth_rows

from dobc_sitl_shared.arrays import TRUTH_EULER, TRUTH_POS_ENU
from dobc_sitl_shared.config import load_scenario
from dobc_sitl_shared.protocol import rate_param
from gcs_tools.mission_files import item_to_message

SEED = 5
ALT_M = 1.0
HOVER_S = 4.0            # scenario time the comparisons run to (take-off 1 m at 0.5 m/s, held)
IMU = ("--sensing", "imu")


@contextmanager
def _imu_sitl(tmp_path, *sim_args, speed: str | None = None, seed: int = SEED):
    """A SITL on the imu rung and a connected client, before any pre-arm check passes."""
    sitl = Sitl(tmp_path, scenario="short", seed=seed, speed=speed,
                sim_args=(*IMU, *sim_args)).start()
    client = None
    try:
        client = Client(sitl, record=("DEBUG_FLOAT_ARRAY", "LOCAL_POSITION_NED"))
        client.wait(lambda: client.link.heartbeat is not None and client.sys_status is not None,
                    "heartbeat and SYS_STATUS", None, 30.0)
        client.link.param_set(rate_param(0), 0)
        client.wait(lambda: client.sim_s > 0.05, "HIL data flowing", None, 30.0)
        yield sitl, client
    finally:
        if client is not None:
            client.close()
        sitl.stop()


def _prearm(client) -> bool:
    return bool(client.sys_status.onboard_control_sensors_health & PREARM)


def _set_estimator_and_wait_calibrated(client, est_type: int, sim_s: float) -> None:
    """EST_TYPE set, then a SYS_STATUS sent after it (messages arrive in order, so one received
    after the parameter's echo) saying the pre-arm checks pass: a SYS_STATUS from before it (the
    first step, before the autopilot knew the rung, passed them) says nothing of the estimator."""
    client.link.param_set("EST_TYPE", est_type)
    old = client.sys_status
    client.wait(lambda: client.sys_status is not old and _prearm(client),
                "pre-arm checks passing (calibrated)", sim_s)


def _refusal(client, action) -> str:
    with pytest.raises(LinkError) as info:
        action()
    return str(info.value)


def _hover(client, arm_delay_s: float = 0.0, choose=None, not_before_s: float | None = None):
    """EKF, calibrated; a take-off (or what ``choose(client)`` selects) chosen while disarmed,
    armed ``arm_delay_s`` of simulation time later, and not before the simulation time
    ``not_before_s`` (another run's arming plus a delay: how much simulation time the commands
    before the arming take is their wall time times the speed, a second or more apart between
    two runs at 100x real time); TRUTH until ``HOVER_S`` of scenario time.
    Returns (truth rows, arming time s)."""
    _set_estimator_and_wait_calibrated(client, 2, 5.0)
    if choose is None:
        client.takeoff(ALT_M)
    else:
        choose(client)
    since = client.sim_s
    arm_s = since + arm_delay_s if not_before_s is None else max(since + arm_delay_s, not_before_s)
    client.wait(lambda: client.sim_s >= arm_s, "time passing", arm_s - since + 1.0)
    client.link.arm()
    armed_s = client.sim_s
    truth = client.messages["TRUTH"]
    client.wait(lambda: truth and truth[-1].data[20] >= HOVER_S, f"scenario time {HOVER_S} s",
                HOVER_S + 2.0)
    return truth_rows(truth), armed_s


def _same(a: dict, b: dict) -> int:
    """The number of common TRUTH samples; AssertionError naming the first that differs."""
    common = sorted(set(a) & set(b))
    assert len(common) >= 0.95 * HOVER_S * 50, f"only {len(common)} common samples"
    x, y = np.array([a[k] for k in common]), np.array([b[k] for k in common])
    bad = np.nonzero((x != y).any(axis=1))[0]
    assert bad.size == 0, (f"{bad.size} of {len(common)} TRUTH samples differ, the first at "
                           f"{common[bad[0]] / 1000:.3f} s, max difference {np.abs(x - y).max():.3g}")
    assert x[:, TRUTH_POS_ENU][:, 2].max() > 0.9 * ALT_M      # it flew
    return len(common)


def test_the_ekf_flies_the_imu_rung_and_arming_waits_for_its_calibration(tmp_path):
    # Paced at 2x real time: the calibration's 1 s of samples outlasts a command's round trip.
    with _imu_sitl(tmp_path, speed="2") as (sitl, client):
        why = _refusal(client, client.link.arm)
        assert "EST_TYPE 0 (paper)" in why and "ground truth on this link" in why, why
        client.wait(lambda: not _prearm(client), "SYS_STATUS pre-arm bit clear", 2.0)
        client.link.param_set("EST_TYPE", 2)
        why = _refusal(client, client.link.arm)
        assert "gyro bias calibration" in why, why
        assert not _prearm(client)
        client.wait(lambda: _prearm(client), "pre-arm checks passing (calibrated)", 5.0)
        # Fed from the first step whatever EST_TYPE was: 1024 samples at rest and at least 1 s
        # (GYRO_MIN_BIAS_TIMEOUT_MS) from t = 0.
        assert client.sim_s >= 1.0
        client.takeoff(ALT_M)
        client.link.arm()
        why = _refusal(client, lambda: client.link.param_set("EST_TYPE", 1))
        assert "cannot change while armed" in why, why
        truth = client.messages["TRUTH"]
        client.wait(lambda: truth and truth[-1].data[20] >= HOVER_S, "the hover", HOVER_S + 2.0)
        rows = truth_rows(truth)
        hover = np.array([v for k, v in rows.items() if 3000 <= k <= HOVER_S * 1000])
        z = hover[:, TRUTH_POS_ENU][:, 2]
        assert abs(z.mean() - ALT_M) < 0.05, z.mean()
        assert np.abs(hover[:, TRUTH_POS_ENU][:, :2]).max() < 0.05
        assert np.degrees(np.abs(hover[:, TRUTH_EULER][:, :2])).max() < 2.0
        # Telemetry carries the estimate (near the truth; with a wrong truth message, below).
        local = client.messages["LOCAL_POSITION_NED"][-1]
        assert abs(-local.z - ALT_M) < 0.1
        assert not any("diverged" in t for t in client.link.texts), " | ".join(client.link.texts)
        client.command(mavlink.MAV_CMD_NAV_LAND, 0, 0, 0, float("nan"), float("nan"),
                       float("nan"), float("nan"))
        client.wait(lambda: not client.armed, "landed and disarmed", 8.0, report_wall_s=5.0)
        landed = truth_rows(truth)
        assert landed[max(landed)][TRUTH_POS_ENU.start + 2] < 0.01


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    with _imu_sitl(tmp_path_factory.mktemp("reference")) as (_, client):
        return _hover(client)


def test_a_wrong_hil_state_quaternion_does_not_change_an_ekf_flight(tmp_path, reference):
    with _imu_sitl(tmp_path, "--corrupt-truth-state") as (_, client):
        rows, _ = _hover(client)
        # The message is wrong (metres off) while the flight is the reference's to the bit.
        state = client.messages["LOCAL_POSITION_NED"][-1]
        assert abs(-state.z - ALT_M) < 0.1
    _same(reference[0], rows)


def test_one_message_a_datagram_as_from_a_px4_simulator_flies_the_same(tmp_path, reference):
    """The simulator's batch of a step is one datagram (docs/protocol.md); a simulator written
    for PX4 sends one message a datagram (``--message-per-datagram``): the autopilot takes
    both, and the flight is the batched reference's to the bit."""
    with _imu_sitl(tmp_path, "--message-per-datagram") as (_, client):
        rows, _ = _hover(client)
    _same(reference[0], rows)


def test_motion_capture_without_latency_meets_its_own_prediction_as_with_a_step_of_it(tmp_path):
    """With no latency the motion capture's sample of a step comes in the batch that brings
    the step's HIL_SENSOR, before it: the estimators have not predicted to its time, and the EKF
    extrapolated its attitude a whole prediction period to meet it (in sensing-mocap-latency,
    seed 4 at 0 ms, that tripped the divergence check near the spiral's end for four observers
    of six). The autopilot now holds such a sample until the step's IMU sample is in, after the
    answer: where a sample with one step of latency (measured at the same step, from the same
    stream, delivered in the next batch) is taken. So the two flights are the same to the bit."""
    runs = []
    for latency_ms in (0, 1):
        with _imu_sitl(tmp_path / f"l{latency_ms}", "--mocap-latency-ms", str(latency_ms)) \
                as (_, client):
            runs.append(_hover(client, 0.0, None, runs[0][1] if runs else None))
    assert _same(runs[0][0], runs[1][0]) > 0


def test_a_flight_on_the_imu_rung_does_not_depend_on_when_it_was_armed(tmp_path, reference):
    with _imu_sitl(tmp_path) as (_, client):
        rows, armed_s = _hover(client, arm_delay_s=1.5, not_before_s=reference[1] + 1.5)
    assert armed_s - reference[1] > 0.5, (reference[1], armed_s)
    _same(reference[0], rows)


def _choose_mission(client):
    """A mission (take-off to 1.5 m, way-points) uploaded and AUTO.MISSION selected while
    disarmed, as `gcs fly` flies a way-point scenario."""
    client.link.mission_upload([item_to_message(i)
                                for i in short_mission(load_scenario("short"))])
    client.link.set_mode(AUTO, MISSION)


def test_a_mission_on_the_imu_rung_does_not_depend_on_when_it_was_armed(tmp_path):
    """The mission's first leg starts from the flight's first estimate (the estimator restarted
    at arming), not from the noisy estimate of the moment the mission was chosen: before that
    fix, two `gcs fly` runs of one way-point scenario on the imu rung differed from 0.12 s on."""
    runs = []
    for delay_s in (0.0, 1.5):
        with _imu_sitl(tmp_path / f"d{delay_s}") as (_, client):
            runs.append(_hover(client, delay_s, _choose_mission,
                               runs[0][1] + delay_s if runs else None))
    assert runs[1][1] - runs[0][1] > 0.5, (runs[0][1], runs[1][1])
    assert _same(runs[0][0], runs[1][0]) > 0


def test_nan_and_out_of_range_imu_samples_are_refused_and_counted(tmp_path):
    with _imu_sitl(tmp_path, "--bad-imu-at", "3.0") as (sitl, client):
        rows, _ = _hover(client)
    hover = np.array([v for k, v in rows.items() if 2500 <= k])
    assert np.degrees(np.abs(hover[:, TRUTH_EULER][:, :2])).max() < 2.0
    assert abs(hover[:, TRUTH_POS_ENU][:, 2].mean() - ALT_M) < 0.05
    log = open(sitl.autopilot.log_path).read()
    refused = re.search(r"inputs refused (.*)", log)
    assert refused, log[-2000:]
    assert "imu not finite 3" in refused.group(1), refused.group(1)
    assert "accelerometer beyond full scale 2" in refused.group(1), refused.group(1)


def test_a_restarted_simulator_recalibrates_the_estimator(tmp_path):
    with _imu_sitl(tmp_path) as (sitl, client):
        _set_estimator_and_wait_calibrated(client, 2, 5.0)
        Sitl.stop_process(sitl.sim, signal.SIGKILL)
        sitl.start_simulator()
        client.wait(lambda: client.clock_restarts, "the simulator's clock starting again", None,
                    STARTUP_WALL_S)
        why = _refusal(client, client.link.arm)
        assert "gyro bias calibration" in why, why      # a new simulator: a new calibration
        client.wait(lambda: _prearm(client), "pre-arm checks passing again", 5.0)
        assert client.sim_s >= 1.0
        rows, _ = _hover(client)
    assert "simulator time went back" in sitl.autopilot.log_path.read_text()
    hover = np.array([v for k, v in rows.items() if 3000 <= k])
    assert abs(hover[:, TRUTH_POS_ENU][:, 2].mean() - ALT_M) < 0.05
