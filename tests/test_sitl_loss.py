"""End to end through the loss relay (``gcs_tools/loss_relay.py``): lossy links still work.

- 20 % loss in both directions between the ``gcs`` program and the autopilot (a SITL at 4x real
  time): parameter download, mission upload, mission download and a flown mission (``gcs fly``)
  complete, with the client's retries (``gcs_tools/link.py``: the mission guide's 1.5 s
  protocol timeout; items, parameters and commands 1 s). With the guide's 5 retries one request
  fails for good with p = 0.36^6 = 0.2 % and the test's 30-odd requests about one run in 15;
  it runs with ``--retries 15`` as a user on such a link would (p = 0.36^16 = 8e-8 a request).
- 5 % loss in both directions on the HIL link (relay between the autopilot and the simulator):
  the simulator's watchdog resends every lost state (the autopilot answers a repeat from its
  cache), so a way-point mission completes and its truth equals the flight without losses to the
  last digit.
"""
import json
import math
import socket
import subprocess
import sys
from dataclasses import replace

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from relay import Relay
from sitl import ROOT, Sitl, pick_instance, short_mission
from test_sitl_robustness import HOP_M, _hop

from dobc_sitl_shared.config import load_scenario
from gcs_tools.mission_files import Mission, item_from_message, item_to_message, read_mission, write_mission

GCS_LOSS = 0.2
RETRIES = 15
HIL_LOSS = 0.05


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wire(msg):
    """``msg`` packed and parsed back, as it arrives."""
    return mavlink.MAVLink(None).parse_char(bytes(msg.pack(mavlink.MAVLink(None))))


def _gcs(*args, timeout=240):
    """``gcs ARGS``; its output (fails the test with it on a non-zero exit)."""
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"gcs {' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def test_gcs_works_through_20_percent_loss(tmp_path):
    scenario = load_scenario("short")
    # At 4x real time: the test is about the protocols, and at --speed max the telemetry a
    # loaded machine's Python relay and client must move delays the answers by seconds.
    sitl = Sitl(tmp_path, scenario="short", seed=2, speed="4")
    port = _free_port()
    relay = Relay(tmp_path, "gcs", sitl.gcs_port, port, loss=GCS_LOSS, seed=11)
    url = ["--connect", f"udpin:127.0.0.1:{port}", "--timeout", "30", "--retries", str(RETRIES)]
    try:
        sitl.start()
        listed = _gcs("params", "list", *url)
        # (params_list returns only once it holds every index of PARAM_VALUE.param_count.)
        names = [line.split()[0] for line in listed.splitlines()]
        assert len(names) >= 50 and "MAV_0_RATE" in names, listed

        plan = tmp_path / "short.plan"
        mission = Mission(items=short_mission(scenario))
        write_mission(mission, plan)
        assert "uploaded 4 items" in _gcs("mission", "upload", str(plan), *url)
        back = tmp_path / "back.plan"
        assert "saved 4 items" in _gcs("mission", "download", str(back), *url)
        # What went on the wire (float32 params, degE7), and a .plan keeps no ``current``.
        sent = [replace(item_from_message(_wire(item_to_message(i))), current=0)
                for i in mission.items]
        assert read_mission(back).items == sent

        flown = _gcs("fly", "short", "--json", "--quiet", *url)
        metrics = json.loads(flown.strip().splitlines()[-1])
        assert metrics["completed"], flown
        sitl.check_alive()
    finally:
        sitl.stop()
        counts = relay.stop()
    _check_loss(counts, GCS_LOSS, "gcs link")


def _check_loss(counts, p, link):
    """The relay dropped its share of each direction (within four binomial sigmas)."""
    for direction, (passed, dropped) in counts.items():
        n = passed + dropped
        share = dropped / n
        print(f"{link} {direction}: {passed} passed, {dropped} dropped ({share:.1%})")
        assert abs(share - p) < 4.0 * math.sqrt(p * (1.0 - p) / n), (direction, passed, dropped)


def test_hil_link_survives_5_percent_loss(tmp_path):
    instance = pick_instance()
    relay = Relay(tmp_path, "hil", 0, 4560 + instance, loss=HIL_LOSS, seed=5)
    try:
        lossy, lossy_counts = _hop(tmp_path / "lossy", instance=instance,
                                   autopilot_args=("--sim-port", str(relay.port)))
    finally:
        counts = relay.stop()
    clean, clean_counts = _hop(tmp_path / "clean")
    _check_loss(counts, HIL_LOSS, "HIL link")
    lost_states = counts["out"][1] + counts["back"][1]
    print(f"{lossy_counts['steps']} steps, {lost_states} datagrams lost, {lossy_counts['resends']} "
          f"resends (without loss {clean_counts['resends']})")
    # Every lost state or answer costs one resend (a lost greeting or truth row none).
    assert lossy_counts["resends"] >= 0.5 * lost_states
    # The truth rows travel the HIL link too (the autopilot relays them): 5 % are lost. Each
    # run's rows end when its ground station has seen the disarmed heartbeat and stops reading,
    # a tail of a few rows that depends on the machine's timing (0.04 to 0.16 s of simulation
    # after 3 s on a quiet machine), so the share lost is counted where both runs have rows:
    # up to the lossy run's last row, which is on the ground (so no part of the flight is left out).
    last = max(lossy)
    assert lossy[last][10] < 0.02 and max(lossy[k][10] for k in lossy) > 0.9 * HOP_M
    within = [k for k in clean if k <= last]
    common = sorted(set(lossy) & set(clean))
    assert set(lossy) <= set(clean) and len(common) > 0.9 * len(within)
    a = np.array([lossy[k] for k in common])
    b = np.array([clean[k] for k in common])
    assert np.array_equal(a, b), "a lost datagram changed the flight"
