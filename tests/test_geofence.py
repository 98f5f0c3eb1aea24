"""The geofence's geometry (autopilot/navigation/geofence.py) and the commander's use of it."""
import math

from pymavlink.dialects.v20 import common as mavlink
from test_commander_mission import HOME, REL, _vehicle

from autopilot.core_types import MeasuredState
from autopilot.navigation.geofence import Geofence
from autopilot.navigation.mission import item_from_wire

NAN = math.nan


def test_zero_limits_are_no_fence_and_each_limit_is_judged_alone():
    assert Geofence.of(0.0, 0.0) is None
    hor = Geofence.of(3.0, 0.0)
    assert hor.outside((0.0, 0.0, 1e6)) == ""                     # no height limit
    assert hor.outside((3.0, 0.0, 1.0)) == ""                     # on the edge: inside
    assert hor.outside((2.2, 2.2, 1.0)) == "3.1 m from home (GF_MAX_HOR_DIST 3 m)"
    ver = Geofence.of(0.0, 4.0)
    assert ver.outside((1e6, 0.0, 4.0)) == ""
    assert ver.limit((0.0, 0.0, 4.01)) == "GF_MAX_VER_DIST 4 m"


def test_nan_coordinates_are_not_judged_and_back_inside_needs_a_margin():
    fence = Geofence.of(10.0, 5.0)
    assert fence.outside((NAN, NAN, 4.0)) == "" and fence.outside((NAN, 20.0, NAN)) == ""
    assert fence.breached((10.5, 0.0, 1.0))
    assert not fence.breached((9.5, 0.0, 1.0)) and not fence.well_inside((9.5, 0.0, 1.0))
    assert fence.well_inside((8.9, 0.0, 4.4))


def _item(seq, lat, lon, alt, home=HOME):
    return item_from_wire(seq, REL, mavlink.MAV_CMD_NAV_WAYPOINT, 1, (0.0, 0.0, 0.0, NAN), lat,
                          lon, alt, home)


def test_a_mission_with_an_item_outside_is_refused_and_the_old_one_kept():
    vehicle = _vehicle()
    vehicle.set_home(*HOME)
    inside = [_item(0, HOME[0], HOME[1], 3.0), _item(1, HOME[0] + 2e-5, HOME[1], 3.0)]
    assert vehicle.set_mission(inside) == (True, "")
    vehicle.fc.params.set("GF_MAX_HOR_DIST", 5.0)
    vehicle.fc.params.set("GF_MAX_VER_DIST", 4.0)
    far = [_item(0, HOME[0], HOME[1], 3.0), _item(1, HOME[0] + 1e-4, HOME[1], 3.0)]   # 11 m
    ok, reason = vehicle.set_mission(far)
    assert not ok and reason == "item 1 outside the geofence: 11.1 m from home (GF_MAX_HOR_DIST 5 m)"
    high = [_item(0, HOME[0], HOME[1], 4.5)]
    assert vehicle.set_mission(high)[1].startswith("item 0 outside the geofence: 4.5 m above")
    assert vehicle.mission_items == inside
    vehicle.fc.params.set("GF_MAX_HOR_DIST", 0.0)
    vehicle.fc.params.set("GF_MAX_VER_DIST", 0.0)
    assert vehicle.fence is None and vehicle.set_mission(far) == (True, "")
    # Uploaded before home was known: judged when the mission starts.
    vehicle.fc.params.set("GF_MAX_HOR_DIST", 5.0)
    pending = [_item(0, HOME[0] + 1e-4, HOME[1], 3.0, home=None)]
    assert vehicle.set_mission(pending) == (True, "")
    vehicle.step(MeasuredState(t=1.0), (1_000_000,), 0.0)
    ok, reason = vehicle.start_mission(0)
    assert not ok and reason.startswith("item 0 outside the geofence: 11.1 m from home")
