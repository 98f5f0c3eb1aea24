"""Shared helpers of the end-to-end SITL tests: real processes, real UDP, real MAVLink.

:class:`Sitl` spawns ``python -m simulator.cli`` and ``python -m autopilot.cli`` on an instance
number whose ports are free (so tests never collide with each other or with a SITL someone else
runs), keeps each process's output in a file for failure messages, and can stop, kill and
restart either process. :class:`Client` is a ground station on the autopilot's QGroundControl
link (:class:`gcs_tools.link.GcsLink` underneath, so commands, parameters and missions use the
product's own client code) that records chosen messages and waits for conditions.

Every wait names its clock (``docs/design.md``, "Tests"):

- What the vehicle does in **simulation time** (a climb, a mission item, a failsafe's delay in
  simulation seconds) is waited for with a limit in simulation time, ``sim_s``: the SITL runs 0.1
  to 100 times real time depending on the machine, so a limit in wall seconds would mean a
  different flight on every machine. Its wall-clock guard only catches a SITL that stopped or
  crawls, and is derived from the speed measured in this run (:attr:`Client.speed`), never a
  constant: the simulation must not stall for :data:`STALL_WALL_S`, and the whole wait may take
  :data:`SLOWDOWN_ALLOWED` times the wall time this run's speed predicts.
- What is paced in **wall time** (COM_OF_LOSS_T, the 1 Hz heartbeat, link-loss detection,
  STATUSTEXT rate limits, a ground station's retries) is waited for in wall time, ``sim_s`` None,
  with a limit from that period: :func:`wall_budget`.

Tests use :func:`spawned` in a ``with`` block (or a fixture around it): whatever it started is
stopped in its ``finally``, whatever the test did.
"""
from __future__ import annotations

import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.protocol import rate_param
from dobc_sitl_shared.px4_modes import split_custom_mode
from gcs_tools.link import GcsLink, LinkError
from gcs_tools.mission_files import MissionItem

__all__ = ["Sitl", "Client", "spawned", "pick_instance", "free_instance", "truth_rows", "short_mission", "log_tail",
           "wall_budget", "STARTUP_WALL_S", "LinkError", "ROOT", "ARMED", "PREARM", "AUTO", "LOITER", "MISSION"]

ROOT = Path(__file__).resolve().parents[1]
ARMED = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK
AUTO, LOITER, MISSION = 4, 3, 4          # PX4 main mode AUTO and two of its sub modes
# Wall-clock guards of the waits in simulation time (Client.wait).
STALL_WALL_S = 20.0      # simulation time standing still this long: the SITL has stopped
SLOWDOWN_ALLOWED = 5.0   # the machine may turn this much slower than measured during one wait
UNMEASURED_SPEED = 0.05  # speed assumed before a second of this run has been measured (x real time)
WALL_MARGIN_S = 10.0     # start-up and scheduling on top of a wait's predicted wall time
# What a busy machine may add to a wall-paced event beyond its own period: a descheduled process
# (two CPU-bound neighbours on two cores hold one for up to a few hundred ms), a telemetry budget's
# queue, a STATUSTEXT's rate limit.
SCHEDULING_SLACK_S = 5.0
STARTUP_WALL_S = 30.0    # a process started and its first message out, on a busy machine
SPEED_MARK_S, SPEED_MARKS = 0.25, 20     # the speed is measured over the last 5 s of wall time


def wall_budget(period_s: float, periods: float = 1.0) -> float:
    """Wall seconds to wait for something paced in wall time: ``periods`` of its ``period_s``
    (a parameter such as COM_OF_LOSS_T, or the heartbeat's 1 s) plus the scheduling slack."""
    return periods * period_s + SCHEDULING_SLACK_S


