"""The Flow deck, the imu rung's other position source (issue 22): the simulator's optical flow and
ToF range (simulator/flow_deck.py) by hand and against the truth through pymavlink, and the
autopilot's EKF on them (autopilot/estimation/ekf.py), in one process with the real plant,
sensor models, decoders, estimator and flight controller (docs/sensing.md, "The Flow deck")."""
import math
from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.core_types import Setpoint
from autopilot.estimation import config as est_config
from autopilot.estimation import create
from autopilot.flight_controller import FlightController
from autopilot.services.hil import (
    DISTANCE,
    OPTICAL_FLOW,
    SENSOR,
    distance_sample,
    flow_sample,
    sensor_sample,
)
from dobc_sitl_shared import frames
from dobc_sitl_shared.config import (
    ConfigError,
    check_sensor_overrides,
    load_controller,
    load_sensors,
    load_vehicle,
)
from simulator.flow_deck import FlowDeck, body_motion, flow_rates
from simulator.plant import Plant
from simulator.sensor_frames import ImuRung
from simulator.sensor_noise import stream

SENSORS = load_sensors(overrides={"position_source": "flow"})
QUIET = replace(SENSORS.flow, noise_px=0.0)
QUIET_TOF = replace(SENSORS.tof, std_a_m=0.0, std_b_m=0.0)


def _parse(frame: bytes):
    mav = mavlink.MAVLink(None)
    msgs = mav.parse_buffer(frame)
    assert msgs is not None and len(msgs) == 1
    return msgs[0]


def _deck(flow=QUIET, tof=QUIET_TOF):
    return FlowDeck(flow, tof, stream(0, "flow"), stream(0, "tof"), 0.001, 1, 1)


def _run(deck, steps, v, w, c, h):
    out = []
    for k in range(steps):
        out += [_parse(f) for f in deck.frames(k, 0, v, w, c, h)]
    return out


