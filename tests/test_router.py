"""Router: addressing rules, dispatch to every service, periodic work in the right clocks."""
import random
from collections import Counter

import pytest
from fake_vehicle import FakeVehicle
from gcs_wire import AP_COMP, AP_SYS, Wire
from pymavlink.dialects.v20 import common as mavlink
from test_params_protocol import make_table

from autopilot.services.router import Router

M = mavlink


@pytest.fixture
def setup():
    wire, vehicle = Wire(), FakeVehicle()
    return wire, vehicle, Router(vehicle, wire.send, make_table(), sysid=AP_SYS, compid=AP_COMP)


def poll_at(router, vehicle, t_us):
    """One control step at ``t_us``: the vehicle's snapshots carry that time, as the real ones do."""
    vehicle.snapshot = vehicle.snapshot._replace(time_usec=t_us)
    vehicle.target = vehicle.target._replace(time_usec=t_us)
    router.poll(t_us, 0.0)


def sample_ms(msg):
    """The simulation time (ms) a telemetry message was sampled at; None for untimed ones."""
    if hasattr(msg, "time_boot_ms"):
        return msg.time_boot_ms
    return msg.time_usec // 1000 if hasattr(msg, "time_usec") else None


def read_param(target_system=AP_SYS, target_component=AP_COMP):
    return M.MAVLink_param_request_read_message(target_system, target_component, b"", 0)


@pytest.mark.parametrize("target_system, target_component, answered", [
    (AP_SYS, AP_COMP, True), (0, 0, True), (AP_SYS, 0, True), (0, AP_COMP, True),
    (2, AP_COMP, False), (AP_SYS, 5, False), (AP_SYS, M.MAV_COMP_ID_MISSIONPLANNER, False),
])
def test_target_ids(setup, target_system, target_component, answered):
    wire, _, router = setup
    router.handle(wire.from_gcs(read_param(target_system, target_component)), 0, 0.0)
    assert wire.types() == (["PARAM_VALUE"] if answered else [])


def test_mission_planner_component_reaches_the_mission_service(setup):
    wire, _, router = setup
    msg = M.MAVLink_mission_request_list_message(AP_SYS, M.MAV_COMP_ID_MISSIONPLANNER, 0)
    router.handle(wire.from_gcs(msg), 0, 0.0)
    assert wire.types() == ["MISSION_COUNT"]


def test_own_system_id_is_ignored_and_any_other_accepted(setup):
    wire, _, router = setup
    router.handle(wire.from_gcs(read_param(), sysid=AP_SYS), 0, 0.0)
    assert wire.types() == []
    router.handle(wire.from_gcs(read_param(), sysid=42, compid=7), 0, 0.0)
    assert wire.types() == ["PARAM_VALUE"]


def test_unrouted_messages_are_ignored(setup):
    wire, _, router = setup
    router.handle(wire.from_gcs(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)), 0, 0.0)
    router.handle(wire.from_gcs(M.MAVLink_mission_item_reached_message(3)), 0, 0.0)
    assert wire.types() == []


def test_every_service_is_reachable(setup):
    wire, vehicle, router = setup
    router.handle(wire.from_gcs(M.MAVLink_command_long_message(AP_SYS, AP_COMP, 400, 0, 1, 0, 0, 0, 0, 0, 0)), 0, 0.0)
    router.handle(wire.from_gcs(M.MAVLink_mission_clear_all_message(AP_SYS, AP_COMP, 0)), 0, 0.0)
    router.handle(wire.from_gcs(M.MAVLink_param_request_list_message(AP_SYS, AP_COMP)), 0, 0.0)
    router.handle(wire.from_gcs(M.MAVLink_set_position_target_local_ned_message(
        0, AP_SYS, AP_COMP, 1, 2552, 1, 2, -3, 0, 0, 0, 0, 0, 0, 0, 0)), 0, 0.0)
    assert "COMMAND_ACK" in wire.types() and "MISSION_ACK" in wire.types()
    assert [c[0] for c in vehicle.calls] == ["arm", "set_mission", "position_target"]
    assert router.params.streaming


