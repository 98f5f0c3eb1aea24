"""End to end: every failsafe of docs/reliability.md, flown through the spawned SITL.

Each test triggers one failsafe the way it happens in the field (a ground station that stops
streaming or listening, a simulator that dies, a parameter that makes an observer diverge, a
way-point beyond the fence) and checks what the vehicle did, in simulation time, and what it
told the ground station.
"""

import dataclasses
import math
import signal
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink
from sitl import (
    ARMED,
    AUTO,
    LOITER,
    MISSION,
    PREARM,
    ROOT,
    STARTUP_WALL_S,
    Client,
    Sitl,
    short_mission,
    spawned,
    wall_budget,
)

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_scenario
from gcs_tools.link import LinkError
from gcs_tools.mission_files import item_to_message

M = mavlink
OFFBOARD = 6
LAND, RTL = 6, 5           # PX4 AUTO sub modes
HOVER_M = 1.5
HEARTBEAT = wall_budget(1.0)       # a mode or armed state the 1 Hz heartbeat reports
AT_ONCE = wall_budget(0.0)         # a STATUSTEXT sent with the reply to a request
HIL_TIMEOUT_S = 1.0                # configs/autopilot.yaml hil_timeout_s, s of wall time
HIL_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
               | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_AHRS)


class Texts:
    """Every STATUSTEXT the client receives, with the simulation time it arrived at."""

    def __init__(self, gcs):
        self.gcs = gcs
        self.got = []
        self._parts = {}
        gcs.link.listeners.append(self._on)

    def _on(self, msg):
        if msg.get_type() != "STATUSTEXT":
            return
        text = msg.text
        if msg.id:                      # chunked: the chunk shorter than 50 characters ends it
            text = self._parts.pop(msg.id, "") + text
            if len(msg.text) == 50:
                self._parts[msg.id] = text
                return
        self.got.append((self.gcs.sim_s, msg.severity, text))

    def find(self, part):
        return next((entry for entry in self.got if part in entry[2]), None)

    def wait(self, part, sim_s, wall_s=None):
        """The first STATUSTEXT containing ``part``: within ``sim_s`` of simulation time, or, with
        ``sim_s`` None, ``wall_s`` of wall time (limits as :meth:`sitl.Client.wait`)."""
        return self.gcs.wait(lambda: self.find(part), f"STATUSTEXT '{part}'", sim_s, wall_s)


def _hover(gcs, alt_m=HOVER_M):
    truth = gcs.messages["TRUTH"]
    gcs.takeoff(alt_m)
    gcs.link.arm()
    gcs.wait(lambda: truth and truth[-1].data[10] > alt_m - 0.1, "hovering after the take-off",
             15.0)
    gcs.wait(lambda: gcs.mode == (AUTO, LOITER), "AUTO.LOITER after the take-off", 5.0,
             report_wall_s=HEARTBEAT)
    return truth


def _send_position(gcs, north, east, alt_m):
    gcs.link.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, M.MAV_FRAME_LOCAL_NED, 3576, north, east, -alt_m,
        0, 0, 0, 0, 0, 0, 0.0, 0.0)


def _stream(gcs, north, east, alt_m, until, what, sim_s, wall_s=None):
    """Send a position setpoint every 20 ms of wall time until ``until()`` (limits as
    :meth:`sitl.Client.wait`)."""
    def condition():
        _send_position(gcs, north, east, alt_m)
        gcs.pump(0.02)
        return until()
    return gcs.wait(condition, what, sim_s, wall_s)


