"""Telemetry: stream rates in simulation time, SET_MESSAGE_INTERVAL, REQUEST_MESSAGE, message contents."""
import math
from collections import Counter

import pytest
from fake_vehicle import HOME, FakeVehicle
from gcs_wire import Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.telemetry import CAPABILITIES, MessageBuilders, Telemetry

M = mavlink


@pytest.fixture
def setup():
    wire, vehicle = Wire(), FakeVehicle()
    builders = MessageBuilders(vehicle, (1, 2, 3), uid=42).builders()
    builders[M.MAVLINK_MSG_ID_MISSION_CURRENT] = lambda now: M.MAVLink_mission_current_message(0, 0, 1, 2)
    return wire, vehicle, Telemetry(wire.send, builders)


def run(telemetry, start_us, end_us, step_us=1000):
    for t in range(start_us, end_us, step_us):
        telemetry.poll(t)


def test_default_rates_over_one_second_of_sim_time(setup):
    wire, _, telemetry = setup
    run(telemetry, 0, 1_000_000)
    counts = Counter(wire.types())
    assert counts["ATTITUDE"] == 50 and counts["ATTITUDE_QUATERNION"] == 10
    assert counts["LOCAL_POSITION_NED"] == 50 and counts["GLOBAL_POSITION_INT"] == 10
    assert counts["POSITION_TARGET_LOCAL_NED"] == 50 and counts["ATTITUDE_TARGET"] == 50
    assert counts["DEBUG_FLOAT_ARRAY"] == 50 and counts["ACTUATOR_OUTPUT_STATUS"] == 100
    assert counts["SYS_STATUS"] == 2 and counts["EXTENDED_SYS_STATE"] == 2
    assert counts["SYSTEM_TIME"] == 1 and counts["MISSION_CURRENT"] == 1 and counts["HOME_POSITION"] == 1
    assert counts["AUTOPILOT_VERSION"] == 0                      # on request only


def test_irregular_polls_keep_the_rate_without_drift(setup):
    wire, _, telemetry = setup
    run(telemetry, 0, 1_000_000, step_us=3000)                    # a poll every 3 ms
    counts = Counter(wire.types())
    # Each stream's due times stay on its own grid (next = due + interval), so polls denser than
    # the interval give exactly one message per interval.
    assert counts["ATTITUDE"] == 50 and counts["ACTUATOR_OUTPUT_STATUS"] == 100


def test_sparse_polls_resync_instead_of_bursting(setup):
    wire, _, telemetry = setup
    run(telemetry, 0, 1_000_000, step_us=50_000)                  # slower than the 20 ms streams
    counts = Counter(wire.types())
    assert counts["ATTITUDE"] == 20 and counts["ACTUATOR_OUTPUT_STATUS"] == 20


def test_rates_follow_sim_time_not_poll_count(setup):
    wire, _, telemetry = setup
    run(telemetry, 0, 10_000_000, step_us=10_000)                 # 10 s of sim in 1000 polls
    counts = Counter(wire.types())
    assert counts["SYSTEM_TIME"] == 10 and counts["GLOBAL_POSITION_INT"] == 100
    assert counts["HOME_POSITION"] == 5 and counts["SYS_STATUS"] == 20


def test_nothing_due_sends_nothing(setup):
    wire, _, telemetry = setup
    telemetry.poll(0)
    wire.take()
    for t in range(1, 10_000, 7):
        telemetry.poll(t)
    assert wire.take() == []
    telemetry.poll(10_000)
    assert wire.types() == ["ACTUATOR_OUTPUT_STATUS"]


def test_set_message_interval_changes_disables_and_restores(setup):
    wire, _, telemetry = setup
    att = M.MAVLINK_MSG_ID_ATTITUDE
    assert telemetry.set_interval(att, -1, 0) == M.MAV_RESULT_ACCEPTED
    run(telemetry, 0, 1_000_000)
    assert "ATTITUDE" not in wire.types() and telemetry.interval_us(att) == -1
    assert "ATTITUDE_QUATERNION" in wire.types()                  # the others go on
    wire.take()
    assert telemetry.set_interval(att, 0, 1_000_000) == M.MAV_RESULT_ACCEPTED
    run(telemetry, 1_000_000, 2_000_000)
    assert Counter(wire.types())["ATTITUDE"] == 50 and telemetry.interval_us(att) == 20_000


