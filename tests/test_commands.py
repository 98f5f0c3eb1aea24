"""Commands -> COMMAND_ACK, over real MAVLink bytes, with the real telemetry and mission services."""
import math

import pytest
from fake_vehicle import HOME, FakeVehicle
from gcs_wire import AP_COMP, AP_SYS, Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.commands import CommandService
from autopilot.services.mission_protocol import MissionProtocol
from autopilot.services.statustext import StatusText
from autopilot.services.telemetry import MessageBuilders, Telemetry
from autopilot.services.vehicle_api import AutoSubMode, MainMode

M = mavlink
NAN = math.nan


@pytest.fixture
def setup():
    wire, vehicle = Wire(), FakeVehicle()
    text = StatusText(wire.send)
    mission = MissionProtocol(vehicle, wire.send, text)
    telemetry = Telemetry(wire.send, MessageBuilders(vehicle).builders())
    return wire, vehicle, mission, CommandService(vehicle, wire.send, text, telemetry, mission)


def long(command, *params, confirmation=0):
    params = list(params) + [0.0] * (7 - len(params))
    return M.MAVLink_command_long_message(AP_SYS, AP_COMP, command, confirmation, *params)


def send(wire, service, msg, wall=0.0, sysid=255):
    service.handle(wire.from_gcs(msg, sysid), 0, wall)
    return wire.take()


def ack_of(msgs):
    acks = [m for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert len(acks) == 1
    return acks[0]


def calls(vehicle, name):
    return [c for c in vehicle.calls if c[0] == name]


def test_arm_refused_without_hil_data_with_reason(setup):
    wire, vehicle, _, service = setup
    vehicle.has_hil_data = vehicle.prearm_ok = False
    msgs = send(wire, service, long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "STATUSTEXT"]
    ack = msgs[0]
    assert (ack.command, ack.result) == (400, M.MAV_RESULT_DENIED)
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert msgs[1].text == "Arming denied: no HIL data from the simulator"
    assert not vehicle.armed
    ack = ack_of(send(wire, service, long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 21196.0)))
    assert ack.result == M.MAV_RESULT_ACCEPTED and vehicle.calls[-1] == ("arm", True)


def test_arm_disarm_and_idempotent_states(setup):
    wire, vehicle, _, service = setup
    assert ack_of(send(wire, service, long(400, 1.0))).result == M.MAV_RESULT_ACCEPTED
    assert vehicle.armed and calls(vehicle, "arm") == [("arm", False)]
    assert ack_of(send(wire, service, long(400, 1.0))).result == M.MAV_RESULT_ACCEPTED
    assert len(calls(vehicle, "arm")) == 1                       # already armed: not asked again
    vehicle.refuse["disarm"] = "in the air"
    msgs = send(wire, service, long(400, 0.0))
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED and "in the air" in msgs[1].text
    assert ack_of(send(wire, service, long(400, 0.0, 21196.0))).result == M.MAV_RESULT_DENIED
    del vehicle.refuse["disarm"]
    assert ack_of(send(wire, service, long(400, 0.0, 21196.0))).result == M.MAV_RESULT_ACCEPTED
    assert calls(vehicle, "disarm")[-1] == ("disarm", True) and not vehicle.armed
    assert ack_of(send(wire, service, long(400, 0.5))).result == M.MAV_RESULT_DENIED


@pytest.mark.parametrize("p1, p2, p3, result, call", [
    (1.0, 4.0, 4.0, M.MAV_RESULT_ACCEPTED, (4, 4)),        # MAVSDK start_mission
    (129.0, 4.0, 3.0, M.MAV_RESULT_ACCEPTED, (4, 3)),      # armed flag too: ignored, as PX4
    (1.0, 6.0, 0.0, M.MAV_RESULT_ACCEPTED, (6, 0)),        # offboard
    (0.0, 4.0, 4.0, M.MAV_RESULT_DENIED, None),            # no custom-mode flag
    (1.0, 9.0, 0.0, M.MAV_RESULT_DENIED, None),            # unknown main mode
    (1.0, 4.0, 0.0, M.MAV_RESULT_DENIED, None),            # AUTO needs a sub mode
    (1.0, 4.0, 9.0, M.MAV_RESULT_DENIED, None),
    (1.0, 2.0, 3.0, M.MAV_RESULT_DENIED, None),            # sub mode only for AUTO
    (1.0, 4.5, 4.0, M.MAV_RESULT_DENIED, None),
    (NAN, 4.0, 4.0, M.MAV_RESULT_DENIED, None),
])
def test_do_set_mode(setup, p1, p2, p3, result, call):
    wire, vehicle, _, service = setup
    msgs = send(wire, service, long(M.MAV_CMD_DO_SET_MODE, p1, p2, p3))
    assert ack_of(msgs).result == result
    assert calls(vehicle, "set_mode") == ([("set_mode", *call)] if call else [])
    if result != M.MAV_RESULT_ACCEPTED:
        assert msgs[-1].get_type() == "STATUSTEXT"