BASE_PORTS = (4560, 14550, 14540, 18570, 14580)
# The simulator's --speed in every SITL test: "max" (as fast as the lockstep goes), or a factor
# that plays a slow machine (DOBC_TEST_SPEED=3: three times real time, a tenth of this machine's
# lockstep speed), to check that no wait depends on how fast the machine is.
TEST_SPEED = os.environ.get("DOBC_TEST_SPEED", "max")


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


# The suite runs on two pytest-xdist workers (pyproject.toml's addopts). Each worker takes its
# instances from its own block, so that one worker's check-then-bind below never races the
# other's: worker k's instances are ``start + k * INSTANCE_BLOCK`` and up. 600 keeps every port of
# block 0 (instances up to 540) clear of block 1's, and block 1's below 20 200.
INSTANCE_BLOCK = 600
WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw") or 0)


def free_instance(start: int = 1) -> int:
    """The lowest instance >= ``start`` (in this worker's block) whose five ports are free now.

    For the tests that need a SITL on known port numbers (a client such as MAVSDK binds its own
    port, or the test restarts a process on the same ports). The check is not a reservation: a
    program taking a port between the check and the bind makes that process fail with a clear
    error (no socket of ours shares a port). ``gcs --spawn`` does not work this way: it binds
    every port itself and hands the sockets over (``gcs_tools/spawn.py``).
    """
    start += WORKER * INSTANCE_BLOCK
    n = start
    while not all(_port_free(p + n) for p in BASE_PORTS):
        n += 1
        if n > start + 500:
            raise RuntimeError("no free SITL instance: too many ports in use on 127.0.0.1")
    return n


def pick_instance() -> int:
    """A free SITL instance at a random place, so concurrent test runs rarely meet."""
    return free_instance(start=random.randrange(100, 400))


class Sitl:
    """A simulator and an autopilot on instance ``instance`` (ports 4560+N, 14550+N, ...).

    Parameters
    ----------
    logdir : path
        Where the two processes' outputs go (``simulator-<k>.txt``, ``autopilot-<k>.txt``, one
        file per start).
    scenario, observer, seed, speed : str, str, int, str
        As the two programs take them; ``speed`` defaults to :data:`TEST_SPEED`.
    sim_args : sequence of str
        More simulator options (``--drop-every 7``).
    autopilot_args : sequence of str
        More autopilot options (``--signing-key FILE``, ``--sim-port P``).
    """

    def __init__(self, logdir, scenario: str = "waypoint", observer: str = "cdobc", seed: int = 0,
                 speed: str | None = None, sim_args=(), instance: int | None = None,
                 autopilot_args=()):
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.instance = pick_instance() if instance is None else instance
        self.scenario, self.observer, self.seed = scenario, observer, seed
        self.speed = speed or TEST_SPEED
        self.sim_args = list(sim_args)
        self.autopilot_args = list(autopilot_args)
        self.sim = self.autopilot = None
        self._starts = defaultdict(int)
        self._files = []

    # Ports of this instance.
    @property
    def hil_port(self) -> int:
        return 4560 + self.instance

    @property
    def gcs_port(self) -> int:
        """Where the autopilot sends its QGroundControl link (our :class:`Client` listens)."""
        return 14550 + self.instance

    @property
    def api_port(self) -> int:
        """Where the autopilot sends its API link (MAVSDK listens)."""
        return 14540 + self.instance

    @property
    def autopilot_gcs_port(self) -> int:
        """The autopilot's own port of the QGroundControl link (ground stations send here)."""
        return 18570 + self.instance

    def _spawn(self, name: str, cmd):
        self._starts[name] += 1
        path = self.logdir / f"{name}-{self._starts[name]}.txt"
        out = open(path, "w")
        self._files.append(out)
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, cwd=ROOT)
        proc.log_path = path
        return proc

    def start_simulator(self, *extra):
        cmd = [sys.executable, "-m", "simulator.cli", "--scenario", self.scenario, "--seed",
               str(self.seed), "--speed", self.speed, "--instance", str(self.instance),
               *self.sim_args, *extra]
        self.sim = self._spawn("simulator", cmd)
        return self.sim

    def start_autopilot(self, *extra):
        cmd = [sys.executable, "-m", "autopilot.cli", "--observer", self.observer, "--instance",
               str(self.instance), *self.autopilot_args, *extra]
        self.autopilot = self._spawn("autopilot", cmd)
        return self.autopilot

    def start(self) -> Sitl:
        self.start_simulator()
        self.start_autopilot()
        return self

    @staticmethod
    def stop_process(proc, sig=signal.SIGTERM, timeout: float = 10.0) -> int | None:
        """Signal ``proc`` (SIGTERM: a clean stop; SIGKILL: a crash) and reap it."""
        if proc is None:
            return None
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return proc.returncode

    def stop(self) -> None:
        for proc in (self.autopilot, self.sim):
            self.stop_process(proc)
        for out in self._files:
            out.close()

    def check_alive(self) -> None:
        """Fail (with the process's last output) if either process exited."""
        for name, proc in (("simulator", self.sim), ("autopilot", self.autopilot)):
            if proc is not None and proc.poll() is not None:
                raise AssertionError(f"the {name} exited with code {proc.returncode}:\n"
                                     + log_tail(proc))

    def logs(self) -> str:
        return "\n".join(f"--- {p.log_path.name}\n{log_tail(p)}" for p in (self.sim, self.autopilot)
                         if p is not None)

    def sim_log(self) -> str:
        return self.sim.log_path.read_text()

    def sim_counters(self) -> dict:
        """The simulator's final report (steps, resends, malformed datagrams); after it stopped."""
        m = re.search(r"after (\d+) steps, (\d+) resends, (\d+) malformed", self.sim_log())
        assert m, f"no final report in the simulator's output:\n{self.sim_log()[-2000:]}"
        return {"steps": int(m[1]), "resends": int(m[2]), "malformed": int(m[3])}

    def autopilot_hil_address(self):
        """The autopilot's HIL socket, from the simulator's 'autopilot at' line (the newest)."""
        found = re.findall(r"autopilot at ([\d.]+):(\d+)", self.sim_log())
        assert found, "the simulator never saw an autopilot"
        host, port = found[-1]
        return host, int(port)


