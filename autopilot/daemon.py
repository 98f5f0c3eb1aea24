"""The autopilot's event loop: HIL state in, one control step, actuators out; then the GCS links.

Sockets (all UDP on 127.0.0.1, ports shifted by ``--instance``):
- HIL: our own ephemeral port, talking to the simulator's 4560. We greet it with a HEARTBEAT once
  a second of wall time so it learns our address (a restarted autopilot is picked up at once).
- GCS: PX4 SITL's pair of links, 18570 -> 14550 (QGroundControl) and 14580 -> 14540 (MAVSDK and
  offboard APIs). We send to those defaults and also answer whoever has sent to us.

Waiting: after each answer the loop polls the HIL socket without blocking for a short bounded
spin (the next state usually arrives within tens of microseconds), then blocks in select() on all
sockets, so an idle autopilot does not burn a core. Beside a CPU-bound neighbour on this core the
spin would only hand it the core at every yield, so the spin is skipped then and the loop blocks
at once (``dobc_sitl_shared.lockstep_wait``).

The step's trigger is HIL_STATE_QUATERNION on the paper rung and HIL_SENSOR on the imu rung
(``autopilot/state_source.py``): there ODOMETRY and HIL_SENSOR feed the estimator, whose estimate
the step flies on, and HIL_STATE_QUATERNION is ground truth, read only by ``EST_TYPE`` 0.

The hot path is short on purpose: decode, step, answer. Telemetry, the ground-station services
and logging run after the answer has gone, while the simulator integrates the next step; on the
imu rung so do the estimators' deferred work (``Estimator.finish_step``: the EKF's covariance)
and the motion capture's relay to the ground stations.
"""
from __future__ import annotations

import os
import select
import socket
import sys
import time
import traceback

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared.hil_codec import is_one_frame, pack_message, parse_datagram, split_frames
from dobc_sitl_shared.lockstep_wait import LONG_GAP_S, WaitPolicy
from dobc_sitl_shared.protocol import rate_param

from .link_budget import LinkBudget
from .parameters import ParamSpec
from .services.hil import (
    DISTANCE,
    ODOMETRY,
    OPTICAL_FLOW,
    SENSOR,
    HilLink,
    distance_sample,
    flow_sample,
    mocap_sample,
    sensor_sample,
    sensor_step,
)

__all__ = ["Daemon", "GcsLink", "rate_specs"]


def rate_specs(defaults) -> list[ParamSpec]:
    """The budget parameters of the links, with their defaults (``configs/autopilot.yaml``)."""
    return [ParamSpec(rate_param(i), int(d), 0, 100_000_000, "int",
                      f"ground-station link {i}'s telemetry budget, bytes per second of wall time "
                      "(streams are thinned to fit; replies never); 0: no limit", "design (PX4)")
            for i, d in enumerate(defaults)]

sched_yield = os.sched_yield
GREETING_S = 1.0
GCS_CHECK_S = 0.002
SENSOR_RELAY_US = 10_000        # imu rung: a HIL_SENSOR to the ground stations every 10 ms (sim)
HIL_LOST_STATUS_S = 1.0          # SYS_STATUS period while the simulator is silent (wall time)
RECEIVE_BATCH = 8                # ground-station datagrams read per link and look
HELD_POLL_S = 0.01               # while a state waits for the offboard stream: its timeout's grain