# -- offboard setpoint stream lost ----------------------------------------------------------------
def test_offboard_stream_lost_holds_then_lands(tmp_path):
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        texts = Texts(gcs)
        gcs.link.param_set("COM_FAIL_ACT_T", 2.0)
        assert gcs.link.param_get("COM_OBL_RC_ACT") == 4          # land, the default
        with pytest.raises(LinkError, match="RC input"):
            gcs.link.param_set("COM_OBL_RC_ACT", 1)                # altitude mode: no sticks
        assert gcs.link.param_get("COM_OBL_RC_ACT") == 4
        truth = _hover(gcs)
        _stream(gcs, 0.0, 0.0, HOVER_M, lambda: True, "a first setpoint", 1.0)
        gcs.pump(0.05)
        _send_position(gcs, 0.5, 0.0, HOVER_M)
        gcs.link.set_mode(OFFBOARD)
        start = gcs.sim_s
        _stream(gcs, 0.5, 0.0, HOVER_M, lambda: gcs.sim_s > start + 3.0, "3 s in offboard", 10.0)
        assert gcs.mode == (OFFBOARD, 0)
        assert abs(truth[-1].data[9] - 0.5) < 0.1       # TRUTH (ENU) north: it flew to the setpoint
        # The stream stops: hold (at the setpoint in force) after COM_OF_LOSS_T of wall time
        # (however much simulation time that is on this machine)...
        t_lost, _, text = texts.wait("Offboard setpoints lost", None,
                                     wall_budget(gcs.link.param_get("COM_OF_LOSS_T")))
        assert text == "Offboard setpoints lost: holding, land in 2 s"
        # ...then land COM_FAIL_ACT_T (simulation time) later, at CRITICAL severity.
        t_act, severity, _ = texts.wait("Failsafe: offboard setpoints lost: land", 5.0)
        assert severity == M.MAV_SEVERITY_CRITICAL
        assert 1.9 < t_act - t_lost < 2.2, (t_lost, t_act)
        # The heartbeats reported the hold and then the landing, in that order, however little
        # wall time the 2 s hold took (40 ms at 50x real time): a change is sent at once.
        gcs.wait_mode((AUTO, LAND), "AUTO.LAND on the failsafe", t_lost)
        modes = [mode for _, mode in gcs.modes]
        last_offboard = len(modes) - 1 - modes[::-1].index((OFFBOARD, 0))
        assert modes[last_offboard:last_offboard + 3] == [(OFFBOARD, 0), (AUTO, LOITER),
                                                          (AUTO, LAND)], gcs.modes
        held = [m.data for m in truth if t_lost + 0.2 <= m.time_usec * 1e-6 <= t_act]
        gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat after the "
                           "landing", sim_s=30.0)
        assert texts.find("Landed: disarmed")
        assert truth[-1].data[10] < 0.05
        assert held and all(abs(d[9] - 0.5) < 0.15 and abs(d[10] - HOVER_M) < 0.15 for d in held)



# -- ground-station link lost during a mission ----------------------------------------------------
def test_mission_goes_on_when_the_ground_station_goes_silent(tmp_path):
    """The ground station stops reading and sending after the first item: the mission flies to
    its end (PX4's NAV_DLL_ACT 0, its default: no data-link-loss action). A second observer on
    the API link, which never sends, sees every item reached; a reconnected ground station finds
    the vehicle landed, disarmed and the mission still on board."""
    items = short_mission(load_scenario("waypoint"))
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        observer = Client(sitl, port=sitl.api_port)      # listens only: never sends
        try:
            observer.wait_heartbeat(lambda hb: True, "a heartbeat on the API link")
            gcs.link.mission_upload([item_to_message(i) for i in items])
            gcs.link.set_mode(AUTO, MISSION)
            gcs.link.arm()
            gcs.wait(lambda: gcs.link.reached, "the first item reached", 20.0)
            assert gcs.link.reached == [0]           # the rest is flown without it
            gcs.close()                              # silent from now on: no reads, no sends
            observer.wait(lambda: len(observer.link.reached) == len(items),
                          "every item reached, seen by the observer", 120.0)
            observer.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat",
                                    sim_s=30.0)
            assert observer.link.reached == [0, 1, 2, 3]
            assert any("Landed: disarmed" in t for t in observer.link.texts)
            sitl.check_alive()
            back = Client(sitl)                       # the ground station reconnects
            try:
                back.wait_ready()
                assert not back.armed
                downloaded = back.link.mission_download()
                assert [m.command for m in downloaded] == [i.command for i in items]
            finally:
                back.close()
        finally:
            observer.close()