def log_tail(proc, chars: int = 3000) -> str:
    try:
        return Path(proc.log_path).read_text()[-chars:]
    except OSError:
        return "(no output)"


@contextmanager
def spawned(tmp_path, record=("DEBUG_FLOAT_ARRAY",), signing_key=None, **kwargs):
    """A started :class:`Sitl` (``kwargs``) and a connected, ready :class:`Client` recording
    ``record`` (signing with ``signing_key``, bytes); both stopped after."""
    sitl = Sitl(tmp_path, **kwargs).start()
    client = None
    try:
        client = Client(sitl, record, signing_key=signing_key)
        client.wait_ready()
        yield sitl, client
    finally:
        if client is not None:
            client.close()
        sitl.stop()


class Client:
    """A ground station on the QGroundControl link of ``sitl``, with waits in simulation time.

    ``port``: listen there instead of the link's own port (behind a relay, say).

    ``record`` collects every message of the given types in :attr:`messages` (type -> list), and
    DEBUG_FLOAT_ARRAYs by name (``TRUTH``, ``DIST_EST``) under that name. ``signing_key``
    (bytes): MAVLink 2 signing on the link.
    """

    def __init__(self, sitl: Sitl, record=("DEBUG_FLOAT_ARRAY",), signing_key=None,
                 port: int | None = None):
        self.sitl = sitl
        self.link = GcsLink(f"udpin:127.0.0.1:{sitl.gcs_port if port is None else port}",
                            signing_key=signing_key)
        self.record = set(record)
        self.messages = defaultdict(list)
        self.sim_us = 0                  # the newest stamp, and it follows a restarted simulator
        self.clock_restarts = 0          # times the stamps went back by more than a second
        self._speed_marks = []           # (wall s, simulation s), one every SPEED_MARK_S or so
        self._advanced_wall = time.monotonic()   # wall time the simulation time last advanced
        self.sys_status = None
        self.landed_state = None
        self.modes = []                  # (simulation s, (main, sub)) at each reported change
        self.link.listeners.append(self._on_message)

    def close(self) -> None:
        self.link.close()

    def _on_message(self, msg) -> None:
        kind = msg.get_type()
        if kind == "DEBUG_FLOAT_ARRAY":
            self._stamp(msg.time_usec)
            if kind in self.record:
                self.messages[msg.name].append(msg)
            return
        if kind == "SYS_STATUS":
            self.sys_status = msg
        elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
            # Every mode a heartbeat reported, in order: a mode held for less wall time than a
            # wait's catch-up (a 2 s hold is 40 ms at 50x real time) is still on record here.
            mode = split_custom_mode(msg.custom_mode)
            if not self.modes or self.modes[-1][1] != mode:
                self.modes.append((self.sim_s, mode))
        elif kind == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
        stamp = getattr(msg, "time_boot_ms", None)
        if stamp is not None:
            self._stamp(stamp * 1000)
        elif kind == "ACTUATOR_OUTPUT_STATUS":
            self._stamp(msg.time_usec)
        if kind in self.record:
            self.messages[kind].append(msg)

    def _stamp(self, time_us: int) -> None:
        if time_us < self.sim_us - 1_000_000:
            self.clock_restarts += 1
            self._speed_marks.clear()
        if time_us != self.sim_us:
            now = time.monotonic()
            self._advanced_wall = now
            if not self._speed_marks or now - self._speed_marks[-1][0] >= SPEED_MARK_S:
                self._speed_marks.append((now, time_us * 1e-6))
                del self._speed_marks[:-SPEED_MARKS]
        self.sim_us = time_us

    @property
    def speed(self) -> float | None:
        """This run's speed over the last few seconds, simulation s per wall s (None: not yet
        measured over a second)."""
        if len(self._speed_marks) < 2:
            return None
        (w0, s0), (w1, s1) = self._speed_marks[0], self._speed_marks[-1]
        if w1 - w0 < 1.0 or s1 <= s0:
            return None
        return (s1 - s0) / (w1 - w0)

    @property
    def sim_s(self) -> float:
        """Simulation time of the newest stamped message, s."""
        return self.sim_us * 1e-6

    @property
    def armed(self) -> bool:
        return self.link.armed

    @property
    def mode(self):
        return self.link.mode

    def pump(self, wall_s: float = 0.05) -> None:
        """Receive for ``wall_s`` seconds of wall time."""
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.link.recv(timeout=0.01)

    def _catch_up(self, wall_s: float = 0.5) -> None:
        """Handle what arrived while nobody received (a blocking call of another client, say), so
        that a wait's limit counts from the simulation's time now, not from a stale stamp."""
        end = time.monotonic() + wall_s
        while self.link.recv(timeout=0.0) is not None and time.monotonic() < end:
            pass

    def wall_guard(self, sim_s: float) -> float:
        """The wall-clock guard of a wait of ``sim_s`` seconds of simulation time: what this run's
        measured speed predicts, :data:`SLOWDOWN_ALLOWED` times over, plus a margin."""
        return SLOWDOWN_ALLOWED * sim_s / (self.speed or UNMEASURED_SPEED) + WALL_MARGIN_S

    def wait(self, condition, what: str, sim_s: float | None, wall_s: float | None = None,
             report_wall_s: float = 0.0):
        """Receive until ``condition()`` is truthy, and return its value.

        ``sim_s``: the limit in simulation time, for what the vehicle does. Where the condition
        reads a report paced in wall time (the mode or the armed state, from the 1 Hz heartbeat),
        ``report_wall_s`` (``wall_budget(1.0)``) is how long after that limit the report may still
        arrive: on a fast SITL a second of wall time is a minute of simulation. The wall-clock
        guard fails a SITL whose simulation time stands still for :data:`STALL_WALL_S`, or that
        takes more than :data:`SLOWDOWN_ALLOWED` times the wall time this run's measured speed
        predicts (``wall_s``, if given, replaces that prediction).

        ``sim_s`` None: the limit is ``wall_s`` of wall time, for what is paced in wall time (see
        :func:`wall_budget`).
        """
        self._catch_up()
        start_sim = self.sim_s
        now = time.monotonic()
        if sim_s is None:
            if wall_s is None:
                raise TypeError(f"waiting for {what}: a wait without a simulation-time limit needs "
                                f"wall_s (wall_budget(period) for what is paced in wall time)")
        elif wall_s is None:
            wall_s = self.wall_guard(sim_s) + report_wall_s
        wall_limit = now + wall_s
        sim_limit_passed = None          # wall time the simulation-time limit passed at
        self._advanced_wall = max(self._advanced_wall, now)
        while True:
            value = condition()
            if value:
                return value
            now = time.monotonic()
            if sim_s is not None and self.sim_s - start_sim > sim_s:
                sim_limit_passed = sim_limit_passed or now
                if now - sim_limit_passed >= report_wall_s:
                    raise AssertionError(f"no {what} within {sim_s:g} s of simulation time "
                                         f"(t = {self.sim_s:.2f} s)\n{self.sitl.logs()}")
            stalled = sim_s is not None and now - self._advanced_wall > STALL_WALL_S
            if now > wall_limit or stalled:
                self.sitl.check_alive()
                why = (f"simulation time stood still at {self.sim_s:.2f} s for {STALL_WALL_S:g} s"
                       if stalled else f"simulation time at {self.sim_s:.2f} s, speed "
                       f"{self.speed or 0.0:.2f}x real time")
                raise AssertionError(f"no {what} after {now - wall_limit + wall_s:.0f} s of wall "
                                     f"time ({why})\n{self.sitl.logs()}")
            self.link.recv(timeout=0.01)

    def wait_message(self, predicate, what: str, sim_s: float | None,
                     wall_s: float | None = None, report_wall_s: float = 0.0):
        """The first message from now on for which ``predicate(msg)`` holds (limits as
        :meth:`wait`)."""
        found = []

        def listener(msg):
            if not found and predicate(msg):
                found.append(msg)

        self.link.listeners.append(listener)
        try:
            return self.wait(lambda: found and found[0], what, sim_s, wall_s, report_wall_s)
        finally:
            self.link.listeners.remove(listener)

    def wait_mode(self, mode, what: str, since_s: float, wall_s: float | None = None):
        """The first heartbeat-reported change to ``mode`` (main, sub) received at simulation
        time ``since_s`` or later, from :attr:`modes`: a mode held for less wall time than one
        heartbeat period (a landing at 50x real time) is found after it has ended. Heartbeats are
        paced in wall time and a change is sent at once: the limit is ``wall_s``, by default
        :func:`wall_budget` of a heartbeat period."""
        def found():
            t = next((t for t, m in self.modes if t >= since_s and m == mode), None)
            return None if t is None else (t,)      # truthy even for a change at t = 0
        return self.wait(found, what, None, wall_budget(1.0) if wall_s is None else wall_s)[0]

    def wait_ready(self, wall_s: float = STARTUP_WALL_S) -> None:
        """Heartbeat seen and the pre-arm checks passing (SYS_STATUS), i.e. HIL data flows; then
        this link's telemetry budget lifted (MAV_0_RATE 0), as ``gcs`` does: the tests read
        every sample."""
        self.wait(lambda: self.link.heartbeat is not None, "autopilot heartbeat", None, wall_s)
        self.wait(lambda: self.sys_status is not None
                  and self.sys_status.onboard_control_sensors_health & PREARM,
                  "passing pre-arm checks", None, wall_s)
        self.link.param_set(rate_param(0), 0)

    def wait_heartbeat(self, condition, what: str, sim_s: float | None = None,
                       wall_s: float | None = None):
        """The next heartbeat (1 Hz of wall time) for which ``condition(msg)`` holds.

        ``sim_s``: what it reports happens within that much simulation time (a landing that ends
        in a disarm), and its heartbeat follows within :func:`wall_budget` of a second. None: it
        holds already or soon in wall time: ``wall_s``, by default a few heartbeats' worth (a
        command just acknowledged; :data:`STARTUP_WALL_S` for a process just started).
        """
        if sim_s is None and wall_s is None:
            wall_s = wall_budget(1.0, 5)
        return self.wait_message(lambda m: m.get_type() == "HEARTBEAT"
                                 and m.get_srcComponent() == 1 and condition(m), what, sim_s,
                                 wall_s, wall_budget(1.0))

    # -- actions (GcsLink's client code; these raise LinkError when refused) --------------------
    def command(self, command: int, *params: float):
        return self.link.command(command, *params)

    def takeoff(self, alt_rel_m: float):
        """NAV_TAKEOFF to ``alt_rel_m`` above home (p7 is AMSL, as PX4 reads it)."""
        home_alt = self.home_alt_m()
        return self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, float("nan"), float("nan"),
                            float("nan"), home_alt + alt_rel_m)

    def home_alt_m(self) -> float:
        self.command(mavlink.MAV_CMD_GET_HOME_POSITION)
        msg = self.wait_message(lambda m: m.get_type() == "HOME_POSITION", "HOME_POSITION", None,
                                5.0)
        return msg.altitude * 1e-3

    def param_set_raw(self, name: str, value, param_type: int):
        """PARAM_SET with ``value`` encoded as ``param_type`` says (bytewise for integers, as PX4);
        returns the PARAM_VALUE echoed."""
        if param_type == mavlink.MAV_PARAM_TYPE_REAL32:
            wire = float(value)
        else:
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        self.link.conn.mav.param_set_send(1, 1, name.encode(), wire, param_type)
        return self.wait_message(lambda m: m.get_type() == "PARAM_VALUE"
                                 and m.param_id == name, f"PARAM_VALUE {name}", None, 5.0)