def test_poll_runs_heartbeat_on_wall_time_and_telemetry_on_sim_time(setup):
    wire, _, router = setup
    # 3 s of wall time while the simulation stands still (paused at 0).
    for k in range(3001):
        router.poll(0, k * 0.001)
    counts = Counter(wire.types())
    assert counts["HEARTBEAT"] == 4 and counts["ATTITUDE"] == 1
    wire.take()
    # 1 s of simulation in 10 ms of wall time (100x real time).
    for k in range(1, 1001):
        router.poll(k * 1000, 3.0 + k * 1e-5)
    counts = Counter(wire.types())
    assert counts["HEARTBEAT"] == 0 and counts["ATTITUDE"] == 50


def test_poll_streams_params_and_times_out_uploads(setup):
    wire, _, router = setup
    router.handle(wire.from_gcs(M.MAVLink_param_request_list_message(AP_SYS, AP_COMP)), 0, 0.0)
    router.handle(wire.from_gcs(M.MAVLink_mission_count_message(AP_SYS, AP_COMP, 2, 0)), 0, 0.0)
    for k in range(2000):
        router.poll(0, k * 0.001)
    counts = Counter(wire.types())
    assert counts["PARAM_VALUE"] == 5
    assert counts["MISSION_REQUEST_INT"] == 6                    # first + 5 retries
    assert any(m.get_type() == "MISSION_ACK" and m.type == M.MAV_MISSION_OPERATION_CANCELLED
               for m in wire.sent)


def test_navigator_progress_goes_through_router_mission(setup):
    wire, _, router = setup
    router.mission.on_reached(0)                                 # no mission: ignored
    assert wire.types() == []


def _random_message(cls, rng):
    """A ``cls`` message with random field values: any integer in range, odd floats, junk text."""
    odd = [0.0, -0.0, 1.0, -1.0, 21196.0, 1e30, -1e30, float("nan"), float("inf"), float("-inf")]
    args = []
    for name, ftype, length in zip(cls.fieldnames, cls.fieldtypes,
                                   [cls.array_lengths[cls.ordered_fieldnames.index(n)]
                                    for n in cls.fieldnames]):
        if name == "target_system":
            value = rng.choice([0, AP_SYS])
        elif name == "target_component":
            value = rng.choice([0, AP_COMP])
        elif ftype == "char":
            value = bytes(rng.randrange(32, 127) for _ in range(rng.randrange(length + 1)))
        elif ftype == "float":
            pick = lambda: rng.choice(odd) if rng.random() < 0.5 else rng.uniform(-1e4, 1e4)  # noqa: E731
            value = [pick() for _ in range(length)] if length else pick()
        else:
            bits = int(ftype.strip("uint_t") or 8)
            lo, hi = (0, 2**bits - 1) if ftype.startswith("u") else (-2**(bits - 1), 2**(bits - 1) - 1)
            pick = lambda: rng.choice([lo, hi, 0, 1, rng.randint(lo, hi)])  # noqa: E731
            value = [pick() for _ in range(length)] if length else pick()
        args.append(value)
    return cls(*args)


def test_random_field_values_never_crash_a_service(setup):
    wire, vehicle, router = setup
    rng = random.Random(7)
    kinds = sorted(router.params.HANDLED | router.mission.HANDLED | router.commands.HANDLED
                   | router.offboard.HANDLED)
    classes = [M.mavlink_map[getattr(M, "MAVLINK_MSG_ID_" + kind)] for kind in kinds]
    for k in range(3000):
        cls = classes[k % len(classes)]
        router.handle(wire.from_gcs(_random_message(cls, rng)), k * 1000, k * 0.01)
        router.poll(k * 1000, k * 0.01)
    assert wire.sent                              # it answered, and nothing raised