# -- HIL data lost mid-flight ---------------------------------------------------------------------
def test_simulator_killed_mid_flight_is_reported_and_survived(tmp_path):
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        texts = Texts(gcs)
        _hover(gcs)
        statuses = []
        gcs.link.listeners.append(lambda m: m.get_type() == "SYS_STATUS" and statuses.append(m))
        Sitl.stop_process(sitl.sim, signal.SIGKILL)
        _, severity, text = texts.wait("HIL data lost", None, wall_budget(HIL_TIMEOUT_S))
        assert severity == M.MAV_SEVERITY_CRITICAL
        assert text == "HIL data lost: no state from the simulator for 1 s; armed, flying blind"
        n = len(statuses)
        # SYS_STATUS goes on at 1 Hz of wall time with the HIL "sensors" unhealthy...
        gcs.wait(lambda: len(statuses) >= n + 2, "two more SYS_STATUS without a simulator", None,
                 wall_budget(1.0, 2))
        assert all(not s.onboard_control_sensors_health & HIL_SENSORS for s in statuses[n:])
        hb = gcs.wait_heartbeat(lambda hb: True, "a heartbeat without a simulator")
        assert hb.system_status == M.MAV_STATE_CRITICAL and hb.base_mode & ARMED
        # ...and the ground station is served: parameters, disarming, a refused arming with why.
        assert gcs.link.param_get("COM_NAN_HOLD") == 10
        gcs.link.disarm(force=True)
        # The refusal names its reason, which the autopilot sends right after the ACK.
        with pytest.raises(LinkError, match=r"DENIED \(Arming denied: no HIL data from the "
                                            r"simulator\)"):
            gcs.link.arm()
        texts.wait("Arming denied: no HIL data from the simulator", None, AT_ONCE)
        n = len(statuses)
        gcs.wait(lambda: len(statuses) > n, "a SYS_STATUS disarmed", None, wall_budget(1.0))
        assert not statuses[-1].onboard_control_sensors_health & PREARM
        # A simulator comes back: said so, and the vehicle is ready to fly again.
        sitl.start_simulator()
        texts.wait("HIL data back after", None, STARTUP_WALL_S)
        gcs.wait_ready()
        gcs.takeoff(1.0)
        gcs.link.arm()
        truth = gcs.messages["TRUTH"]
        gcs.wait(lambda: truth[-1].data[20] >= 0.0 and truth[-1].data[10] > 0.9,
                 "a climb to 1 m in the new simulation", 10.0)
        sitl.check_alive()


# -- numerical faults -----------------------------------------------------------------------------
@pytest.mark.parametrize("kind, what", [(1, "measured state"), (2, "observer estimate"),
                                        (3, "rotor command")])
def test_a_nan_never_reaches_the_rotors(tmp_path, kind, what):
    """A NaN injected through the parameter protocol (SYS_FAIL_NAN): the last good command is
    held for COM_NAN_HOLD steps, then the rotors stop and the vehicle disarms, at CRITICAL; the
    simulator never sees a NaN, and the autopilot goes on serving and flies again."""
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        texts = Texts(gcs)
        gcs.link.param_set("COM_NAN_HOLD", 20)
        truth = _hover(gcs)
        gcs.link.param_set("SYS_FAIL_NAN", kind)
        _, severity, text = texts.wait("Numerical fault", 2.0)
        assert severity == M.MAV_SEVERITY_WARNING
        assert text == f"Numerical fault: non-finite {what}: holding the last command"
        _, severity, text = texts.wait("rotors to minimum", 2.0)
        assert severity == M.MAV_SEVERITY_CRITICAL
        assert text == (f"Numerical fault: non-finite {what} for 21 steps: rotors to minimum, "
                        "disarmed")
        hb = gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat")
        assert hb.system_status == M.MAV_STATE_STANDBY
        assert all(math.isfinite(v) for m in truth for v in m.data)   # what the simulator flew
        # Still serving: parameters read and set, and it flies again once the fault is gone.
        assert gcs.link.param_get("COM_NAN_HOLD") == 20
        gcs.link.param_set("SYS_FAIL_NAN", 0)
        gcs.wait(lambda: truth[-1].data[10] < 0.05 and gcs.landed_state
                 == M.MAV_LANDED_STATE_ON_GROUND, "on the ground after the fall", 10.0)
        gcs.takeoff(1.0)
        gcs.link.arm()
        gcs.wait(lambda: truth[-1].data[10] > 0.9, "a climb to 1 m after the fault", 10.0)
        sitl.check_alive()


