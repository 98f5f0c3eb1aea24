"""The imu sensing rung end to end: a real ``python -m simulator.cli --sensing imu`` against a small
HIL peer written here, which answers each HIL_SENSOR (the lockstep trigger) as an autopilot
would, first disarmed on the ground for 1.5 s, then armed with four equal rotor commands 5 % above
hover speed (a straight climb of about 1 m/s^2).

Every datagram decodes with pymavlink (a step's batch is one datagram, its messages back to
back, HIL_SENSOR last; anything else one message a datagram), and each field is checked against the simulator's TRUTH
arrays (50 Hz): at rest the specific force is (0, 0, -g) and in the climb (0, 0, -T/m) plus the
drawn accelerometer bias, the gyro reads the drawn bias, the barometer's altitude follows the
true one; ODOMETRY arrives at 100 Hz its configured latency after it was measured, with the
position and attitude measured; HIL_STATE_QUATERNION is the exact state (the scenario's Table 1
noise is on, and does not reach it). The peer holds back its answer to the step of the first
ODOMETRY for three watchdog periods: the simulator resends that step's whole batch, byte for
byte. The scenario says ``sensing: paper``: the command line's ``--sensing imu`` overrides it.
At arming the sensors restart for the flight: the slower ones' schedules then count from the
arming step, and the motion capture on its way is dropped.
"""
from __future__ import annotations

import math
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from pymavlink.dialects.v20 import common as mavlink
from sitl import ROOT

from dobc_sitl_shared import frames
from dobc_sitl_shared.arrays import (
    TRUTH_EULER,
    TRUTH_NAME,
    TRUTH_OMEGA,
    TRUTH_POS_ENU,
    TRUTH_RATES,
    TRUTH_VEL_ENU,
)
from dobc_sitl_shared.config import load_sensors, load_vehicle
from simulator.rotors import hover_speed

LATENCY_MS = 30
SEED = 7
STEPS = 3500
ARM_STEP = 1500
HOME = (47.397742, 8.545594, 488.0)
VEHICLE = load_vehicle()
CLIMB = 1.05 * hover_speed(VEHICLE) / VEHICLE.omega_max
WALL_S = 120.0
HELD_STEP = LATENCY_MS            # the first step with an ODOMETRY
HOLD_S = 0.15                     # three watchdog periods (simulator/bridge.py, WATCHDOG_S)
BATCH = ["ODOMETRY", "HIL_STATE_QUATERNION", "HIL_SENSOR"]


def _due(k: int, every: int) -> bool:
    """Whether a sensor of period ``every`` samples at step ``k``: counted from 0, and after
    the arming step from it (``ImuRung.restart_for_flight``)."""
    return (k if k <= ARM_STEP else k - ARM_STEP) % every == 0


# Motion capture measured by the arming step and not delivered by then is dropped at arming.
MEASURED = ([m for m in range(0, ARM_STEP + 1, 10) if m + LATENCY_MS <= ARM_STEP]
            + list(range(ARM_STEP + 10, STEPS - LATENCY_MS, 10)))
ARRIVALS = {m + LATENCY_MS for m in MEASURED}


def _scenario(tmp_path):
    path = tmp_path / "imu-climb.yaml"
    path.write_text(yaml.safe_dump({
        "name": "imu-climb", "kind": "waypoint", "duration_s": 4.0, "reference": {},
        "sensing": "paper",
        "noise": {"enabled": True, "var_pos_m2": 0.001, "var_vel_m2_s2": 0.001, "hold_s": 0.1},
    }))
    return path