def truth_rows(messages):
    """TRUTH arrays of the armed flight as {scenario step (ms): the 20 state values}.

    The scenario time (data[20]) travels as a float32, so it is keyed by the nearest millisecond
    step rather than compared exactly.
    """
    return {round(m.data[20] * 1000.0): tuple(m.data[:20]) for m in messages if m.data[20] >= 0.0}


def short_mission(scenario, alt_m: float = 1.5, north_m: float = 1.5, east_m: float = 1.0):
    """Take-off over home, two way-points, land: a mission of a few seconds (``gcs_tools`` items,
    GLOBAL_RELATIVE_ALT about the scenario's home, as QGroundControl uploads them)."""
    home = (scenario.home["lat_deg"], scenario.home["lon_deg"], scenario.home["alt_m"])
    frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    a = frames.ned_to_geodetic(north_m, 0.0, 0.0, *home)
    b = frames.ned_to_geodetic(north_m, east_m, 0.0, *home)
    return [
        MissionItem(seq=0, frame=frame, command=mavlink.MAV_CMD_NAV_TAKEOFF, x=home[0], y=home[1],
                    z=alt_m, current=1),
        MissionItem(seq=1, frame=frame, command=mavlink.MAV_CMD_NAV_WAYPOINT, param2=0.3, x=a[0],
                    y=a[1], z=alt_m),
        MissionItem(seq=2, frame=frame, command=mavlink.MAV_CMD_NAV_WAYPOINT, param2=0.3, x=b[0],
                    y=b[1], z=alt_m),
        MissionItem(seq=3, frame=frame, command=mavlink.MAV_CMD_NAV_LAND, x=b[0], y=b[1], z=0.0),
    ]