def test_arming_restarts_the_telemetry_phase(setup):
    wire, vehicle, router = setup

    def attitude_times(start_us, end_us):
        times = []
        for t in range(start_us, end_us, 1000):
            poll_at(router, vehicle, t)
            times += [m.time_boot_ms * 1000 for m in wire.take("ATTITUDE")]
        return times

    assert attitude_times(0, 50_000) == [0, 20_000, 40_000]
    vehicle.armed = True                                          # armed at 53 ms
    assert attitude_times(53_000, 100_000) == [53_000, 73_000, 93_000]
    vehicle.armed = False
    assert attitude_times(100_000, 130_000) == [113_000]          # disarming changes nothing


def test_the_phase_restarts_at_the_first_armed_step_not_at_a_poll_between_steps(setup):
    wire, vehicle, router = setup
    for t in range(0, 41_000, 1000):
        router.poll(t, 0.0)
    wire.take()
    vehicle.armed = True                      # armed by a command handled after the 40 ms step
    router.poll(40_000, 0.0)                  # the daemon's idle poll, still at the old time
    assert wire.take("ATTITUDE") == []        # no restart (and no duplicate samples) yet
    times = []
    for t in range(41_000, 82_000, 1000):
        poll_at(router, vehicle, t)
        times += [m.time_boot_ms * 1000 for m in wire.take("ATTITUDE")]
    assert times == [41_000, 61_000, 81_000]


def test_telemetry_leaves_one_message_a_step_sampled_when_due_and_all_between_steps(setup):
    wire, vehicle, router = setup
    vehicle.armed = True
    sent_at = []                                  # (poll time, message)
    for t in range(0, 2_001_000, 1000):
        poll_at(router, vehicle, t)
        sent_at += [(t, m) for m in wire.take() if sample_ms(m) is not None]
    per_step = Counter(t for t, _ in sent_at)
    assert max(per_step.values()) == 1           # every stream is due at 0 ms: still one a step
    stamps = Counter((m.get_type(), sample_ms(m)) for _, m in sent_at)
    # Nothing lost or repeated: 2 s of the 50 Hz ATTITUDE stream, each sample once, on its grid.
    assert sorted(ms for kind, ms in stamps if kind == "ATTITUDE") == list(range(0, 2001, 20))
    assert max(stamps.values()) == 1
    # Each message left within a few steps of its sample time, never before it.
    delays = [t // 1000 - sample_ms(m) for t, m in sent_at]
    assert min(delays) == 0 and max(delays) <= 16
    # At 2 s twelve streams fell due together. A poll between steps (same time: the simulation
    # waits) sends whatever is still queued at once, and then there is nothing left.
    router.poll(2_000_000, 0.0)
    late = [m for m in wire.take() if m.get_type() != "HEARTBEAT"]
    assert len(late) >= 10
    assert {sample_ms(m) for m in late} <= {2000, 1990, None}   # None: untimed (SYS_STATUS ...)
    router.poll(2_000_000, 0.0)
    assert [m for m in wire.take() if m.get_type() != "HEARTBEAT"] == []


def test_an_answer_leaves_after_the_telemetry_sampled_before_it(setup):
    wire, vehicle, router = setup
    vehicle.armed = True
    for t in range(0, 2_001_000, 1000):
        poll_at(router, vehicle, t)                 # 2 s: twelve streams due, one sent
    wire.take()
    router.handle(wire.from_gcs(read_param()), 2_000_000, 0.0)
    sent = [m.get_type() for m in wire.take() if m.get_type() != "HEARTBEAT"]
    assert sent[-1] == "PARAM_VALUE" and len(sent) >= 10     # the queued samples went first
    poll_at(router, vehicle, 2_001_000)
    assert [m for m in wire.take() if sample_ms(m) == 2000] == []   # nothing older trails it
