"""Commander's mission start: global items uploaded before home are converted when it starts."""
import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.cli import _settings
from autopilot.commander import Commander
from autopilot.flight_controller import FlightController, MeasuredState
from autopilot.navigation.mission import item_from_wire
from dobc_sitl_shared.config import load_controller, load_vehicle

HOME = (47.397742, 8.545594, 488.0)
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def _vehicle():
    settings, _ = _settings(None)
    fc = FlightController(load_vehicle(None), load_controller(None), observer="none")
    return Commander(fc, settings)


def _item(seq, lat, lon, alt, command=mavlink.MAV_CMD_NAV_WAYPOINT):
    return item_from_wire(seq, REL, command, 1, (0.0, 0.0, 0.0, math.nan), lat, lon, alt, None)


def test_pending_positions_are_resolved_against_home_at_start():
    vehicle = _vehicle()
    items = [_item(0, HOME[0], HOME[1], 5.0, mavlink.MAV_CMD_NAV_TAKEOFF),
             _item(1, HOME[0] + 1e-4, HOME[1], 5.0)]           # 11.1 m North
    assert all(item.pos_enu_m is None for item in items)
    assert vehicle.set_mission(items) == (True, "")
    assert vehicle.start_mission(0) == (False, "no HIL data yet")
    vehicle.set_home(*HOME)
    vehicle.meas = MeasuredState(t=1.0)
    assert vehicle.start_mission(0) == (True, "")
    east, north, up = vehicle.mission_items[1].pos_enu_m
    assert (east, up) == pytest.approx((0.0, 5.0), abs=1e-3)
    assert north == pytest.approx(11.12, abs=0.01)


def test_an_infeasible_pending_item_refuses_the_start_and_says_which():
    vehicle = _vehicle()
    vehicle.set_mission([_item(0, HOME[0], HOME[1], 5.0, mavlink.MAV_CMD_NAV_TAKEOFF),
                         _item(1, HOME[0] + 2.0, HOME[1], 5.0)])   # 222 km away
    vehicle.set_home(*HOME)
    vehicle.meas = MeasuredState(t=1.0)
    ok, reason = vehicle.start_mission(0)
    assert not ok and reason.startswith("mission not feasible from home: item 1:"), reason
    assert vehicle.mission_items[1].pos_enu_m is None and vehicle.runner is None


def test_a_mission_whose_jump_names_no_item_is_refused_and_the_old_one_kept():
    vehicle = _vehicle()
    old = [_item(0, HOME[0], HOME[1], 5.0, mavlink.MAV_CMD_NAV_TAKEOFF)]
    assert vehicle.set_mission(old) == (True, "")
    jump = item_from_wire(1, mavlink.MAV_FRAME_MISSION, mavlink.MAV_CMD_DO_JUMP, 1,
                          (7.0, 1.0, 0.0, 0.0), 0.0, 0.0, 0.0, None)
    assert vehicle.set_mission(old + [jump]) == (False, "item 1: DO_JUMP to item 7, of 2 items")
    assert vehicle.mission_items == old


def test_mpc_xy_cruise_sets_the_speed_of_the_next_mission_and_is_checked():
    """MPC_XY_CRUISE (PX4's name) defaults to configs/autopilot.yaml's cruise_m_s; a mission
    started after a change flies its legs at the new speed; a value out of range is refused and
    changes nothing."""
    from autopilot.parameters import ParamError
    settings, _ = _settings(None)
    vehicle = Commander(FlightController(load_vehicle(None), load_controller(None),
                                         observer="none"), settings)
    params = vehicle.fc.params
    assert params.get("MPC_XY_CRUISE") == settings["cruise_m_s"] == 2.0
    items = [_item(0, HOME[0], HOME[1], 5.0, mavlink.MAV_CMD_NAV_TAKEOFF),
             _item(1, HOME[0] + 1e-4, HOME[1], 5.0)]
    vehicle.set_home(*HOME)
    vehicle.meas = MeasuredState(t=1.0)
    assert vehicle.set_mission(items) == (True, "")
    assert vehicle.start_mission(0) == (True, "")
    assert vehicle.runner.cruise == 2.0
    params.set("MPC_XY_CRUISE", 0.75)
    assert vehicle.runner.cruise == 2.0                  # the mission under way keeps its speed
    assert vehicle.start_mission(0) == (True, "")
    assert vehicle.runner.cruise == 0.75
    with pytest.raises(ParamError):
        params.set("MPC_XY_CRUISE", 0.0)
    assert params.get("MPC_XY_CRUISE") == 0.75 and vehicle.settings["cruise_m_s"] == 0.75
    assert settings["cruise_m_s"] == 2.0                 # the caller's settings are not touched