def test_set_message_interval_counts_exactly(setup):
    wire, _, telemetry = setup
    telemetry.set_interval(M.MAVLINK_MSG_ID_ATTITUDE, 100_000, 0)
    run(telemetry, 0, 1_000_000)
    assert Counter(wire.types())["ATTITUDE"] == 10
    telemetry.set_interval(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 250_000, 1_000_000)
    wire.take()
    run(telemetry, 1_000_000, 2_000_000)
    assert Counter(wire.types())["AUTOPILOT_VERSION"] == 4


@pytest.mark.parametrize("msg_id, interval", [(M.MAVLINK_MSG_ID_GPS_RAW_INT, 100_000),
                                              (M.MAVLINK_MSG_ID_ATTITUDE, -2), (999_999, 0)])
def test_set_message_interval_refusals(setup, msg_id, interval):
    _, _, telemetry = setup
    assert telemetry.set_interval(msg_id, interval, 0) == M.MAV_RESULT_DENIED
    assert telemetry.interval_us(M.MAVLINK_MSG_ID_ATTITUDE) == 20_000


def test_time_going_backwards_restarts_streams(setup):
    wire, _, telemetry = setup
    run(telemetry, 0, 5_000_000)
    wire.take()
    run(telemetry, 0, 1_000_000)                 # a new simulation from t = 0
    assert Counter(wire.types())["ATTITUDE"] == 50


def test_request_message(setup):
    wire, vehicle, telemetry = setup
    result, msg = telemetry.request(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0)
    assert result == M.MAV_RESULT_ACCEPTED and msg.get_type() == "AUTOPILOT_VERSION"
    result, msg = telemetry.request(M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, 0, float(M.MAVLINK_MSG_ID_ATTITUDE))
    assert result == M.MAV_RESULT_ACCEPTED and (msg.message_id, msg.interval_us) == (30, 20_000)
    assert telemetry.request(M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, 0, 1.5)[0] == M.MAV_RESULT_DENIED
    assert telemetry.request(M.MAVLINK_MSG_ID_GPS_RAW_INT, 0) == (M.MAV_RESULT_DENIED, None)
    vehicle.home = None
    assert telemetry.request(M.MAVLINK_MSG_ID_HOME_POSITION, 0) == (M.MAV_RESULT_TEMPORARILY_REJECTED, None)
    assert wire.sent == []                                       # the caller sends, after its ACK


def parsed(msg):
    wire = Wire()
    wire.send(msg)
    return wire.sent[0]


def test_state_messages_in_mavlink_units():
    vehicle = FakeVehicle()
    b = MessageBuilders(vehicle)
    att = parsed(b.attitude(5))
    assert att.time_boot_ms == 1000                          # the state's time, not now
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((0.01, -0.02, 1.5), abs=1e-7)
    gp = parsed(b.global_position_int(5))
    assert (gp.lat, gp.lon) == (round((HOME[0] + 1e-5) * 1e7), round((HOME[1] + 2e-5) * 1e7))
    assert gp.alt == round((HOME[2] + 3.0) * 1000) and gp.relative_alt == 3000
    assert (gp.vx, gp.vy, gp.vz) == (10, 20, -30)
    assert gp.hdg == round(math.degrees(1.5) * 100)
    lp = parsed(b.local_position_ned(5))
    assert (lp.x, lp.y, lp.z, lp.vz) == pytest.approx((1.0, 2.0, -3.0, -0.3))
    q = parsed(b.attitude_quaternion(5))
    assert (q.q1, q.q2, q.q3, q.q4) == (1.0, 0.0, 0.0, 0.0)
    home = parsed(b.home_position(7_000))
    assert (home.latitude, home.altitude, home.x, home.time_usec) == (round(HOME[0] * 1e7), 488000, 0.0, 7000)
    st = parsed(b.system_time(123_456_789))
    assert (st.time_unix_usec, st.time_boot_ms) == (0, 123_456)


def test_negative_heading_wraps_to_0_36000():
    vehicle = FakeVehicle()
    vehicle.snapshot = vehicle.snapshot._replace(euler_ned_frd_rad=(0.0, 0.0, -math.pi / 2))
    assert parsed(MessageBuilders(vehicle).global_position_int(0)).hdg == 27000