def test_set_mode_refused_by_vehicle_and_same_mode(setup):
    wire, vehicle, _, service = setup
    vehicle.refuse["set_mode"] = "no offboard setpoints"
    msgs = send(wire, service, long(176, 1.0, 6.0, 0.0))
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED
    assert msgs[1].text == "Mode change denied: no offboard setpoints"
    vehicle.main_mode, vehicle.sub_mode = MainMode.AUTO, AutoSubMode.LOITER
    assert ack_of(send(wire, service, long(176, 1.0, 4.0, 3.0))).result == M.MAV_RESULT_ACCEPTED
    assert len(calls(vehicle, "set_mode")) == 1                 # already there: not asked


def test_takeoff_altitudes(setup):
    wire, vehicle, _, service = setup
    assert ack_of(send(wire, service, long(22, NAN, 0, 0, NAN, NAN, NAN, NAN))).result == M.MAV_RESULT_ACCEPTED
    assert ack_of(send(wire, service, long(22, 0, 0, 0, NAN, NAN, NAN, HOME[2] + 2.5))).result == 0
    msgs = send(wire, service, long(22, 0, 0, 0, 0, 0, 0, 10.0))     # ArduPilot-style relative
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED and "AMSL" in msgs[1].text
    cint = M.MAVLink_command_int_message(AP_SYS, AP_COMP, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 22, 0, 0,
                                         0, 0, 0, NAN, 0, 0, 3.0)
    assert ack_of(send(wire, service, cint)).result == M.MAV_RESULT_ACCEPTED
    cint = M.MAVLink_command_int_message(AP_SYS, AP_COMP, M.MAV_FRAME_LOCAL_NED, 22, 0, 0,
                                         0, 0, 0, NAN, 0, 0, 3.0)
    assert ack_of(send(wire, service, cint)).result == M.MAV_RESULT_DENIED
    assert [c[1] for c in calls(vehicle, "takeoff")] == [None, pytest.approx(2.5), 3.0]
    vehicle.home = None
    assert ack_of(send(wire, service, long(22, 0, 0, 0, 0, 0, 0, 500.0))).result == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_land_and_rtl(setup):
    wire, vehicle, _, service = setup
    assert ack_of(send(wire, service, long(21, 0, 0, 0, NAN))).result == M.MAV_RESULT_ACCEPTED
    vehicle.refuse["return_to_launch"] = "not armed"
    msgs = send(wire, service, long(20))
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED and msgs[1].text == "RTL denied: not armed"
    assert [c[0] for c in vehicle.calls] == ["land", "return_to_launch"]


def give_mission(wire, mission, n=3):
    """Upload ``n`` local waypoints through the mission protocol."""
    mission.handle(wire.from_gcs(M.MAVLink_mission_count_message(AP_SYS, AP_COMP, n, 0)), 0, 0.0)
    for k in range(n):
        mission.handle(wire.from_gcs(M.MAVLink_mission_item_int_message(
            AP_SYS, AP_COMP, k, M.MAV_FRAME_LOCAL_NED, 16, 0, 1, 0, 0, 0, NAN, 10_000 * k, 0, -2.0, 0)),
            0, 0.0)
    assert len(mission.items) == n


