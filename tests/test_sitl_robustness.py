"""End to end: the SITL survives lost datagrams, garbage on every socket and restarts.

- Lost HIL states (``simulator --drop-every 7``) are repaired by the simulator's watchdog; the
  autopilot answers a resent state from its cache, so the flight is the one without losses.
- Random bytes, truncated frames and frames with a bad CRC sent to the simulator, to the
  autopilot's ground-station port and to its HIL socket are counted and ignored; so is an intact
  HIL state that does not come from the simulator.
- A restarted autopilot is picked up by the running simulator (its greeting), and a restarted
  simulator by the running autopilot (time went back: it resets).
"""
import math
import random
import signal
import socket
from contextlib import nullcontext

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink
from sitl import ARMED, AUTO, LOITER, MISSION, STARTUP_WALL_S, Sitl, spawned, truth_rows, wall_budget

from dobc_sitl_shared.config import load_scenario
from gcs_tools.mission_files import MissionItem, item_to_message

M = mavlink
HIL_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
               | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_AHRS)
DROP_EVERY = 7
HOVER_M = 1.5


HOP_M = 0.6


def _hop_mission():
    """Take off to 0.6 m, hold 0.3 s, land: the whole flight follows from arming alone."""
    home = load_scenario("waypoint").home
    here = dict(frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT, x=home["lat_deg"], y=home["lon_deg"])
    return [MissionItem(seq=0, command=M.MAV_CMD_NAV_TAKEOFF, z=HOP_M, **here),
            MissionItem(seq=1, command=M.MAV_CMD_NAV_LOITER_TIME, param1=0.3, z=HOP_M, **here),
            MissionItem(seq=2, command=M.MAV_CMD_NAV_LAND, z=0.0, **here)]


def _hop(tmp_path, sim_args=(), during=None, **sitl_args):
    """Fly the hop mission (started before arming) to the disarm; the truth and the counters.

    ``during(sitl, gcs)``: a context manager around the flight (from the upload to the disarm).
    """
    items = _hop_mission()
    with spawned(tmp_path, scenario="waypoint", seed=5, sim_args=sim_args, **sitl_args) as (sitl, gcs):
        with during(sitl, gcs) if during is not None else nullcontext():
            gcs.link.mission_upload([item_to_message(i) for i in items])
            gcs.link.set_mode(AUTO, MISSION)
            gcs.link.arm()
            gcs.wait(lambda: len(gcs.link.reached) == len(items), "the last item reached", 30.0)
            gcs.wait_heartbeat(lambda hb: not hb.base_mode & ARMED, "a disarmed heartbeat",
                               sim_s=10.0)
        assert gcs.link.reached == [0, 1, 2]
        truth = truth_rows(gcs.messages["TRUTH"])
    return truth, sitl.sim_counters()


def test_dropped_states_are_resent_and_change_nothing(tmp_path):
    lossy, lossy_counts = _hop(tmp_path / "lossy", ("--drop-every", str(DROP_EVERY)))
    clean, clean_counts = _hop(tmp_path / "clean")
    drops = lossy_counts["steps"] // DROP_EVERY
    print(f"--drop-every {DROP_EVERY}: {lossy_counts['steps']} steps, {drops} states dropped, "
          f"{lossy_counts['resends']} resends (without drops: {clean_counts['resends']})")
    # Each lost state is resent once, no storm: besides those, only what a run without losses
    # also counts (the state offered until the autopilot answers, a late answer on a busy host).
    assert drops <= lossy_counts["resends"] <= 1.1 * drops + clean_counts["resends"] + 50
    common = sorted(set(lossy) & set(clean))
    assert len(common) > 0.95 * min(len(lossy), len(clean))
    a = np.array([lossy[k] for k in common])
    b = np.array([clean[k] for k in common])
    assert a[:, 10].max() > 0.9 * HOP_M and a[-1, 10] < 0.02   # it flew, and it landed
    assert np.array_equal(a, b), "a resent state changed the flight"