class GcsLink:
    """One ground-station UDP link: sends to a default port and to every peer that wrote to us.

    Parameters
    ----------
    name : str
        For messages (``qgc``, ``api``).
    sock : socket.socket
        The link's bound UDP socket (:func:`bind_udp`, or one inherited from ``gcs --spawn``).
    remote_port : int or None
        Where to send before any ground station has written to us (QGroundControl's 14550);
        None: nowhere until one does.
    """

    def __init__(self, name: str, sock: socket.socket, remote_port: int | None,
                 rate_bytes_s: int = 0):
        self.name = name
        self.sock = sock
        self.sock.setblocking(False)
        self.default = None if remote_port is None else ("127.0.0.1", remote_port)
        self.peers = set() if self.default is None else {self.default}
        self.bad = 0              # datagrams without one valid message
        self.datagrams = 0        # all datagrams received
        self.budget = None
        self.set_rate(rate_bytes_s)

    def set_rate(self, rate_bytes_s: int) -> None:
        """The link's budget, bytes per second of wall time; 0: no limit (``MAV_x_RATE``)."""
        self.budget = LinkBudget(rate_bytes_s) if rate_bytes_s > 0 else None

    def send(self, data: bytes) -> None:
        """A reply or a heartbeat: always sent, at once."""
        if self.budget is not None:
            self.budget.reply(len(data))
        self._sendto(data)

    def send_stream(self, data: bytes, key) -> None:
        """A telemetry sample of stream ``key``: sent if the link's budget admits it."""
        if self.budget is None or self.budget.admit(key, len(data)):
            self._sendto(data)

    def _sendto(self, data: bytes) -> None:
        for peer in self.peers:
            try:
                self.sock.sendto(data, peer)
            except OSError:
                pass   # nobody listening there (yet): UDP, as a ground station expects

    def receive(self):
        """Yield the MAVLink messages that arrived (malformed bytes are counted and dropped).

        At most :data:`RECEIVE_BATCH` datagrams a call (a look every 2 ms while steps run: 4000
        a second and link, far above any ground station's traffic): under a flood faster than
        they can be parsed the socket is never empty, and draining it stopped the steps and the
        heartbeat (benchmarks/fuzz_campaign.py saw 9 s without one). What does not fit waits,
        and under a flood the kernel drops it, as a saturated radio would.
        """
        for _ in range(RECEIVE_BATCH):
            try:
                data, addr = self.sock.recvfrom(4096)
            except (BlockingIOError, OSError):
                return
            self.datagrams += 1
            msgs = parse_datagram(data)
            if not msgs:
                self.bad += 1
                continue
            self.peers.add(addr)
            yield from msgs

    def close(self) -> None:
        self.sock.close()


