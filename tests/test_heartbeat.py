"""HEARTBEAT contents (PX4 modes, flags, status) and its 1 Hz wall-time pacing."""
import pytest
from fake_vehicle import FakeVehicle
from gcs_wire import Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.heartbeat import CHANGES_PER_PERIOD, Heartbeat
from autopilot.services.vehicle_api import AutoSubMode, MainMode
from dobc_sitl_shared.px4_modes import custom_mode as px4_custom_mode

M = mavlink


def beat(vehicle):
    wire = Wire()
    wire.send(Heartbeat(vehicle, wire.send).message())
    return wire.sent[0]


def test_identity_and_custom_mode():
    vehicle = FakeVehicle()
    vehicle.main_mode, vehicle.sub_mode = MainMode.AUTO, AutoSubMode.MISSION
    hb = beat(vehicle)
    assert (hb.type, hb.autopilot, hb.mavlink_version) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 3)
    assert hb.custom_mode == 4 << 16 | 4 << 24 == 0x04040000
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and hb.base_mode & M.MAV_MODE_FLAG_AUTO_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert px4_custom_mode(MainMode.OFFBOARD, 0) == 0x00060000


@pytest.mark.parametrize("armed, hil, status", [
    (False, False, M.MAV_STATE_BOOT), (False, True, M.MAV_STATE_STANDBY),
    (True, True, M.MAV_STATE_ACTIVE), (True, False, M.MAV_STATE_CRITICAL),
])
def test_system_status_and_armed_flag(armed, hil, status):
    vehicle = FakeVehicle(has_hil_data=hil)
    vehicle.armed = armed
    hb = beat(vehicle)
    assert hb.system_status == status
    assert bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) == armed


def test_one_hertz_wall_time_without_catch_up_burst():
    wire = Wire()
    hb = Heartbeat(FakeVehicle(), wire.send)
    times = [100.0, 100.5, 100.999, 101.0, 101.7, 102.0, 102.01]
    sent_at = []
    for t in times:
        before = len(wire.sent)
        hb.poll(t)
        if len(wire.sent) > before:
            sent_at.append(t)
    assert sent_at == [100.0, 101.0, 102.0]
    hb.poll(110.3)                   # after an 8 s stall: one heartbeat, then the grid restarts
    hb.poll(110.4)
    hb.poll(111.29)
    hb.poll(111.3)
    assert len(wire.sent) == 5


def test_every_change_of_armed_state_or_mode_is_sent_at_once_but_not_in_a_flood():
    wire = Wire()
    vehicle = FakeVehicle()
    hb = Heartbeat(vehicle, wire.send)
    hb.poll(100.0)                            # the grid's first
    hb.poll(100.2)                            # nothing changed: nothing sent
    vehicle.armed = True
    hb.poll(100.21)                           # armed: at once
    vehicle.main_mode, vehicle.sub_mode = MainMode.AUTO, AutoSubMode.LOITER
    hb.poll(100.22)                           # a hold 10 ms later: at once too
    vehicle.sub_mode = AutoSubMode.LAND
    hb.poll(100.23)                           # and the landing after it
    hb.poll(100.5)
    vehicle.armed = False
    hb.poll(100.9)                            # disarmed: at once
    hb.poll(101.0)                            # the 1 Hz grid goes on regardless
    sent = [(bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED), m.custom_mode) for m in wire.sent]
    loiter = px4_custom_mode(MainMode.AUTO, AutoSubMode.LOITER)
    land = px4_custom_mode(MainMode.AUTO, AutoSubMode.LAND)
    assert sent == [(False, sent[0][1]), (True, sent[0][1]), (True, loiter), (True, land),
                    (False, land), (False, land)]


def test_changes_beyond_the_budget_wait_for_it():
    wire = Wire()
    vehicle = FakeVehicle()
    hb = Heartbeat(vehicle, wire.send)
    hb.poll(100.0)
    for k in range(CHANGES_PER_PERIOD + 3):  # a flood of arm/disarm flips, 10 ms apart
        vehicle.armed = not vehicle.armed
        hb.poll(100.1 + 0.01 * k)
    assert len(wire.sent) == 1 + CHANGES_PER_PERIOD
    vehicle.armed = not vehicle.armed
    hb.poll(100.99)                           # the budget's first extra is 0.89 s old: still full
    assert len(wire.sent) == 1 + CHANGES_PER_PERIOD
    hb.poll(101.0)                            # the grid: the state now, whatever the budget
    assert len(wire.sent) == 2 + CHANGES_PER_PERIOD
    assert bool(wire.sent[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED) == vehicle.armed
    vehicle.armed = not vehicle.armed
    hb.poll(101.11)                           # the first extra left the window: at once again
    assert len(wire.sent) == 3 + CHANGES_PER_PERIOD
