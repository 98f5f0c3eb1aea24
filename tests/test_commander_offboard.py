"""The commander's offboard setpoints (its OffboardQueue): stamps ahead of the simulation take effect at their stamp."""
import math

import pytest
from test_commander_mission import _vehicle

from autopilot.core_types import MeasuredState
from autopilot.navigation.offboard_queue import MAX_PENDING_SETPOINTS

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
    assert vehicle.offboard.position.pos[1] == 1.0
    assert _position(vehicle, 10_300, 2.0) == (True, "")        # 0.3 s ahead: queued
    assert _position(vehicle, 10_200, 3.0) == (True, "")        # arrives later, due earlier
    _at(vehicle, 10.199)
    assert vehicle.offboard.position.pos[1] == 1.0
    _at(vehicle, 10.2)
    assert vehicle.offboard.position.pos[1] == 3.0 and vehicle.offboard.position.t0 == pytest.approx(10.2)
    _at(vehicle, 10.35)                                           # a step past the stamp
    assert vehicle.offboard.position.pos[1] == 2.0 and vehicle.offboard.position.t0 == pytest.approx(10.3)


def test_a_stamp_far_from_our_clock_is_taken_as_now():
    vehicle = _vehicle()
    _at(vehicle, 10.0)
    _position(vehicle, 5_000, 1.0)                               # e.g. MAVSDK's own uptime
    assert vehicle.offboard.position.t0 == 10.0
    _position(vehicle, 12_000, 2.0)                              # 2 s ahead: not our clock either
    assert vehicle.offboard.position.pos[1] == 2.0 and vehicle.offboard.position.t0 == 10.0


def test_queued_setpoints_keep_the_stream_fresh():
    vehicle = _vehicle()
    timeout = vehicle.settings["offboard_timeout_s"]
    _at(vehicle, 10.0, wall=0.0)
    assert not vehicle._offboard_fresh()                          # nothing in force yet
    _position(vehicle, 10_000, 1.0)
    _at(vehicle, 10.001, wall=timeout + 0.5)
    assert not vehicle._offboard_fresh()                          # silent for longer than the timeout
    _position(vehicle, 10_900, 2.0)                               # only a queued one arrives...
    assert vehicle._offboard_fresh()                              # ...and the stream is alive,
    assert not vehicle._offboard_fresh(entering=True)             # but not for entering OFFBOARD
    _at(vehicle, 10.9, wall=timeout + 0.6)                        # with the old target in force
    assert vehicle._offboard_fresh(entering=True)


def test_a_resend_replaces_the_queued_setpoint_and_the_queue_is_bounded():
    vehicle = _vehicle()
    _at(vehicle, 10.0)
    _position(vehicle, 10_000, 1.0)
    for north in (2.0, 3.0):                                      # the same time, sent twice
        assert _position(vehicle, 10_500, north) == (True, "")
    assert len(vehicle.offboard.pending) == 1
    _at(vehicle, 10.5)
    assert vehicle.offboard.position.pos[1] == 3.0
    for k in range(MAX_PENDING_SETPOINTS):                         # distinct stamps up to 11.0 s
        assert _position(vehicle, 10_501 + k // 2, 0.0)[0]          # (and each one resent)
    assert len(vehicle.offboard.pending) == 500
    vehicle.offboard.last_heard_wall = -1.0
    vehicle.offboard.pending.extend([(11.0, 0, None, 0.0)] * 500)         # fill it up to the bound
    ok, reason = _position(vehicle, 11_200, 0.0)                  # a new time: no room
    assert not ok and "queued" in reason
    assert vehicle.offboard.last_heard_wall == -1.0                     # a refused one is not heard


def test_disarming_forgets_the_stream():
    vehicle = _vehicle()
    _at(vehicle, 10.0)
    _position(vehicle, 10_000, 1.0)
    _position(vehicle, 10_400, 2.0)
    vehicle.armed = True
    vehicle._disarm("Disarmed")
    assert vehicle.offboard.position is None and vehicle.offboard.pending == []
