"""SITLs side by side on one host (issue 11): no shared ports, no crossed wires, no load effects.

- A port in use is a one-line error naming the port and ``--instance``, for all three programs
  (no socket of ours sets SO_REUSEADDR, so a second program cannot bind it "fine").
- Six ``gcs fly --spawn`` started together from separate processes, one per observer: each
  completes and flies its own observer (its metrics are those of the same flight flown alone,
  to the last digit, and they differ from observer to observer), and reports the observer the
  autopilot says it flies.
- A ground station that spawned a SITL refuses an autopilot that does not report its token.
- A scripted flight whose ground station is stopped (SIGSTOP) five times, for 0.3 to 1.5 s, is
  the documented flight to the last digit (the offboard lockstep holds the simulation).
"""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import yaml
from sitl import ROOT, Sitl, free_instance

from dobc_sitl_shared.config import configs_dir
from dobc_sitl_shared.observers import OBSERVERS
from gcs_tools.fly import fly_scenario
from gcs_tools.link import GcsLink, LinkError, connect_url

RESULTS = ROOT / "docs" / "results" / "metrics.json"
PAUSED_SPEED = 20          # x real time, at most, for the paused ground station's flight
# What differs from run to run and is not a property of the flight (absolute times among them:
# the arming instant depends on when the ground station connected).
NOT_THE_FLIGHT = {"wall_time_s", "flight_wall_time_s", "log", "sim_time_s", "window_s"}