# -- geofence -------------------------------------------------------------------------------------
def _away(items, seq, north_m):
    """``items`` with item ``seq`` moved ``north_m`` north of home."""
    scenario = load_scenario("waypoint")
    home = (scenario.home["lat_deg"], scenario.home["lon_deg"], scenario.home["alt_m"])
    lat, lon, _ = frames.ned_to_geodetic(north_m, 0.0, 0.0, *home)
    return [dataclasses.replace(i, x=lat, y=lon) if i.seq == seq else i for i in items]


def test_geofence_refuses_a_mission_item_and_a_setpoint_outside(tmp_path):
    items = short_mission(load_scenario("waypoint"))
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        texts = Texts(gcs)
        gcs.link.param_set("GF_MAX_HOR_DIST", 3.0)
        gcs.link.param_set("GF_MAX_VER_DIST", 4.0)
        gcs.link.mission_upload([item_to_message(i) for i in items])        # inside: accepted
        # Item 2 at 5 m from home: MAV_MISSION_DENIED, the item named, the old mission kept.
        with pytest.raises(LinkError, match="MAV_MISSION_DENIED"):
            gcs.link.mission_upload([item_to_message(i) for i in _away(items, 2, 5.0)])
        _, severity, text = texts.wait("Mission refused", None, AT_ONCE)
        assert text == ("Mission refused: item 2 outside the geofence: 5.0 m from home "
                        "(GF_MAX_HOR_DIST 3 m)")
        kept = gcs.link.mission_download()
        assert [(m.seq, m.x, m.y, m.z) for m in kept] == [
            (m.seq, m.x, m.y, m.z) for m in map(item_to_message, items)]
        # Too high a take-off is refused the same way.
        with pytest.raises(LinkError, match="DENIED"):
            gcs.takeoff(4.5)
        texts.wait("takeoff altitude outside the geofence: 4.5 m above home "
                   "(GF_MAX_VER_DIST 4 m)", None, AT_ONCE)
        # Offboard: a setpoint outside is ignored, with a STATUSTEXT at most once a second of
        # wall time: streamed for 4 s of simulation time and 3 s of wall time, whichever is longer
        # on this machine.
        truth = _hover(gcs)
        _stream(gcs, 0.5, 0.0, HOVER_M, lambda: True, "a first setpoint", 1.0)
        gcs.link.set_mode(OFFBOARD)
        start, n_texts, sent = gcs.sim_s, len(texts.got), [0]
        wall = time.monotonic()

        def both():
            _send_position(gcs, 5.0, 0.0, HOVER_M)     # outside: ignored
            sent[0] += 1
            return gcs.sim_s > start + 4.0 and time.monotonic() - wall >= 3.0
        _stream(gcs, 0.5, 0.0, HOVER_M, both, "4 s of offboard with setpoints outside", None,
                wall_budget(3.0) + gcs.wall_guard(4.0))
        wall = time.monotonic() - wall
        refusals = [t for _, _, t in texts.got[n_texts:] if "outside the geofence" in t]
        assert refusals and set(refusals) == {
            "Setpoint refused: outside the geofence (GF_MAX_HOR_DIST 3 m)"}
        assert len(refusals) <= wall + 1 and sent[0] > 5 * len(refusals), (len(refusals), wall)
        assert gcs.mode == (OFFBOARD, 0)
        north = [m.data[9] for m in truth if m.time_usec * 1e-6 > start + 2.0]
        assert max(abs(n - 0.5) for n in north) < 0.15