def test_no_state_no_state_messages():
    vehicle = FakeVehicle()
    vehicle.snapshot, vehicle.target = None, None
    b = MessageBuilders(vehicle)
    for build in (b.attitude, b.attitude_quaternion, b.local_position_ned, b.global_position_int,
                  b.position_target_local_ned, b.attitude_target):
        assert build(0) is None
    assert b.sys_status(0) is not None and b.system_time(0) is not None


def test_target_messages_flag_nan_components():
    vehicle = FakeVehicle()
    vehicle.target = vehicle.target._replace(pos_ned_m=(math.nan, math.nan, -3.0), thrust=math.nan)
    b = MessageBuilders(vehicle)
    pt = parsed(b.position_target_local_ned(0))
    assert pt.type_mask == 1 | 2 and pt.coordinate_frame == M.MAV_FRAME_LOCAL_NED and pt.z == -3.0
    at = parsed(b.attitude_target(0))
    assert at.type_mask == 1 | 2 | 4 | 64 and list(at.q) == [1.0, 0.0, 0.0, 0.0]


def test_sys_status_bits_mavsdk_reads():
    vehicle = FakeVehicle()
    b = MessageBuilders(vehicle)
    s = parsed(b.sys_status(0))
    gps, prearm = M.MAV_SYS_STATUS_SENSOR_GPS, M.MAV_SYS_STATUS_PREARM_CHECK
    assert s.onboard_control_sensors_present & gps and s.onboard_control_sensors_health & gps
    assert s.onboard_control_sensors_health & prearm
    assert s.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    assert not s.onboard_control_sensors_enabled & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    assert s.voltage_battery == 0xFFFF and s.battery_remaining == -1
    vehicle.has_hil_data = vehicle.prearm_ok = False
    s = parsed(b.sys_status(0))
    assert not s.onboard_control_sensors_health & gps and not s.onboard_control_sensors_health & prearm
    vehicle.armed = True                                      # "always healthy when armed"
    s = parsed(b.sys_status(0))
    assert s.onboard_control_sensors_health & prearm
    assert s.onboard_control_sensors_enabled & M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS


def test_autopilot_version_capabilities_are_honest():
    av = parsed(MessageBuilders(FakeVehicle(), (1, 2, 3), uid=42).autopilot_version(0))
    cap = av.capabilities
    for bit in ("MISSION_INT", "MISSION_FLOAT", "COMMAND_INT", "PARAM_ENCODE_BYTEWISE", "MAVLINK2",
                "SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
        assert cap & getattr(M, "MAV_PROTOCOL_CAPABILITY_" + bit), bit
    for bit in ("PARAM_ENCODE_C_CAST", "MISSION_FENCE", "MISSION_RALLY", "FTP",
                "SET_POSITION_TARGET_GLOBAL_INT", "TERRAIN"):
        assert not cap & getattr(M, "MAV_PROTOCOL_CAPABILITY_" + bit), bit
    assert cap == CAPABILITIES
    assert av.flight_sw_version == (1 << 24 | 2 << 16 | 3 << 8 | 255) and av.uid == 42


def test_dist_est_and_actuators():
    b = MessageBuilders(FakeVehicle())
    d = parsed(b.dist_est(4000))
    assert (d.name, d.array_id, d.time_usec) == ("DIST_EST", 2, 4000)
    assert list(d.data[:3]) == pytest.approx([0.001, -0.002, 0.0005])
    assert list(d.data[3:5]) == pytest.approx([0.0125, -0.003]) and not any(d.data[5:])   # force
    a = parsed(b.actuator_output_status(4000))
    assert a.active == 4 and list(a.actuator[:4]) == [2000.0, 2100.0, 2200.0, 2300.0]
    es = parsed(b.extended_sys_state(0))
    assert es.landed_state == M.MAV_LANDED_STATE_ON_GROUND


def test_restart_phase_samples_from_the_restart_on(setup):
    wire, _, telemetry = setup

    def attitude_times(start_us, end_us):
        times = []
        for t in range(start_us, end_us, 1000):
            telemetry.poll(t)
            if wire.take("ATTITUDE"):
                times.append(t)
        return times

    assert attitude_times(0, 100_000) == [0, 20_000, 40_000, 60_000, 80_000]
    telemetry.restart_phase(107_000)                             # armed at 107 ms
    assert attitude_times(107_000, 200_000) == [107_000, 127_000, 147_000, 167_000, 187_000]
