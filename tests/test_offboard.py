"""Offboard setpoints: type_mask combinations, frames, attitude targets, refusals."""
import math
import struct

import pytest
from fake_vehicle import FakeVehicle
from gcs_wire import AP_COMP, AP_SYS, Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.offboard import OffboardService
from autopilot.services.statustext import StatusText

M = mavlink
NAN = math.nan
POS = (5.0, -2.0, -3.0)
VEL = (0.5, 0.25, -0.125)
ACC = (0.1, -0.2, 0.3)
YAW, YAW_RATE = 0.7, -0.1
# The masks MAVSDK and the guide use.
POSITION_YAW = 2552                 # ignore velocity, acceleration (and force), yaw rate
VELOCITY_YAW_RATE = 1479            # ignore position, acceleration, yaw
POSITION_ONLY = 0b110111111000      # ignore velocity, acceleration, yaw, yaw rate


@pytest.fixture
def setup():
    wire, vehicle = Wire(), FakeVehicle()
    return wire, vehicle, OffboardService(vehicle, StatusText(wire.send))


def pos_target(mask, frame=M.MAV_FRAME_LOCAL_NED, pos=POS, vel=VEL, acc=ACC, yaw=YAW, yaw_rate=YAW_RATE,
               time_boot_ms=12_345):
    return M.MAVLink_set_position_target_local_ned_message(time_boot_ms, AP_SYS, AP_COMP, frame, mask,
                                                            *pos, *vel, *acc, yaw, yaw_rate)


def sent_position(wire, vehicle, service, msg, wall=0.0):
    """The vehicle call a setpoint produced."""
    service.handle(wire.from_gcs(msg), 0, wall)
    return vehicle.calls[-1]


def nan_pattern(values):
    return tuple(math.isnan(v) for v in values)


def f32(values):
    """What a float32 field carries."""
    return tuple(struct.unpack("<f", struct.pack("<f", v))[0] for v in values)


@pytest.mark.parametrize("mask, pos_set, vel_set, acc_set, yaw_set, rate_set", [
    (POSITION_YAW, True, False, False, True, False),
    (VELOCITY_YAW_RATE, False, True, False, False, True),
    (POSITION_ONLY, True, False, False, False, False),
    (0b000111000000 | 1024 | 2048, True, True, False, False, False),  # pos + vel, hold heading
    (1024 | 2048, True, True, True, False, False),                  # everything, hold heading
    (0b000000111111 | 1024, False, False, True, False, True),       # acceleration + yaw rate
    (0, True, True, True, True, True),
])
def test_type_mask_combinations(setup, mask, pos_set, vel_set, acc_set, yaw_set, rate_set):
    wire, vehicle, service = setup
    name, t_ms, passed_mask, pos, vel, acc, yaw, yaw_rate = sent_position(wire, vehicle, service, pos_target(mask))
    assert name == "position_target" and t_ms == 12_345
    assert nan_pattern(pos) == (not pos_set,) * 3 and nan_pattern(vel) == (not vel_set,) * 3
    assert nan_pattern(acc) == (not acc_set,) * 3
    assert math.isnan(yaw) != yaw_set and math.isnan(yaw_rate) != rate_set
    if pos_set:
        assert pos == f32(POS)
    if vel_set:
        assert vel == f32(VEL)
    if yaw_set:
        assert yaw == pytest.approx(YAW)
    assert passed_mask == mask & ~512            # consistent with the values (no force bit here)
    assert wire.sent == []


def test_mixed_axes_altitude_hold_with_horizontal_velocity(setup):
    wire, vehicle, service = setup
    mask = 1 | 2 | 32 | 64 | 128 | 256 | 2048      # z position, vx/vy velocity, yaw
    _, _, passed_mask, pos, vel, acc, _, _ = sent_position(wire, vehicle, service, pos_target(mask))
    assert nan_pattern(pos) == (True, True, False) and pos[2] == -3.0
    assert nan_pattern(vel) == (False, False, True) and passed_mask == mask


def test_nan_in_used_field_reads_as_ignored(setup):
    wire, vehicle, service = setup
    # z position NaN and velocity ignored: axis z has nothing -> refused.
    service.handle(wire.from_gcs(pos_target(POSITION_ONLY, pos=(1.0, 2.0, NAN))), 0, 0.0)
    assert vehicle.calls == [] and "axis z" in wire.take()[0].text
    mask = 0b110111000000                                 # pos and vel used
    _, _, passed_mask, pos, vel, *_ = sent_position(
        wire, vehicle, service, pos_target(mask, pos=(1.0, 2.0, NAN), vel=(0.0, 0.0, -0.5)))
    assert math.isnan(pos[2]) and passed_mask & 4 and vel[2] == -0.5


@pytest.mark.parametrize("msg, text", [
    (pos_target(POSITION_YAW | 512), "force"),
    (pos_target(POSITION_YAW | 4096), "unknown bits"),
    (pos_target(0b111111111111 & ~512), "axis x"),
    (pos_target(POSITION_ONLY, pos=(math.inf, 0.0, 0.0)), "infinite"),
    (pos_target(POSITION_YAW, frame=M.MAV_FRAME_GLOBAL_INT), "frame 5"),
    (pos_target(POSITION_YAW, frame=M.MAV_FRAME_LOCAL_ENU), "frame 4"),
    (pos_target(0b110111000000, frame=M.MAV_FRAME_BODY_OFFSET_NED, pos=(1.0, NAN, 0.0)), "x, y set apart"),
])
def test_refusals_are_explained_and_nothing_passed(setup, msg, text):
    wire, vehicle, service = setup
    service.handle(wire.from_gcs(msg), 0, 0.0)
    assert vehicle.calls == []
    (st,) = wire.take()
    assert st.get_type() == "STATUSTEXT" and text in st.text