def test_mission_start_and_set_current(setup):
    wire, vehicle, mission, service = setup
    msgs = send(wire, service, long(300, 0, 0))
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED and msgs[1].text == "Mission start denied: no mission"
    give_mission(wire, mission)
    wire.take()
    assert ack_of(send(wire, service, long(300, 1, 2))).result == M.MAV_RESULT_ACCEPTED
    assert calls(vehicle, "start_mission") == [("start_mission", 1)]
    assert ack_of(send(wire, service, long(300, 1.5))).result == M.MAV_RESULT_DENIED
    msgs = send(wire, service, long(224, 2))
    assert ack_of(msgs).result == M.MAV_RESULT_ACCEPTED
    assert [m.seq for m in msgs if m.get_type() == "MISSION_CURRENT"] == [2]
    assert ack_of(send(wire, service, long(224, 7))).result == M.MAV_RESULT_DENIED
    assert ack_of(send(wire, service, long(224, -1))).result == M.MAV_RESULT_ACCEPTED
    assert mission.current_seq == 2


def test_message_interval_and_request_message_ack_first(setup):
    wire, _, _, service = setup
    assert ack_of(send(wire, service, long(511, 30, 100_000))).result == M.MAV_RESULT_ACCEPTED
    assert ack_of(send(wire, service, long(511, 24, 100_000))).result == M.MAV_RESULT_DENIED  # GPS_RAW_INT
    assert ack_of(send(wire, service, long(511, 30, NAN))).result == M.MAV_RESULT_DENIED
    msgs = send(wire, service, long(512, 148))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    msgs = send(wire, service, long(512, 244, 30))
    assert msgs[1].get_type() == "MESSAGE_INTERVAL" and msgs[1].interval_us == 100_000
    msgs = send(wire, service, long(520, 1))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    msgs = send(wire, service, long(410))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "HOME_POSITION"] and msgs[0].result == 0
    assert ack_of(send(wire, service, long(512, -3))).result == M.MAV_RESULT_DENIED


def test_get_home_position_before_home(setup):
    wire, vehicle, _, service = setup
    vehicle.home = None
    msgs = send(wire, service, long(410))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK"]
    assert msgs[0].result == M.MAV_RESULT_TEMPORARILY_REJECTED


def test_unsupported_command(setup):
    wire, vehicle, _, service = setup
    ack = ack_of(send(wire, service, long(M.MAV_CMD_DO_SET_SERVO, 1, 1500)))
    assert (ack.command, ack.result) == (M.MAV_CMD_DO_SET_SERVO, M.MAV_RESULT_UNSUPPORTED)
    assert vehicle.calls == []


def test_repeat_with_confirmation_is_answered_without_acting_twice(setup):
    wire, vehicle, _, service = setup
    first = long(22, 0, 0, 0, NAN, NAN, NAN, HOME[2] + 2.0)
    repeat = long(22, 0, 0, 0, NAN, NAN, NAN, HOME[2] + 2.0, confirmation=1)
    assert ack_of(send(wire, service, first, wall=10.0)).result == 0
    assert ack_of(send(wire, service, repeat, wall=10.5)).result == 0
    assert len(calls(vehicle, "takeoff")) == 1
    # A refused command repeats its refusal, also without asking again.
    vehicle.refuse["land"] = "not flying"
    send(wire, service, long(21), wall=11.0)
    msgs = send(wire, service, long(21, confirmation=1), wall=11.2)
    assert ack_of(msgs).result == M.MAV_RESULT_DENIED and len(calls(vehicle, "land")) == 1
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK"]


def test_repeat_rules_new_params_other_sender_zero_confirmation_and_window(setup):
    wire, vehicle, _, service = setup
    send(wire, service, long(21), wall=0.0)
    send(wire, service, long(21, 0, 0, 0, 1.0, confirmation=1), wall=0.1)      # other params
    send(wire, service, long(21, confirmation=1), wall=0.2, sysid=254)          # other sender
    send(wire, service, long(21), wall=0.3)                                     # confirmation 0
    send(wire, service, long(21, confirmation=1), wall=5.0)                     # after the window
    assert len(calls(vehicle, "land")) == 5
    send(wire, service, long(21, confirmation=2), wall=5.5)                     # a real retry
    assert len(calls(vehicle, "land")) == 5


def test_repeated_query_is_answered_again(setup):
    wire, _, _, service = setup
    send(wire, service, long(512, 148))
    msgs = send(wire, service, long(512, 148, confirmation=1))
    assert [m.get_type() for m in msgs] == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