def test_geofence_breach_by_a_disturbance_lands(tmp_path):
    """No observer and three times the scenario's disturbance: the roll torque from 15 s
    pushes the hovering vehicle about a metre off; the 0.8 m fence catches it (GF_ACTION 5)."""
    with spawned(tmp_path, scenario="waypoint", observer="none",
                 sim_args=("--disturbance-scale", "3")) as (sitl, gcs):
        texts = Texts(gcs)
        gcs.link.param_set("GF_MAX_HOR_DIST", 0.8)
        gcs.link.param_set("GF_ACTION", 5)
        truth = _hover(gcs)
        t_breach, severity, text = texts.wait("Failsafe: geofence breached", 30.0)
        assert severity == M.MAV_SEVERITY_CRITICAL
        assert text.endswith("m from home (GF_MAX_HOR_DIST 0.8 m): land"), text
        scenario_t = [m.data[20] for m in truth if m.time_usec * 1e-6 <= t_breach]
        assert scenario_t[-1] > 15.0                 # not before the disturbance starts
        gcs.wait_mode((AUTO, LAND), "AUTO.LAND", t_breach - 0.5)
        gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat", sim_s=30.0)
        assert texts.find("Landed: disarmed")
        assert sum(1 for _, _, t in texts.got if "geofence breached" in t) == 1


def test_offboard_stream_lost_under_the_lockstep(tmp_path):
    """With COM_OF_LOCKSTEP 1 the simulation waits for the stream, so a silent stream cannot be
    judged on the wall clock step by step: the held state waits lockstep_timeout_s (2 s here),
    the lockstep breaks, and the stream, silent that long, is lost at once: hold, then land."""
    config = tmp_path / "autopilot.yaml"
    config.write_text((ROOT / "configs" / "autopilot.yaml").read_text().replace(
        "lockstep_timeout_s: 10.0", "lockstep_timeout_s: 2.0"))
    sitl = Sitl(tmp_path, scenario="waypoint")
    sitl.start_simulator()
    sitl.start_autopilot("--config", str(config))
    gcs = Client(sitl)
    try:
        gcs.wait_ready()
        texts = Texts(gcs)
        gcs.link.param_set("COM_FAIL_ACT_T", 2.0)
        truth = _hover(gcs)
        stamps = []

        def stamped():                   # 0.2 s ahead of the newest simulation time we saw
            stamps.append(int((gcs.sim_s + 0.2) * 1000))
            gcs.link.conn.mav.set_position_target_local_ned_send(
                stamps[-1], 1, 1, M.MAV_FRAME_LOCAL_NED, 3576, 0.0, 0.0, -HOVER_M,
                0, 0, 0, 0, 0, 0, 0.0, 0.0)
            gcs.pump(0.02)
        _send_position(gcs, 0.0, 0.0, HOVER_M)        # in force at once (stamp 0: now)
        gcs.pump(0.05)
        stamped()
        gcs.link.set_mode(OFFBOARD)
        gcs.link.param_set("COM_OF_LOCKSTEP", 1)
        start = gcs.sim_s
        gcs.wait(lambda: stamped() or gcs.sim_s > start + 2.0, "2 s of lockstep offboard", 10.0)
        last_stamp_s = stamps[-1] / 1000.0
        # Silence: the simulation stops at the last stamp and waits 2 s of wall time.
        wall = time.monotonic()
        t_break, severity, text = texts.wait("Offboard lockstep broken", None, wall_budget(2.0))
        assert severity == M.MAV_SEVERITY_CRITICAL and time.monotonic() - wall > 1.5
        assert t_break <= last_stamp_s + 0.05, (t_break, last_stamp_s)
        t_lost, _, text = texts.wait("Offboard setpoints lost", 2.0)
        assert text == "Offboard setpoints lost: holding, land in 2 s"
        assert t_lost - t_break < 0.1                    # at once: silent for 2 s already
        t_act, severity, _ = texts.wait("Failsafe: offboard setpoints lost: land", 5.0)
        assert severity == M.MAV_SEVERITY_CRITICAL and 1.9 < t_act - t_lost < 2.2
        gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat", sim_s=30.0)
        assert truth[-1].data[10] < 0.05 and gcs.link.param_get("COM_OF_LOCKSTEP") == 0
        sitl.check_alive()
    finally:
        gcs.close()
        sitl.stop()


