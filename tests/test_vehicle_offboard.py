"""SimVehicle's offboard setpoints: stamps ahead of the simulation take effect at their stamp."""
import math

import pytest

from autopilot.flight_controller import MeasuredState
from autopilot.vehicle import MAX_PENDING_SETPOINTS
from test_vehicle_mission import _vehicle

NAN3 = (math.nan, math.nan, math.nan)


def _at(vehicle, t, wall=0.0):
    vehicle.step(MeasuredState(t=t), (int(t * 1e6),), wall)


def _position(vehicle, stamp_ms, north):
    return vehicle.position_target(stamp_ms, 0, (north, 0.0, -1.0), (0.0, 0.0, 0.0),
                                   (0.0, 0.0, 0.0), 0.0, math.nan)


def test_a_setpoint_stamped_ahead_takes_effect_at_its_stamp():
    vehicle = _vehicle()
    _at(vehicle, 10.0)
    assert _position(vehicle, 10_000, 1.0) == (True, "")        # now: in force at once
    assert vehicle.offboard_pos.pos[1] == 1.0
    assert _position(vehicle, 10_300, 2.0) == (True, "")        # 0.3 s ahead: queued
    assert _position(vehicle, 10_200, 3.0) == (True, "")        # arrives later, due earlier
    _at(vehicle, 10.199)
    assert vehicle.offboard_pos.pos[1] == 1.0
    _at(vehicle, 10.2)
    assert vehicle.offboard_pos.pos[1] == 3.0 and vehicle.offboard_pos.t0 == pytest.approx(10.2)
    _at(vehicle, 10.35)                                           # a step past the stamp
    assert vehicle.offboard_pos.pos[1] == 2.0 and vehicle.offboard_pos.t0 == pytest.approx(10.3)


def test_a_stamp_far_from_our_clock_is_taken_as_now():
    vehicle = _vehicle()
    _at(vehicle, 10.0)
    _position(vehicle, 5_000, 1.0)                               # e.g. MAVSDK's own uptime
    assert vehicle.offboard_pos.t0 == 10.0
    _position(vehicle, 12_000, 2.0)                              # 2 s ahead: not our clock either
    assert vehicle.offboard_pos.pos[1] == 2.0 and vehicle.offboard_pos.t0 == 10.0


def test_queued_setpoints_keep_the_stream_fresh_and_the_queue_is_bounded():
    vehicle = _vehicle()
    timeout = vehicle.settings["offboard_timeout_s"]
    _at(vehicle, 10.0, wall=0.0)
    assert not vehicle._offboard_fresh()                          # nothing in force yet
    _position(vehicle, 10_000, 1.0)
    _at(vehicle, 10.001, wall=timeout + 0.5)
    assert not vehicle._offboard_fresh()                          # silent for longer than the timeout
    _position(vehicle, 10_900, 2.0)                               # only a queued one arrives...
    assert vehicle._offboard_fresh()                              # ...and the stream is alive
    for k in range(MAX_PENDING_SETPOINTS - 1):
        assert _position(vehicle, 10_002 + k % 800, 0.0)[0]
    ok, reason = _position(vehicle, 10_500, 0.0)
    assert not ok and "queued" in reason