class Daemon:
    """Run the vehicle against a simulator and serve ground stations.

    Parameters
    ----------
    commander : Commander
    router : object
        ``handle(msg, now_sim_us, now_wall_s)`` and ``poll(now_sim_us, now_wall_s)``: the services.
    hil_port : int
        The simulator's UDP port.
    links : list of GcsLink
    recorder : object, optional
        ``record(link, direction, data, log_time_us)``: every datagram of both links.
    """

    def __init__(self, commander, router, hil_port: int, links, recorder=None, log=sys.stderr,
                 sysid: int = 1, compid: int = 1, hil_link=None):
        self.commander = commander
        self.router = router
        self.links = links
        self.recorder = recorder
        self.log = log
        self.hil = HilLink(commander.fc.airframe.omega_max, sysid, compid)
        if hil_link is None:
            self.hil_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.hil_sock.bind(("127.0.0.1", 0))
            self.hil_sock.setblocking(False)
            self.sim_addr = ("127.0.0.1", hil_port)
        else:   # TCP as PX4 SITL (autopilot/hil_tcp.py): the same calls, a frame at a time
            self.hil_sock = hil_link
            self.sim_addr = hil_link.addr
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.next_greeting = 0.0
        self.now_sim_us = 0
        self.running = True
        self.steps = 0
        self.bad_hil = 0
        self.mocap_usec = -1        # the newest ODOMETRY's time_usec (imu rung)
        self.flow_usec = -1         # the newest HIL_OPTICAL_FLOW's time_usec (imu rung)
        self.distance_ms = -1       # the newest downward DISTANCE_SENSOR's time_boot_ms
        self.relay_after = []       # motion capture frames to relay once the step is answered
        self.mocap_ahead = []       # motion capture samples of the step not yet taken (no latency)
        self.foreign_hil = 0
        self.held = None            # (datagram, fields, wall time): a state the lockstep holds
        self.hil_lost_since = None  # wall time the simulator went silent (None: it is not)
        self._next_lost_status = 0.0
        self.hold_timeout_s = commander.settings["lockstep_timeout_s"]
        self.wait_policy = WaitPolicy()
        self._last_spin = (0.0, 0.0)    # the last spin: (lost to other tasks, spun) s

    def say(self, text: str) -> None:
        print(f"autopilot: {text}", file=self.log, flush=True)

    def send_gcs(self, msg) -> None:
        """Pack ``msg`` once and send it on every ground-station link (a reply: never thinned)."""
        data = self._pack(msg)
        for link in self.links:
            link.send(data)

    def send_stream(self, msg) -> None:
        """Pack a telemetry sample once; each link sends it if its budget admits it."""
        data = self._pack(msg)
        key = msg.id
        for link in self.links:
            link.send_stream(data, key)

    def _pack(self, msg) -> bytes:
        data = pack_message(msg, self.mav)
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        if self.recorder is not None:
            self.recorder.record("gcs", "out", data, self.now_sim_us)   # every sample, unthinned
        return data

    def on_param(self, name: str, value) -> None:
        """``MAV_<i>_RATE`` changed: link i's budget."""
        for i, link in enumerate(self.links):
            if name == rate_param(i):
                link.set_rate(value)

    # -- HIL ----------------------------------------------------------------------------------
    def _greet(self, wall: float) -> None:
        msg = self.mav.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                        0, 0, mavlink.MAV_STATE_ACTIVE)
        try:
            self.hil_sock.sendto(msg.pack(self.mav), self.sim_addr)
        except OSError:
            pass
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        self.next_greeting = wall + GREETING_S

    def _on_hil(self, data: bytes, addr, wall: float) -> bool:
        """Handle one HIL datagram from ``addr``; True if it was a state (answered), or on the
        imu rung a datagram of a batch before its HIL_SENSOR (which follows within
        microseconds: the loop waits for it as for the next state).

        A datagram may hold several frames back to back: our simulator sends the imu rung's
        batch of a step (ODOMETRY, the truth, HIL_SENSOR) as one datagram (``docs/protocol.md``),
        a simulator written for PX4 one message a datagram. Each frame is handled in turn, as
        if it had come alone."""
        if addr != self.sim_addr:
            # Only the simulator's states are flown: a stray one (far in the future, say) would
            # otherwise make the next real state look like a simulator restart and reset us.
            # Counted a datagram at a time, however many frames it holds.
            self.foreign_hil += 1
            if self.foreign_hil in (1, 10, 100, 1000):
                self.say(f"ignored {self.foreign_hil} HIL datagram(s) not from the simulator")
            return False
        n = len(data)
        if n > 25 and n >= 25 + data[1]:    # more than one unsigned frame: a batch?
            frames = split_frames(data)
            if len(frames) > 1:
                got = False
                for frame in frames:
                    got |= self._on_hil_frame(frame, addr, wall)
                return got
        return self._on_hil_frame(data, addr, wall)

    def _on_hil_frame(self, data: bytes, addr, wall: float) -> bool:
        """:meth:`_on_hil` for one frame of the simulator's (``addr`` already checked)."""
        fields = self.hil.parse(data)
        hil, commander = self.hil, self.commander
        source = commander.source
        sensor = fields is None
        if sensor:
            fields = SENSOR.decode(data)
            if fields is None:
                if source.imu_rung:
                    odometry = ODOMETRY.decode(data)
                    if odometry is not None:
                        if odometry[0] <= self.mocap_usec:
                            return True     # a resent batch's: measured once, used once
                        self.mocap_usec = odometry[0]
                        sample = mocap_sample(odometry, source.epoch_us)
                        if odometry[0] > hil.last_usec >= 0:
                            # Measured at the step this batch brings (no latency): the
                            # estimators have not predicted to its time yet, and would
                            # extrapolate a whole prediction period to it. It waits until the
                            # step's IMU sample is in (after the answer), as a sample with a
                            # step of latency meets its own prediction (docs/design.md, "Late
                            # measurements").
                            self.mocap_ahead.append(sample)
                        else:
                            for estimator in source.fed:
                                estimator.position(*sample)
                        # The raw motion capture, for logs, once the step is answered: a send
                        # to a ground station wakes it, and it would compete with the lockstep.
                        self.relay_after.append(data)
                        if self.recorder is not None:
                            self.recorder.record("hil", "in", data, self.now_sim_us)
                        return True
                    if self._on_flow_deck(data, source):
                        return True
                self._on_hil_other(data)
                return False
            source.imu_rung = True
        elif source.imu_rung:
            self._on_truth(data, fields)
            return True
        t_us = fields[0]
        if hil.is_repeat(t_us):
            self.hil_sock.sendto(hil.answer, self.sim_addr)
            return True
        if t_us < hil.last_usec:
            self.say(f"simulator time went back ({hil.last_usec} -> {t_us} us): it restarted; "
                     "resetting the vehicle")
            commander.reset()
            source.restart()
            source.imu_rung = sensor
            self.mocap_usec = self.flow_usec = self.distance_ms = hil.last_usec = -1
            self.mocap_ahead.clear()
            commander.home = None
            self.held = None
        if sensor and commander.home is None:
            return False    # no truth yet to place home: the watchdog's resend of the batch has it
        if commander.holds_step(t_us):
            # The offboard lockstep: this state waits for the ground station's stream. A resend
            # of it (the simulator's watchdog) keeps the first arrival's wall time.
            if self.held is None or self.held[1][0] != t_us:
                self.held = (data, fields, wall)
            commander.last_hil_wall = commander.wall_now = wall
            return False
        self.held = None
        self._step(data, fields, wall)
        return True

    def _on_flow_deck(self, data: bytes, source) -> bool:
        """The imu rung's Flow deck: a HIL_OPTICAL_FLOW or a downward DISTANCE_SENSOR into the
        estimator, logged and relayed as ODOMETRY is; False for any other frame."""
        fields = OPTICAL_FLOW.decode(data)
        if fields is not None:
            if fields[0] <= self.flow_usec:
                return True         # a resent batch's
            self.flow_usec = fields[0]
            sample = flow_sample(fields, source.epoch_us)
            for estimator in source.fed:
                estimator.flow(*sample)
        else:
            fields = DISTANCE.decode(data)
            if fields is None or fields[6] != mavlink.MAV_SENSOR_ROTATION_PITCH_270:
                return False
            if fields[0] <= self.distance_ms:
                return True
            self.distance_ms = fields[0]
            sample = distance_sample(fields, source.epoch_us)
            for estimator in source.fed:
                estimator.distance(*sample)
        self.relay_after.append(data)
        if self.recorder is not None:
            self.recorder.record("hil", "in", data, self.now_sim_us)
        return True

    def _release_held(self, wall: float) -> bool:
        """Step the held state if the stream now covers it, or if it waited too long."""
        data, fields, since = self.held
        if self.commander.holds_step(fields[0]):
            waited = wall - since
            if waited < self.hold_timeout_s:
                return False
            self.commander.break_lockstep(fields[0], waited)
        self.held = None
        self._step(data, fields, wall)
        return True

    def _step(self, data: bytes, fields, wall: float) -> None:
        """One control step for a new state, its answer, then the work that can follow it."""
        t_us = fields[0]
        hil, commander = self.hil, self.commander
        if commander.source.imu_rung:
            meas, snapshot = self._estimate(fields)
        else:
            if commander.home is None:
                commander.set_home(fields[8] * 1e-7, fields[9] * 1e-7, fields[10] * 1e-3)
            meas, snapshot = hil.decode(fields, commander.home)
        omega = commander.step(meas, snapshot, wall)
        answer = hil.encode(t_us, omega, commander.armed)
        self.hil_sock.sendto(answer, self.sim_addr)
        # Everything below runs while the simulator integrates the next step.
        if commander.source.imu_rung:
            for estimator in commander.source.fed:
                estimator.finish_step()
            if self.mocap_ahead:
                self._mocap_after(commander.source)
            self._relay_after()
        commander.finish_step()
        if t_us % SENSOR_RELAY_US == 0 and commander.source.imu_rung:
            self._relay(data)           # the raw IMU, thinned to 100 Hz, for logs
        self.now_sim_us = t_us
        self.steps += 1
        if self.hil_lost_since is not None:
            self._hil_back(wall)
        if self.recorder is not None:
            self.recorder.record("hil", "in", data, t_us)
            self.recorder.record("hil", "out", answer, t_us)
        self.router.poll(t_us, wall)

    def _estimate(self, fields):
        """The imu rung's step input: HIL_SENSOR into the estimator, its estimate out."""
        commander = self.commander
        source = commander.source
        t_us = fields[0]
        flight_start = source.flight_due
        if flight_start:
            source.start_flight(t_us)
        fed = source.fed
        if len(fed) == 1 and fed[0] is source.estimator:
            # In flight: one estimator, its step input in one C call where it has one (the
            # compiled EKF; None: a sample the Python takes), the same floats as sensor_step.
            # The estimator's clock is its own: the step flies at the simulation's time.
            estimator, stamp_s = fed[0], t_us * 1e-6
            twin = estimator.sensor_twin
            meas = None if twin is None else twin(fields, source.epoch_us, stamp_s)
            if meas is None:
                meas = sensor_step(estimator, fields, source.epoch_us, stamp_s)
        else:
            t_s, gyro, accel, baro_alt = sensor_sample(fields, source.epoch_us)
            for estimator in fed:
                estimator.imu(t_s, gyro, accel)
                if baro_alt is not None:
                    estimator.baro(t_s, baro_alt)
            meas = source.estimator.state_stamped(t_s, t_us * 1e-6)
        if flight_start:
            commander.on_flight_start(meas)
        # The services' snapshot of the estimate, made when one first reads it (after the
        # answer: the step does not need it).
        return meas, (t_us, self.hil.snapshot, (t_us, meas, commander.home))

    def _on_truth(self, data: bytes, fields) -> None:
        """The imu rung's HIL_STATE_QUATERNION: ground truth. It sets home (the local origin of
        the motion capture's positions) once, and is the state only for ``EST_TYPE`` 0."""
        commander = self.commander
        if commander.home is None:
            commander.set_home(fields[8] * 1e-7, fields[9] * 1e-7, fields[10] * 1e-3)
        if commander.source.uses_truth:
            commander.source.estimator.hil_state(self.hil.decode(fields, commander.home)[0])
        if self.recorder is not None:
            self.recorder.record("hil", "in", data, self.now_sim_us)

    # -- the simulator gone silent (HIL data lost) -----------------------------------------------
    def _watch_hil(self, wall: float) -> None:
        """Between states: has the simulator been silent for ``hil_timeout_s``? Say so once
        (CRITICAL when armed), and keep SYS_STATUS going at 1 Hz of wall time while it is: the
        telemetry streams run on the simulation clock, which stands still without a simulator.
        The heartbeat (wall time) and every service go on as before."""
        commander = self.commander
        if commander.has_hil_data or commander.meas is None:
            return
        if self.hil_lost_since is None:
            self.hil_lost_since = wall
            timeout = commander.settings["hil_timeout_s"]
            text = f"HIL data lost: no state from the simulator for {timeout:g} s"
            if commander.armed:
                text += "; armed, flying blind"
            self.router.statustext(mavlink.MAV_SEVERITY_CRITICAL if commander.armed
                                   else mavlink.MAV_SEVERITY_WARNING, text)
            self.say(text)
            self._next_lost_status = wall
        if wall >= self._next_lost_status:
            _, msg = self.router.telemetry.request(mavlink.MAVLINK_MSG_ID_SYS_STATUS,
                                                   self.now_sim_us)
            if msg is not None:
                self.send_gcs(msg)
            self._next_lost_status = wall + HIL_LOST_STATUS_S

    def _hil_back(self, wall: float) -> None:
        text = f"HIL data back after {wall - self.hil_lost_since:.1f} s"
        self.hil_lost_since = None
        self.router.statustext(mavlink.MAV_SEVERITY_INFO, text)
        self.say(text)

    def _on_hil_other(self, data: bytes) -> None:
        """Ground truth and anything else from the simulator: relayed for logs, never used."""
        if not (is_one_frame(data) or parse_datagram(data)):
            self.bad_hil += 1
            if self.bad_hil in (1, 10, 100, 1000):
                self.say(f"ignored {self.bad_hil} malformed HIL datagram(s)")
            return
        self._relay(data)
        if self.recorder is not None:
            self.recorder.record("hil", "in", data, self.now_sim_us)

    def _mocap_after(self, source) -> None:
        """The motion capture samples measured at the step just answered, into the estimators
        now that its IMU sample (and the prediction it may end) is in."""
        for sample in self.mocap_ahead:
            for estimator in source.fed:
                estimator.position(*sample)
        self.mocap_ahead.clear()

    def _relay_after(self) -> None:
        for data in self.relay_after:
            self._relay(data)
        self.relay_after.clear()

    def _relay(self, data: bytes) -> None:
        """A simulator's frame to every ground station, never used here: a stream of its own
        per message id (TRUTH 50 Hz, SIM_STATE 10 Hz; on the imu rung the motion capture's
        ODOMETRY 100 Hz and HIL_SENSOR every :data:`SENSOR_RELAY_US`), thinned like ours."""
        key = ("relay", data[7:10] if data[0] == 0xFD else data[5:6])
        for link in self.links:
            link.send_stream(data, key)

    # -- loop ---------------------------------------------------------------------------------
    def run(self) -> None:
        """Serve until stopped: answer each HIL state, and the ground stations between states.

        After a state, the loop spins for the next one (polls the HIL socket without blocking,
        yielding the core between polls, and looks at the ground-station links every
        :data:`GCS_CHECK_S`) for the budget the
        :class:`~dobc_sitl_shared.lockstep_wait.WaitPolicy` gives, then blocks in select() on
        every socket. The next state usually comes within tens of microseconds, which a spin sees
        at once where a wake-up would double the step, but only while this process has its core
        to itself: the gaps between polls show when another task had it, and from them the
        policy makes the budget 0 while the core is contended.
        """
        hil_sock = self.hil_sock
        sockets = [hil_sock] + [link.sock for link in self.links]
        clock = time.monotonic
        policy = self.wait_policy
        while self.running:
            wall = clock()
            if wall >= self.next_greeting:
                self._greet(wall)
            got_state = False
            try:
                while True:
                    data, addr = hil_sock.recvfrom(2048)
                    got_state |= self._on_hil(data, addr, clock())
            except (BlockingIOError, ConnectionRefusedError):
                pass
            except OSError:
                pass
            if got_state:
                now = last = start = clock()
                spin_until = now + policy.budget(now, *self._last_spin)
                next_gcs = now + GCS_CHECK_S
                lost = 0.0      # wall time of the gaps between polls in which another task ran
                while now < spin_until:
                    try:
                        data, addr = hil_sock.recvfrom(2048)
                    except (BlockingIOError, OSError):
                        now = clock()
                        if now - last > LONG_GAP_S:
                            lost += now - last
                        last = now
                        if now < spin_until:
                            sched_yield()   # a runnable process on this core goes first
                        continue
                    now = clock()
                    if now - last > LONG_GAP_S:
                        lost += now - last
                    spun = now - start
                    self._on_hil(data, addr, now)
                    if now >= next_gcs:
                        # Ground-station messages are rare next to HIL states: look now and then.
                        self._serve_gcs(now)
                        next_gcs = now + GCS_CHECK_S
                    now = last = start = clock()
                    spin_until = now + policy.budget(now, lost, spun)
                    lost = 0.0
                self._last_spin = (lost, now - start)     # the spin ran out: block
            if self._serve_gcs(clock()):
                continue            # a held state was stepped: spin for the next one
            if not got_state:
                if self.relay_after:
                    self._relay_after()     # no step followed them (a stopped simulator)
                self.commander.wall_now = clock()
                self.router.poll(self.now_sim_us, clock())
                self._watch_hil(clock())
                select.select(sockets, [], [], HELD_POLL_S if self.held else 0.05)

    def _serve_gcs(self, wall: float) -> bool:
        """Handle what the ground stations sent; True if that let a held state be stepped."""
        for link in self.links:
            for msg in link.receive():
                if self.recorder is not None:
                    self.recorder.record("gcs", "in", msg.get_msgbuf(), self.now_sim_us)
                try:
                    self.router.handle(msg, self.now_sim_us, wall)
                except Exception:   # a service bug must not take the vehicle down with it
                    self.say(f"error handling {msg.get_type()} (ignored):\n"
                             + traceback.format_exc(limit=4))
        return self.held is not None and self._release_held(wall)

    def close(self) -> None:
        self.hil_sock.close()
        for link in self.links:
            link.close()