# -- a failsafe landing during a scripted flight --------------------------------------------------
def test_a_failsafe_that_lands_a_scripted_flight_ends_it_with_the_reason(tmp_path):
    """`gcs fly`'s attitude scenario (scenario 1a: the climb, then attitude set points, which
    hold no position) with a 0.8 m geofence: the attitude references carry the vehicle out of
    it, the fence lands it (GF_ACTION 5) and it disarms, which ends the offboard lockstep with
    the flight. The ground station stops its stream there and reports the flight not completed
    with the autopilot's reason; before, it streamed on, waited for the lockstep to hold the
    simulation at the stream's end, and raised "the autopilot ran past t = ..." (seen in a
    campaign: an EKF divergence failsafe, the flight counted as failed, not as flown)."""
    from gcs_tools.run_flight import fly_once
    metrics = fly_once("attitude", "cdobc", 0, "max", str(tmp_path / "f.mcap"), quiet=True,
                       params={"GF_MAX_HOR_DIST": 0.8, "GF_ACTION": 5})
    assert metrics["completed"] is False
    assert metrics["reason"].startswith("the vehicle disarmed during the scripted flight "
                                        "(Failsafe: geofence breached"), metrics["reason"]
    assert metrics["reason"].endswith("(GF_MAX_HOR_DIST 0.8 m): land)"), metrics["reason"]
    # Scored as what it was, up to the landing: well short of the scenario's 80 s.
    assert 5.0 < metrics["sim_time_s"] < 60.0, metrics["sim_time_s"]
    assert metrics["rms_attitude_error_deg"]["roll"] is not None


def test_a_failsafe_in_a_streams_last_seconds_is_the_flights_result_not_a_broken_link(tmp_path):
    """The tiny hop flown by backstepping alone drifts out of a 0.5 m fence about 0.4 s before
    its attitude stream ends (under the roll step), when every setpoint has gone out: the fence
    lands it (GF_ACTION 5), out of OFFBOARD the lockstep no longer holds the simulation at the
    stream's end, and the clock runs past it while the vehicle descends. Before, the ground
    station raised "the autopilot ran past t = ...: the offboard lockstep did not hold it" (seen
    in a campaign: an EKF divergence failsafe 25 ms before a spiral's end, the flight counted as
    failed, an error, instead of flown), or, reading the clock on its way past the end, landed it
    and called it completed. Now the failsafe's landing is the flight's end, with its reason."""
    from gcs_tools.run_flight import fly_once
    metrics = fly_once(str(Path(__file__).parent / "scenarios" / "tiny.yaml"), "none", 0, "max",
                       str(tmp_path / "f.mcap"), quiet=True,
                       params={"GF_MAX_HOR_DIST": 0.5, "GF_ACTION": 5})
    assert metrics["completed"] is False
    assert metrics["reason"] == ("the vehicle disarmed during the scripted flight (Failsafe: "
                                 "geofence breached, 0.5 m from home (GF_MAX_HOR_DIST 0.5 m): "
                                 "land)"), metrics["reason"]
    # The breach 3.1 s after arming, 0.4 s before the stream's end; disarmed 1.8 s later.
    assert 4.0 < metrics["sim_time_s"] < 6.0, metrics["sim_time_s"]


def test_a_failsafe_that_only_warns_leaves_the_scripted_flight_to_finish(tmp_path):
    """The same breach with GF_ACTION 1 (warning): the autopilot says so and flies on in
    OFFBOARD, so the flight is the scripted one and completes (the ground station does not wait
    for a failsafe landing that is not coming)."""
    from gcs_tools.run_flight import fly_once
    metrics = fly_once(str(Path(__file__).parent / "scenarios" / "tiny.yaml"), "none", 0, "max",
                       str(tmp_path / "f.mcap"), quiet=True,
                       params={"GF_MAX_HOR_DIST": 0.5, "GF_ACTION": 1})
    assert metrics["completed"] is True, metrics["reason"]
    assert metrics["sim_time_s"] < 8.0, metrics["sim_time_s"]
    from gcs_tools.logreader import read_log
    texts = "".join(read_log(str(tmp_path / "f.mcap")).tables_for("gcs")["STATUSTEXT"]["text"])
    assert "Failsafe: geofence breached, 0.5 m from home (GF_MAX_HOR_DIST 0.5 m): warn" in texts