def test_hover_gives_no_flow_and_the_height_in_centimetres():
    msgs = _run(_deck(), 101, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 1.0)
    flows = [m for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW"]
    ranges = [m for m in msgs if m.get_type() == "DISTANCE_SENSOR"]
    assert [m.time_usec for m in flows] == list(range(0, 101_000, 10_000))
    assert [m.time_boot_ms for m in ranges] == [0, 25, 50, 75, 100]
    assert all(m.integrated_x == m.integrated_y == 0.0 and m.quality == 255 for m in flows)
    assert all(m.current_distance == 100 and m.signal_quality == 100 for m in ranges)
    r = ranges[0]
    assert (r.min_distance, r.max_distance, r.type, r.orientation) == (
        4, 400, mavlink.MAV_DISTANCE_SENSOR_LASER, mavlink.MAV_SENSOR_ROTATION_PITCH_270)


def test_a_known_velocity_and_rate_give_the_flow_by_hand():
    # 0.5 m/s forward at 2 m: 0.25 rad/s about y, positive (MAVLink: motion along +x gives a
    # positive flow about y); 10 ms of it, 2.5e-3 rad. Sideways: negative about x.
    msgs = _run(_deck(), 21, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 2.0)
    f = [m for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW"][-1]
    assert f.integration_time_us == 10_000
    assert f.integrated_y == pytest.approx(2.5e-3, rel=1e-6)
    assert f.integrated_x == 0.0
    msgs = _run(_deck(), 21, (0.0, 0.5, 0.0), (0.0, 0.0, 0.0), 1.0, 2.0)
    f = [m for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW"][-1]
    assert f.integrated_x == pytest.approx(-2.5e-3, rel=1e-6)
    # A roll rate of 0.1 rad/s: the flow is the rotation (RH rotation, positive), the gyro
    # fields the same; tilted 30 deg the range is h / cos 30 deg, 1.1547 m -> 115 cm.
    c = math.cos(math.radians(30.0))
    msgs = _run(_deck(), 26, (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), c, 1.0)
    f = [m for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW"][-1]
    assert f.integrated_x == pytest.approx(1e-3, rel=1e-6)
    assert f.integrated_xgyro == pytest.approx(1e-3, rel=1e-6)
    assert [m.current_distance for m in msgs if m.get_type() == "DISTANCE_SENSOR"][-1] == 115


def test_near_the_ground_and_beyond_four_metres_the_samples_say_invalid():
    msgs = _run(_deck(), 26, (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 0.02)
    assert all(m.quality == 0 and m.integrated_y == 0.0
               for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW")
    assert all(m.signal_quality == 1 and m.current_distance == 2
               for m in msgs if m.get_type() == "DISTANCE_SENSOR")
    msgs = _run(_deck(), 26, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 4.5)
    assert all(m.current_distance == 401 and m.signal_quality == 1
               for m in msgs if m.get_type() == "DISTANCE_SENSOR")


def test_the_noise_has_the_firmwares_standard_deviations():
    deck = _deck(SENSORS.flow, SENSORS.tof)
    msgs = _run(deck, 100_000, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 1.0, 3.0)
    fx = np.array([m.integrated_x for m in msgs if m.get_type() == "HIL_OPTICAL_FLOW"])
    cm = np.array([m.current_distance for m in msgs if m.get_type() == "DISTANCE_SENSOR"])
    # 0.2 px at 2 sin(21 deg) / 35 rad per px: 4.096e-3 rad
    assert fx.std() == pytest.approx(0.2 * 2.0 * math.sin(math.radians(21.0)) / 35.0, rel=0.05)
    # zranger2's model at 3 m: 0.0025 (1 + exp(ln(80) / 1.5 * 0.5)) = 13.3 mm, in whole cm
    std = 0.0025 * (1.0 + math.exp(math.log(80.0) / 1.5 * 0.5))
    assert std == pytest.approx(SENSORS.tof.std_m(3.0))
    assert (cm * 0.01).std() == pytest.approx(math.sqrt(std ** 2 + 0.01 ** 2 / 12.0), rel=0.1)
    assert abs(cm.mean() - 300.0) < 0.1


def test_mocap_stays_the_default_and_a_bad_position_source_is_refused_with_the_key():
    assert load_sensors().position_source == "mocap"
    assert _rung("mocap")[2].flow_deck is None
    with pytest.raises(ConfigError, match="sensors.position_source"):
        check_sensor_overrides({"position_source": "gps"}, "scenario.yaml")


def _rung(source="flow", seed=0):
    vehicle = load_vehicle()
    plant = Plant(vehicle)
    sensors = load_sensors(overrides={"position_source": source})
    return vehicle, plant, ImuRung(plant._f, vehicle.g, sensors, seed, plant.dt, 488.0, 1, 1,
                                   batched=False)


def test_the_imu_rung_sends_the_flow_deck_instead_of_mocap_and_its_units_match_the_truth():
    vehicle, plant, rung = _rung()
    assert rung.mocap is None and "Flow deck" in rung.describe()
    # Flying at 1.5 m, 0.8 m/s East and 0.3 m/s North, rolled 0.1 rad, rolling at 0.2 rad/s.
    plant.state[0:12] = [0.0, 0.0, 1.5, 0.8, 0.3, 0.0, 0.1, 0.0, 0.0, 0.2, 0.0, 0.0]
    s = plant.state
    roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(s[6], s[7], s[8])
    v, w, c = body_motion(s, frames.euler_to_quat(roll, pitch, yaw))
    kinds = {}
    for k in range(30):
        for datagram in rung.frames(k, k * 1000, s, (0.0,) * 4, b""):
            if not datagram:
                continue        # the truth's place (HIL_STATE_QUATERNION, given empty here)
            m = _parse(datagram)
            kinds.setdefault(m.get_type(), []).append(m)
    assert "ODOMETRY" not in kinds
    assert len(kinds["HIL_SENSOR"]) == 30
    assert [m.time_usec for m in kinds["HIL_OPTICAL_FLOW"]] == [0, 10_000, 20_000]
    assert [m.time_boot_ms for m in kinds["DISTANCE_SENSOR"]] == [0, 25]
    fx, fy = flow_rates(v, w, c, 1.5)
    f = kinds["HIL_OPTICAL_FLOW"][-1]
    sigma = SENSORS.flow.noise_px * SENSORS.flow.rad_per_px
    assert abs(f.integrated_x - fx * 0.01) < 4.0 * sigma
    assert abs(f.integrated_y - fy * 0.01) < 4.0 * sigma
    assert f.integrated_xgyro == pytest.approx(0.2 * 0.01, rel=1e-6)     # float32 on the wire
    # the truth's body velocity: East 0.8 and North 0.3 in a body facing East, rolled 0.1 rad
    assert v[0] == pytest.approx(0.8) and v[1] == pytest.approx(-0.3 * math.cos(0.1))
    d = kinds["DISTANCE_SENSOR"][-1]
    assert abs(d.current_distance * 0.01 - 1.5 / math.cos(0.1)) <= 0.006 + 4 * 0.0025


def _fly_on_flow(duration_s=9.0, arm_s=1.5, leg=(4.0, 6.0, 0.5), seed=0, corrupt=None):
    """Rest, take off to 1 m, hover, fly ``leg`` = (start, end, speed) East, hover: the flight
    controller on the EKF's estimate, the EKF fed by the simulator's frames through the
    autopilot's decoders, the daemon's order (the Flow deck's frames before HIL_SENSOR)."""
    vehicle, plant, rung = _rung(seed=seed)
    ctrl = FlightController(vehicle, load_controller(), observer="none")
    est = create("ekf", est_config.load(), vehicle.g)
    n = int(round(duration_s / 0.001))
    truth, estimate = np.empty((n, 6)), np.empty((n, 6))
    armed = None
    zero = (0.0,) * 4
    t0, t1, speed = leg
    for k in range(n):
        t = k * 0.001
        s = plant.state
        for frame in rung.frames(k, k * 1000, s, zero, b""):
            if (f := SENSOR.decode(frame)) is not None:
                est.imu(*sensor_sample(f)[:3])
            elif (f := OPTICAL_FLOW.decode(frame)) is not None:
                sample = flow_sample(f)
                est.flow(*(corrupt(k, sample) if corrupt else sample))
            elif (f := DISTANCE.decode(frame)) is not None:
                est.distance(*distance_sample(f))
        meas = est.state(t)
        if armed is None and t >= arm_s and est.prearm_reason is None:
            armed = t
            ctrl.reset()
        x = speed * min(max(t - t0, 0.0), t1 - t0)
        sp = Setpoint(mode="position", pos_m=(x, 0.0, 1.0),
                      vel_m_s=(speed if t0 <= t < t1 else 0.0, 0.0, 0.0), yaw_rad=0.0)
        cmd = ctrl.step(meas, sp) if armed is not None else zero
        truth[k] = s[:6]
        estimate[k] = (*meas.pos_m, *meas.vel_m_s)
        plant.step(cmd, zero)
    return np.arange(n) * 0.001, truth, estimate, est, armed


@pytest.fixture(scope="module")
def flight():
    return _fly_on_flow()


def test_the_ekf_on_flow_and_tof_holds_hover_and_tracks_the_velocity(flight):
    t, truth, est_out, est, armed = flight
    assert armed == 1.5 and est.diverged is None
    hover = (t >= 3.0) & (t < 4.0)
    leg = (t >= 4.3) & (t < 6.0)
    after = (t >= 7.0)
    err_v = est_out[:, 3:6] - truth[:, 3:6]
    rms = {name: float(np.sqrt(np.mean(np.sum(err_v[m, :2] ** 2, axis=1))))
           for name, m in (("hover", hover), ("leg", leg), ("after", after))}
    height_err = float(np.sqrt(np.mean((est_out[t >= 3.0, 2] - truth[t >= 3.0, 2]) ** 2)))
    print(f"horizontal velocity RMS error {rms} m/s; height RMS error {height_err:.4f} m; "
          f"true East at the end {truth[-1, 0]:.3f} m (1 m set); final horizontal "
          f"estimate error {est_out[-1, :2] - truth[-1, :2]} m; refused {est.rejected}")
    assert max(rms.values()) < 0.08             # measured 0.027, 0.055, 0.059 m/s (seed 0)
    assert height_err < 0.01                     # measured 3.0 mm: the ToF holds the height
    assert abs(truth[-1, 0] - 1.0) < 0.3         # the leg's 1 m East, truly flown
    assert np.abs(truth[after, 2] - 1.0).max() < 0.05
    # No absolute x, y: the estimate's horizontal position drifts, and its variance grows.
    p = est.covariance
    assert p[0, 0] > 1e4 and p[1, 1] > 1e4      # from 100 m std at the start: never measured
    assert np.abs(est_out[-1, :2] - truth[-1, :2]).max() < 0.3
    assert set(est.rejected) <= {"flow quality 0 (no valid flow)",
                                 "distance outside the sensor's range"}


def test_bad_flow_and_distance_are_refused_and_counted(flight):
    est = flight[3]
    before = dict(est.rejected)
    t = 8.999
    state = est.state(t)
    assert not est.flow(t, 0.01, math.nan, 0.0, 255)
    assert not est.flow(t, 0.0, 0.0, 0.0, 255)
    assert not est.flow(t, 0.01, 0.0, 0.0, 0)
    assert not est.distance(t, 4.5, 0.04, 4.0)
    assert not est.distance(t, 0.01, 0.04, 4.0)
    assert not est.distance(t, math.inf, 0.04, 4.0)
    assert not est.flow(t + 1.0, 0.01, 0.0, 0.0, 255)
    new = {k: v - before.get(k, 0) for k, v in est.rejected.items() if v != before.get(k, 0)}
    assert new == {"flow not finite": 1, "flow integration time not positive": 1,
                   "flow quality 0 (no valid flow)": 1, "distance outside the sensor's range": 2,
                   "distance not finite": 1, "flow measured after the newest imu sample": 1}
    assert est.state(t) == state


def test_nan_flow_in_flight_leaves_the_flight_flying():
    # Every flow sample from 5 s to 5.5 s NaN: refused, the EKF predicts through the gap.
    def corrupt(k, sample):
        return (sample[0], sample[1], math.nan, sample[3], sample[4]) if 5000 <= k < 5500 \
            else sample
    t, truth, est_out, est, _ = _fly_on_flow(duration_s=7.0, corrupt=corrupt)
    assert est.rejected["flow not finite"] == 50
    assert est.diverged is None
    assert np.abs(truth[t >= 5.0, 2] - 1.0).max() < 0.05      # through the gap and after


def test_the_short_way_point_flight_on_the_flow_deck_completes_in_sitl(tmp_path):
    """The one SITL flight: configs/scenarios/short-flow.yaml through real simulator and
    autopilot processes (``gcs fly --spawn``), the daemon's decoding of HIL_OPTICAL_FLOW and
    DISTANCE_SENSOR included. About 7 s of wall time."""
    import json
    import subprocess
    import sys

    result = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "fly", "short-flow",
                             "--spawn", "--json", "--quiet", "--seed", "0"],
                            capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads(result.stdout.strip().splitlines()[-1])
    est = metrics["estimation_error"]
    print(f"short-flow seed 0: {metrics['rms_position_error_m']} m, estimation {est}")
    assert metrics["completed"] is True
    # No motion capture: the position estimate is off by centimetres to decimetres (with motion
    # capture 5 mm), the attitude by the bias it learns in the first bank.
    assert 0.02 < est["position_rms_m"] < 0.4          # measured 0.161 m
    assert est["attitude_rms_deg"] < 3.0                # measured 1.29 deg
    assert metrics["rms_position_error_m"]["norm"] < 0.5    # measured 0.304 m (mocap 0.230)