def _run(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def test_a_port_in_use_is_a_one_line_error_for_every_program():
    n = free_instance(start=450)
    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        holder.bind(("127.0.0.1", 4560 + n))
        sim = _run("simulator.cli", "--instance", str(n), "--quiet")
        assert sim.returncode == 2
        assert sim.stderr.strip().count("\n") == 0, sim.stderr
        assert f"UDP port {4560 + n}" in sim.stderr and "--instance" in sim.stderr
        holder.close()
        holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        holder.bind(("127.0.0.1", 18570 + n))        # the autopilot's QGroundControl link
        ap = _run("autopilot.cli", "--instance", str(n), "--quiet")
        assert ap.returncode == 2
        assert ap.stderr.strip().count("\n") == 0, ap.stderr
        assert f"UDP port {18570 + n}" in ap.stderr and "--instance" in ap.stderr
        holder.close()
        holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        holder.bind(("127.0.0.1", 14550 + n))        # where a ground station listens
        gcs = _run("gcs_tools.cli", "params", "list", "--instance", str(n), "--timeout", "1")
        assert gcs.returncode == 1
        assert gcs.stderr.strip().count("\n") == 0, gcs.stderr
        assert f"UDP port {14550 + n}" in gcs.stderr and "--instance" in gcs.stderr
    finally:
        holder.close()


def test_even_a_reusing_socket_cannot_share_our_ports():
    """What a pymavlink ``udpin:`` (MAVProxy) does: SO_REUSEADDR on its socket. It binds only if
    ours did too; ours never do, so the second bind fails instead of sharing datagrams."""
    from dobc_sitl_shared import udp
    ours = udp.bind(0, "test")
    try:
        intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        intruder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        with pytest.raises(OSError):
            intruder.bind(ours.getsockname())
        intruder.close()
        with pytest.raises(udp.PortInUse, match="already in use"):
            udp.bind(ours.getsockname()[1], "test")
    finally:
        ours.close()


@pytest.fixture(scope="module")
def short_attitude(tmp_path_factory):
    """An attitude scenario of 6 s: a climb, a roll doublet, a 1e-4 N m roll step at 3 s."""
    spec = yaml.safe_load((configs_dir() / "scenarios" / "attitude.yaml").read_text())
    spec.update(name="attitude6", duration_s=6.0,
                disturbance={"roll": [{"type": "step", "value": 1.0e-4, "start": 3.0}]})
    spec["reference"].update(climb_s=2.5, roll=[{"type": "step", "value": 0.1, "start": 4.0,
                                                 "end": 4.5}], pitch=[], yaw=[])
    path = tmp_path_factory.mktemp("scenarios") / "attitude6.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def _fly_cmd(scenario, observer):
    return [sys.executable, "-m", "gcs_tools.cli", "fly", str(scenario), "--spawn", "--observer",
            observer, "--json", "--quiet"]


def _metrics(stdout: str) -> dict:
    return json.loads(stdout.strip().splitlines()[-1])


def _flight(metrics: dict) -> dict:
    return {k: v for k, v in metrics.items() if k not in NOT_THE_FLIGHT}


def test_six_concurrent_spawns_each_fly_their_own_observer(short_attitude):
    alone = {}
    for observer in OBSERVERS:
        run = subprocess.run(_fly_cmd(short_attitude, observer), capture_output=True, text=True,
                             timeout=180, cwd=ROOT)
        assert run.returncode == 0, run.stderr[-2000:]
        alone[observer] = _metrics(run.stdout)
    # The property compared differs between observers (not only the label).
    rolls = {o: m["rms_attitude_error_deg"]["roll"] for o, m in alone.items()}
    assert len(set(rolls.values())) == len(OBSERVERS), rolls
    assert rolls["none"] > 3 * rolls["cdobc"]          # backstepping alone keeps the offset
    # All six at once, from separate processes started at the same instant.
    procs = {o: subprocess.Popen(_fly_cmd(short_attitude, o), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, cwd=ROOT) for o in OBSERVERS}
    together = {}
    for observer, proc in procs.items():
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, f"{observer}: {err[-2000:]}"
        together[observer] = _metrics(out)
    for observer in OBSERVERS:
        assert together[observer]["observer"] == observer      # as the autopilot reported it
        assert together[observer]["completed"] is True
        assert _flight(together[observer]) == _flight(alone[observer]), observer


def test_a_ground_station_refuses_an_autopilot_that_is_not_the_one_it_spawned(tmp_path):
    sitl = Sitl(tmp_path, scenario="waypoint").start()
    try:
        link = GcsLink(connect_url(None, sitl.instance))
        try:
            from dobc_sitl_shared.config import load_scenario
            with pytest.raises(LinkError, match=f"reports uid {sitl.instance}, not 12345"):
                fly_scenario(link, load_scenario("waypoint"), quiet=True, expect_uid=12345)
            assert not link.armed
        finally:
            link.close()
    finally:
        sitl.stop()


def _documented(scenario: str, observer: str) -> dict:
    for metrics in json.loads(RESULTS.read_text()):
        if metrics["scenario"] == scenario and metrics["observer"] == observer:
            return metrics
    raise AssertionError(f"{scenario}/{observer} is not in {RESULTS}")


# UDEBC's spiral: the flight whose numbers a ground station's timing once moved (0.3496 or 0.5308
# deg, docs/design.md). CDOBC's way-point flight is held to its documented metrics by
# test_sitl_aerodynamics; one observer here keeps the suite under its 15 minutes (each is 23 s).
@pytest.mark.parametrize("observer", ["udebc"])
def test_a_paused_ground_station_flies_the_documented_trajectory(observer):
    # At most 20x real time: the pauses below are in wall time, and the 140 s flight must last
    # long enough for them to fall inside it (at 49x it would be over in 3 s, before the second).
    # Lockstep makes the speed no part of the flight.
    proc = subprocess.Popen(_fly_cmd("trajectory", observer) + ["--speed", str(PAUSED_SPEED)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        time.sleep(3.0)            # spawned, armed and streaming by now
        for pause_s in (0.3, 1.5, 0.3, 1.5, 0.3):
            os.kill(proc.pid, signal.SIGSTOP)    # as a busy machine deschedules a process
            time.sleep(pause_s)
            os.kill(proc.pid, signal.SIGCONT)
            time.sleep(1.5)
        out, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    flown = _metrics(out)
    assert flown["flight_wall_time_s"] > 6.0, "the pauses fell outside the flight"
    documented = _documented("trajectory", observer)
    skip = NOT_THE_FLIGHT
    assert {k: v for k, v in flown.items() if k not in skip} == \
        {k: v for k, v in documented.items() if k not in skip}