def _frame(msg) -> bytes:
    return bytes(msg.pack(M.MAVLink(None, srcSystem=200, srcComponent=1)))


def _bad_crc(frame: bytes) -> bytes:
    return frame[:-2] + bytes([frame[-2] ^ 0x5A, frame[-1]])


def _garbage(valid: bytes, rng: random.Random):
    """Ten malformed datagrams around ``valid``: random bytes, truncations, bad CRCs."""
    out = [rng.randbytes(n) for n in (1, 17, 64, 280)]
    out += [b"\xfd" + rng.randbytes(30), valid[:len(valid) // 2], valid[:-1], valid[:11]]
    out += [_bad_crc(valid), _bad_crc(valid) + valid[:9]]
    return out


@pytest.fixture
def hovering(tmp_path):
    """A SITL holding 1.5 m (AUTO.LOITER after NAV_TAKEOFF), with its client."""
    with spawned(tmp_path, scenario="waypoint") as (sitl, gcs):
        truth = gcs.messages["TRUTH"]
        gcs.takeoff(HOVER_M)
        gcs.link.arm()
        gcs.wait(lambda: truth and truth[-1].data[10] > HOVER_M - 0.1,
                 "hovering after the take-off", 15.0)
        # The mode arrives in the heartbeat, paced at 1 Hz of wall time: at 10x and more that is
        # 10 s of simulation time between two, so the report may come that long after the limit.
        gcs.wait(lambda: gcs.mode == (AUTO, LOITER), "AUTO.LOITER after the take-off", 5.0,
                 report_wall_s=wall_budget(1.0))
        gcs.wait(lambda: truth[-1].data[20] >= 4.0, "a settled hover", 5.0)
        yield sitl, gcs


def test_malformed_datagrams_change_nothing(hovering):
    sitl, gcs = hovering
    rng = random.Random(1)
    truth = gcs.messages["TRUTH"]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    try:
        # To the simulator: full-power armed actuator commands, broken.
        actuators = _frame(M.MAVLink_hil_actuator_controls_message(0, [1.0] * 16, 129, 1))
        for data in _garbage(actuators, rng):
            sock.sendto(data, ("127.0.0.1", sitl.hil_port))
        # To the autopilot's HIL socket: a state that is upside down and far in the future,
        # broken, and once intact (it is not from the simulator: it must not be flown either).
        state = _frame(M.MAVLink_hil_state_quaternion_message(
            10**10, [0.0, 1.0, 0.0, 0.0], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0))
        for data in [*_garbage(state, rng), state]:
            sock.sendto(data, sitl.autopilot_hil_address())
        # To the autopilot's ground-station port: a forced disarm, broken.
        disarm = _frame(M.MAVLink_command_long_message(
            1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0))
        for data in _garbage(disarm, rng):
            sock.sendto(data, ("127.0.0.1", sitl.autopilot_gcs_port))
        # A truncated frame must not swallow the next datagram: a single command is answered.
        sock.sendto(disarm[:20], ("127.0.0.1", sitl.autopilot_gcs_port))
        gcs.link.conn.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                            M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
        gcs.wait_message(lambda m: m.get_type() == "AUTOPILOT_VERSION",
                         "AUTOPILOT_VERSION for a command sent once", None, wall_budget(0.0))
    finally:
        sock.close()
    start = truth[-1].data[20]
    gcs.wait(lambda: truth[-1].data[20] >= start + 1.0, "one more second of flight", 2.0)
    hb = gcs.wait_heartbeat(lambda hb: True, "a heartbeat")
    assert hb.base_mode & ARMED and gcs.mode == (AUTO, LOITER)
    assert hb.system_status == M.MAV_STATE_ACTIVE
    heights = [m.data[10] for m in truth if m.data[20] >= start]
    assert max(abs(z - HOVER_M) for z in heights) < 0.15, (min(heights), max(heights))
    sitl.check_alive()
    sim_log = sitl.sim_log()
    assert sim_log.count("autopilot at") == 1, "the simulator took another peer:\n" + sim_log
    autopilot_log = sitl.autopilot.log_path.read_text()
    assert "ignored 10 HIL datagram(s) not from the simulator" in autopilot_log
    assert "time went back" not in autopilot_log
    sitl.stop()
    assert sitl.sim_counters()["malformed"] == 10


def test_restarted_autopilot_is_picked_up_by_the_simulator(hovering):
    sitl, gcs = hovering
    Sitl.stop_process(sitl.autopilot, signal.SIGKILL)
    gcs.pump(0.3)
    killed_at_s = gcs.sim_s              # the old autopilot's last stamp, all of it received
    first_stamps = []                    # the new autopilot's stamped messages, simulation s

    def stamps(msg):
        stamp_us = (msg.time_boot_ms * 1000 if hasattr(msg, "time_boot_ms")
                    else getattr(msg, "time_usec", 0))
        if stamp_us and not first_stamps:
            first_stamps.append(stamp_us * 1e-6)

    gcs.link.listeners.append(stamps)
    sitl.start_autopilot()
    hb = gcs.wait_heartbeat(lambda hb: hb.system_status == M.MAV_STATE_STANDBY,
                            "a heartbeat of the new autopilot with HIL data", wall_s=STARTUP_WALL_S)
    assert not hb.base_mode & ARMED
    # (Until its first HIL state, the new autopilot stamps its few clock-only messages 0.)
    restarts = gcs.clock_restarts
    gcs.wait(lambda: gcs.sys_status is not None and gcs.sim_s > killed_at_s + 0.5
             and gcs.sys_status.onboard_control_sensors_health & HIL_SENSORS == HIL_SENSORS,
             "SYS_STATUS with healthy HIL sensors", 5.0)
    gcs.link.listeners.remove(stamps)
    # The simulator went on from where it was: its clock was not reset, and in lockstep it
    # waited for the new autopilot (its first stamp is where the old one stopped, give or take
    # a telemetry period), however fast the simulation then ran on.
    assert gcs.sim_s > killed_at_s and gcs.clock_restarts == restarts
    assert first_stamps and killed_at_s - 0.5 < first_stamps[0] < killed_at_s + 0.5, \
        (killed_at_s, first_stamps)
    assert sitl.sim_log().count("autopilot at") == 2
    sitl.check_alive()


def test_restarted_simulator_is_picked_up_by_the_autopilot(hovering):
    sitl, gcs = hovering
    truth = gcs.messages["TRUTH"]
    Sitl.stop_process(sitl.sim, signal.SIGKILL)
    hb = gcs.wait_heartbeat(lambda hb: hb.system_status == M.MAV_STATE_CRITICAL,
                            "a CRITICAL heartbeat (armed, no HIL data)")
    assert hb.base_mode & ARMED
    sitl.start_simulator()
    hb = gcs.wait_heartbeat(lambda hb: hb.system_status == M.MAV_STATE_STANDBY,
                            "a STANDBY heartbeat (reset, HIL data again)", wall_s=STARTUP_WALL_S)
    assert not hb.base_mode & ARMED
    # The heartbeat of the reset goes out at once (a change of armed state); the telemetry
    # stamped on the new simulator's clock follows within its streams' periods.
    gcs.wait(lambda: gcs.clock_restarts, "the autopilot's stamps starting again", 1.0)
    assert gcs.clock_restarts == 1, "the autopilot's stamps started again more than once"
    assert "simulator time went back" in sitl.autopilot.log_path.read_text()
    # Fully working again: it takes off from the new simulator's ground.
    gcs.wait_ready()
    gcs.takeoff(1.0)
    gcs.link.arm()
    gcs.wait(lambda: truth[-1].data[20] >= 0.0 and truth[-1].data[10] > 0.9,
             "a climb to 1 m in the new simulation", 10.0)
    assert math.isclose(truth[-1].data[8], 0.0, abs_tol=0.2)
    sitl.check_alive()