def _fly(tmp_path):
    """Run the simulator against the peer: every message in arrival order as (the step it
    arrived in, i.e. of the next HIL_SENSOR; the message; its datagram), and the simulator's
    output."""
    sim = subprocess.Popen(
        [sys.executable, "-m", "simulator.cli", "--scenario", str(_scenario(tmp_path)),
         "--sensing", "imu", "--port", "0", "--speed", "max", "--seed", str(SEED),
         "--duration", str(STEPS / 1000), "--mocap-latency-ms", str(LATENCY_MS)],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        head = [sim.stderr.readline(), sim.stderr.readline()]
        port = int(re.search(r"listening on 127\.0\.0\.1:(\d+)", head[0])[1])
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(0.5)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        sock.sendto(mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                         0, 0, 0).pack(mav), ("127.0.0.1", port))
        parser = mavlink.MAVLink(None)
        log, pending, answered = [], [], -1
        deadline = time.monotonic() + WALL_S
        while answered < STEPS - 1 and time.monotonic() < deadline and sim.poll() is None:
            try:
                data = sock.recv(4096)
            except socket.timeout:
                continue
            msgs = parser.parse_buffer(data)
            assert msgs, f"a datagram holds no message: {data!r}"
            types = [m.get_type() for m in msgs]
            assert "BAD_DATA" not in types, msgs
            # One message a datagram, except a step's batch: one datagram, HIL_SENSOR last.
            assert len(msgs) == 1 or types[-1] == "HIL_SENSOR" and set(types) <= set(BATCH), types
            pending.extend((m, data) for m in msgs)
            msg = msgs[-1]
            if msg.get_type() != "HIL_SENSOR":
                continue
            k = msg.time_usec // 1000
            log.extend((k, m, d) for m, d in pending)
            pending = []
            if k <= answered:
                continue                       # a resent batch, answered already
            if k == HELD_STEP:
                time.sleep(HOLD_S)
            armed = k >= ARM_STEP
            mode = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
            controls = [CLIMB if armed else 0.0] * 4 + [0.0] * 12
            sock.sendto(mav.hil_actuator_controls_encode(msg.time_usec, controls, mode, 1)
                        .pack(mav), ("127.0.0.1", port))
            answered = k
        sock.close()
        _, rest = sim.communicate(timeout=60)
    finally:
        if sim.poll() is None:
            sim.kill()
            sim.wait()
    assert answered == STEPS - 1, f"answered up to step {answered}:\n{''.join(head)}"
    return log, "".join(head) + rest


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    log, output = _fly(tmp_path_factory.mktemp("imu"))
    m = re.search(r"turn-on bias FRD gyro \(([^)]*)\) rad/s, accel \(([^)]*)\) m/s\^2", output)
    assert m, output
    bias_gyro = np.array([float(v) for v in m[1].split(",")])
    bias_accel = np.array([float(v) for v in m[2].split(",")])
    by_type: dict = {}
    for k, msg, _ in log:
        by_type.setdefault(msg.get_type(), []).append((k, msg))
    sensor = {}
    for k, msg in by_type["HIL_SENSOR"]:
        sensor.setdefault(k, msg)
    truth = {}
    for k, msg in by_type["DEBUG_FLOAT_ARRAY"]:
        if msg.name == TRUTH_NAME:
            truth[msg.time_usec // 1000] = np.array(msg.data)
    state = {}
    for k, msg in by_type["HIL_STATE_QUATERNION"]:
        state.setdefault(msg.time_usec // 1000, msg)
    odometry, seen = [], set()
    for k, msg in by_type["ODOMETRY"]:
        if (k, msg.time_usec) not in seen:     # once per resent batch
            seen.add((k, msg.time_usec))
            odometry.append((k, msg))
    return {"log": log, "output": output, "sensor": sensor, "truth": truth, "state": state,
            "odometry": odometry, "bias_gyro": bias_gyro, "bias_accel": bias_accel}


def _window(sensor, first, last, fields):
    return np.array([[getattr(sensor[k], f) for f in fields] for k in range(first, last)])


def test_each_step_is_odometry_then_the_state_then_hil_sensor_last(flight):
    """In every step's batch (sent again whole by the watchdog when an answer is late)."""
    order: dict = {}
    datagrams: dict = {}
    for k, msg, data in flight["log"]:
        if msg.get_type() in BATCH:
            order.setdefault(k, []).append(msg.get_type())
            datagrams.setdefault(k, []).append(data)
    for k, types in order.items():
        # The exact state on the truth's grid (50 Hz) and until the peer first answers (k 0).
        batch = [t for t in BATCH if (t != "ODOMETRY" or k in ARRIVALS)
                 and (t != "HIL_STATE_QUATERNION" or k == 0 or _due(k, 20))]
        sends = len(types) // len(batch)
        assert types == batch * sends, (k, types)
        assert datagrams[k] == datagrams[k][:len(batch)] * sends, k      # byte for byte
    assert len(order[HELD_STEP]) >= 2 * len(BATCH), "the held answer caused no resend"
    assert sorted(flight["sensor"]) == list(range(STEPS))
    for k, msg in flight["sensor"].items():
        expected = 63 | (448 if _due(k, 10) else 0) | (6656 if _due(k, 40) else 0)
        assert (msg.fields_updated, msg.id, msg.diff_pressure) == (expected, 0, 0.0), k
        assert (k in flight["state"]) == (k == 0 or _due(k, 20)), k
        if k in flight["state"]:
            assert flight["state"][k].time_usec == msg.time_usec


def test_at_rest_the_accelerometer_reads_minus_g_and_the_gyro_its_bias(flight):
    sensor = flight["sensor"]
    acc = _window(sensor, 100, ARM_STEP, ("xacc", "yacc", "zacc")).mean(axis=0)
    gyro = _window(sensor, 100, ARM_STEP, ("xgyro", "ygyro", "zgyro")).mean(axis=0)
    print(f"at rest: accel - bias {acc - flight['bias_accel']}, gyro - bias "
          f"{gyro - flight['bias_gyro']}")
    # The bias's random walk moves it a few mm/s^2 in 1.5 s: 0.03 against a bias of up to 0.78.
    assert acc - flight["bias_accel"] == pytest.approx([0.0, 0.0, -VEHICLE.g], abs=0.03)
    assert gyro - flight["bias_gyro"] == pytest.approx([0.0, 0.0, 0.0], abs=5e-4)
    assert np.abs(flight["bias_gyro"]).max() > 5e-3 and np.abs(flight["bias_accel"]).max() > 0.05


def test_in_the_climb_the_accelerometer_reads_the_thrust_per_mass(flight):
    sensor, truth = flight["sensor"], flight["truth"]
    steps = [k for k in range(ARM_STEP + 1000, STEPS) if k in truth]
    specific = np.array([[sensor[k].xacc, sensor[k].yacc, sensor[k].zacc] for k in steps])
    thrust_per_mass = np.array([VEHICLE.k_f * np.sum(truth[k][TRUTH_OMEGA] ** 2) / VEHICLE.m
                                for k in steps])
    assert thrust_per_mass.mean() == pytest.approx(1.05 ** 2 * VEHICLE.g, rel=0.01)
    error = specific.mean(axis=0) - flight["bias_accel"] - [0.0, 0.0, -thrust_per_mass.mean()]
    assert error == pytest.approx([0.0, 0.0, 0.0], abs=0.03)
    gyro = _window(sensor, ARM_STEP + 1000, STEPS, ("xgyro", "ygyro", "zgyro")).mean(axis=0)
    assert gyro - flight["bias_gyro"] == pytest.approx([0.0, 0.0, 0.0], abs=5e-4)
    assert truth[STEPS - 20][TRUTH_POS_ENU][2] > 1.0          # it did climb


def test_the_barometer_altitude_follows_the_true_altitude(flight):
    sensor, truth = flight["sensor"], flight["truth"]
    errors = []
    for k in (k for k in range(STEPS) if _due(k, 40)):
        alt = HOME[2] + truth[k][TRUTH_POS_ENU][2]
        errors.append(sensor[k].pressure_alt - alt)
        assert sensor[k].temperature == pytest.approx(15.0 - 0.0065 * alt, abs=1e-3)
        assert 900.0 < sensor[k].abs_pressure < 1000.0          # hPa at 488 m
    errors = np.array(errors)
    assert np.abs(errors).max() < 0.4 and np.abs(errors.mean()) < 0.05     # 0.086 m per sample


def test_the_magnetometer_reads_the_earth_field_in_the_body_frame(flight):
    sensor, truth = flight["sensor"], flight["truth"]
    field = load_sensors().magnetometer.earth_field_ned
    for k in (k for k in range(STEPS) if _due(k, 100)):
        q = frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(*truth[k][TRUTH_EULER]))
        body = frames.world_to_body(*q, *field)
        assert (sensor[k].xmag, sensor[k].ymag, sensor[k].zmag) == pytest.approx(body, abs=0.02)


def test_odometry_arrives_at_100_hz_its_latency_after_the_measurement(flight):
    odometry, truth = flight["odometry"], flight["truth"]
    arrivals = [k for k, _ in odometry]
    measured = [msg.time_usec // 1000 for _, msg in odometry]
    assert measured == MEASURED
    assert all(k - m == LATENCY_MS for k, m in zip(arrivals, measured))
    errors, angles = [], []
    for k, msg in odometry:
        assert (msg.frame_id, msg.child_frame_id) == (mavlink.MAV_FRAME_LOCAL_NED,
                                                      mavlink.MAV_FRAME_BODY_FRD)
        assert (msg.estimator_type, msg.quality, msg.reset_counter) == (
            mavlink.MAV_ESTIMATOR_TYPE_MOCAP, 100, 0)
        assert all(math.isnan(v) for v in (msg.vx, msg.vy, msg.vz, msg.rollspeed,
                                            msg.pitchspeed, msg.yawspeed))
        assert msg.pose_covariance[0] == pytest.approx(1e-4, rel=1e-6)
        assert math.isnan(msg.velocity_covariance[0])
        m = msg.time_usec // 1000
        if m in truth:
            errors.append(np.array([msg.x, msg.y, msg.z])
                          - frames.enu_to_ned(*truth[m][TRUTH_POS_ENU]))
            q = frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(*truth[m][TRUTH_EULER]))
            angles.append(2.0 * math.acos(min(1.0, abs(float(np.dot(msg.q, q))))))
    errors = np.array(errors)
    assert len(errors) > 150
    assert 0.007 < errors.std() < 0.013 and np.abs(errors).max() < 0.05     # 1 cm
    assert max(angles) < 0.03


def test_hil_state_quaternion_is_the_exact_state(flight):
    truth, state = flight["truth"], flight["state"]
    for k in range(0, STEPS, 20):
        t, s = truth[k], state[k]
        q = frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(*t[TRUTH_EULER]))
        assert s.attitude_quaternion == pytest.approx(q, abs=1e-6)
        assert (s.rollspeed, s.pitchspeed, s.yawspeed) == pytest.approx(
            frames.flu_to_frd(*t[TRUTH_RATES]), abs=1e-6)
        lat, lon, alt = frames.ned_to_geodetic(*frames.enu_to_ned(*t[TRUTH_POS_ENU]), *HOME)
        assert (s.lat, s.lon, s.alt) == (round(lat * 1e7), round(lon * 1e7), round(alt * 1000))
        vel = [round(100.0 * v) for v in frames.enu_to_ned(*t[TRUTH_VEL_ENU])]
        assert (s.vx, s.vy, s.vz) == tuple(vel)