def test_local_offset_adds_current_position(setup):
    wire, vehicle, service = setup
    _, _, _, pos, vel, _, yaw, _ = sent_position(
        wire, vehicle, service, pos_target(POSITION_YAW, frame=M.MAV_FRAME_LOCAL_OFFSET_NED, pos=(1.0, -1.0, -0.5)))
    assert pos == pytest.approx((2.0, 1.0, -3.5))      # state (1, 2, -3) + offset
    assert yaw == pytest.approx(YAW)                   # absolute in this frame


@pytest.mark.parametrize("frame", [M.MAV_FRAME_BODY_NED, M.MAV_FRAME_BODY_OFFSET_NED])
def test_body_frames_rotate_by_heading_and_offset(setup, frame):
    wire, vehicle, service = setup
    heading = vehicle.snapshot.euler_ned_frd_rad[2]     # 1.5 rad
    c, s = math.cos(heading), math.sin(heading)
    _, _, mask, pos, vel, acc, yaw, rate = sent_position(
        wire, vehicle, service, pos_target(0, frame=frame, pos=(2.0, 0.0, -1.0), vel=(1.0, 0.5, 0.0),
                                           acc=(0.0, 0.0, 0.0), yaw=0.25, yaw_rate=0.0))
    assert pos == pytest.approx((1.0 + 2.0 * c, 2.0 + 2.0 * s, -4.0))
    assert vel == pytest.approx((1.0 * c - 0.5 * s, 1.0 * s + 0.5 * c, 0.0))
    assert yaw == pytest.approx(heading + 0.25) and mask == 0


def test_body_frame_without_state_refused(setup):
    wire, vehicle, service = setup
    vehicle.snapshot = None
    service.handle(wire.from_gcs(pos_target(POSITION_ONLY, frame=M.MAV_FRAME_BODY_NED)), 0, 0.0)
    assert vehicle.calls == [] and "no vehicle state" in wire.take()[0].text


def test_vehicle_refusal_text_is_rate_limited(setup):
    wire, vehicle, service = setup
    vehicle.refuse["position_target"] = "not armed"
    for k in range(10):                                 # 50 Hz for 0.2 s
        service.handle(wire.from_gcs(pos_target(POSITION_YAW)), 0, 10.0 + 0.02 * k)
    assert [m.text for m in wire.take()] == ["Setpoint refused: not armed"]
    vehicle.refuse["position_target"] = "disarmed in flight"
    service.handle(wire.from_gcs(pos_target(POSITION_YAW)), 0, 10.3)   # a new reason: at once
    service.handle(wire.from_gcs(pos_target(POSITION_YAW)), 0, 11.2)
    service.handle(wire.from_gcs(pos_target(POSITION_YAW)), 0, 11.35)  # a second later: again
    assert [m.text for m in wire.take()] == ["Setpoint refused: disarmed in flight"] * 2
    assert len(vehicle.calls) == 13


def att_target(mask, q=(1.0, 0.0, 0.0, 0.0), rates=(0.1, -0.2, 0.3), thrust=0.6, time_boot_ms=777):
    return M.MAVLink_set_attitude_target_message(time_boot_ms, AP_SYS, AP_COMP, mask, list(q), *rates, thrust)


def test_attitude_with_thrust_and_rates(setup):
    wire, vehicle, service = setup
    q = (math.cos(0.2), math.sin(0.2), 0.0, 0.0)
    service.handle(wire.from_gcs(att_target(0, q=q)), 0, 0.0)
    name, t_ms, mask, q_got, rates, thrust = vehicle.calls[-1]
    assert (name, t_ms, mask) == ("attitude_target", 777, 0)
    assert q_got == pytest.approx(q, abs=1e-7) and thrust == pytest.approx(0.6)
    assert rates == pytest.approx((0.1, -0.2, 0.3))


def test_attitude_quaternion_is_normalised(setup):
    wire, vehicle, service = setup
    service.handle(wire.from_gcs(att_target(7, q=(1.005, 0.0, 0.0, 0.0))), 0, 0.0)
    _, _, mask, q, rates, _ = vehicle.calls[-1]
    assert q == pytest.approx((1.0, 0.0, 0.0, 0.0), abs=1e-12) and mask == 7
    assert all(math.isnan(r) for r in rates)


def test_throttle_ignore_means_hold_altitude(setup):
    wire, vehicle, service = setup
    service.handle(wire.from_gcs(att_target(7 | 64, thrust=5.0)), 0, 0.0)
    assert math.isnan(vehicle.calls[-1][5])


def test_attitude_ignore_with_rates(setup):
    wire, vehicle, service = setup
    service.handle(wire.from_gcs(att_target(128 | 4, q=(0.0, 0.0, 0.0, 0.0))), 0, 0.0)
    _, _, _, q, rates, _ = vehicle.calls[-1]
    assert q is None and nan_pattern(rates) == (False, False, True)


@pytest.mark.parametrize("msg, text", [
    (att_target(0, q=(1.5, 0.0, 0.0, 0.0)), "norm 1.500"),
    (att_target(0, q=(NAN, 0.0, 0.0, 1.0)), "not finite"),
    (att_target(0, thrust=1.2), "thrust"),
    (att_target(0, thrust=NAN), "thrust"),
    (att_target(128 | 7), "no attitude"),
    (att_target(32), "unknown bits"),
])
def test_attitude_refusals(setup, msg, text):
    wire, vehicle, service = setup
    service.handle(wire.from_gcs(msg), 0, 0.0)
    assert vehicle.calls == [] and text in wire.take()[0].text
