"""Commands whose used arguments are NaN, infinite or out of their envelope: each is answered
MAV_RESULT_DENIED with a STATUSTEXT saying why, and the vehicle is not asked to do anything
(docs/reliability.md, "Bad input the suite covers")."""
import math

import pytest
from test_commands import HOME, ack_of, long, send, setup  # noqa: F401 (the fixture)

from autopilot.services.vehicle_api import MainMode

NAN, INF = math.nan, math.inf
ARM, SET_MODE, TAKEOFF, MISSION_START, SET_CURRENT, INTERVAL = 400, 176, 22, 300, 224, 511


@pytest.mark.parametrize("params, text", [
    ((ARM, NAN), "neither 0 nor 1"),
    ((ARM, 2.0), "neither 0 nor 1"),
    ((SET_MODE, NAN, 4.0, 3.0), "only PX4 custom modes"),
    ((SET_MODE, 1.0, NAN, 0.0), "unknown mode"),
    ((SET_MODE, 1.0, 99.0, 0.0), "unknown mode"),
    ((SET_MODE, 1.0, 4.0, NAN), "unknown mode"),
    ((SET_MODE, 1.0, 4.0, 3.5), "unknown mode"),
    ((SET_MODE, 1.0, INF, 0.0), "unknown mode"),
    ((TAKEOFF, 0, 0, 0, NAN, NAN, NAN, INF), "altitude"),
    ((TAKEOFF, 0, 0, 0, NAN, NAN, NAN, -INF), "altitude"),
    ((TAKEOFF, 0, 0, 0, NAN, NAN, NAN, HOME[2] - 5.0), "altitude"),
    ((MISSION_START, NAN), "invalid"),
    ((MISSION_START, -1.0), "invalid"),
    ((MISSION_START, 1.5), "invalid"),
    ((MISSION_START, 70000.0), "invalid"),
    ((SET_CURRENT, NAN), "invalid"),
    ((SET_CURRENT, INF), "invalid"),
])
def test_bad_arguments_are_denied_with_a_reason_and_change_nothing(setup, params, text):  # noqa: F811
    wire, vehicle, _, service = setup
    vehicle.main_mode = MainMode.POSCTL
    before = (vehicle.armed, vehicle.main_mode, vehicle.sub_mode)
    msgs = send(wire, service, long(*params))
    assert ack_of(msgs).result == 2                          # MAV_RESULT_DENIED
    reasons = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert len(reasons) == 1 and text in reasons[0], reasons
    assert vehicle.calls == [] and (vehicle.armed, vehicle.main_mode, vehicle.sub_mode) == before


@pytest.mark.parametrize("msg_id, interval", [(NAN, 100_000), (-1.0, 100_000), (30, NAN),
                                              (30, -5.0), (30, INF)])
def test_bad_message_intervals_are_denied(setup, msg_id, interval):  # noqa: F811
    wire, _, _, service = setup
    assert ack_of(send(wire, service, long(INTERVAL, msg_id, interval))).result == 2
