"""The simulator's side of the HIL link: lockstep exchange with the autopilot over UDP.

Each physics step k the simulator sends HIL_STATE_QUATERNION stamped with t_k (on the ``imu``
sensing rung, the batch of ``simulator/sensor_frames.py``, HIL_SENSOR last) and, in lockstep,
waits for the HIL_ACTUATOR_CONTROLS that echoes t_k; that answer is applied from t_k to t_k+1 (no
extra sample of delay: the UDE's margin has none to spare, see docs/design.md; a scenario's
``loop_delay_steps`` adds whole steps on purpose, for robustness campaigns). A lost datagram in
either direction is repaired by the watchdog, which resends the state: the autopilot answers a
repeated state with its cached answer, so a resend never changes the flight.

At start-up the simulator waits for an autopilot (it does not freewheel): time stays at 0 and the
state is offered every watchdog period until one answers. Whoever sent the last valid datagram is
the peer, so a restarted autopilot (new port) is picked up at once.

Waiting: the socket is polled without blocking for a short, bounded spin (a polled round trip
costs a few microseconds, a wake-up from a blocking wait 50 to 70), then the wait blocks in
select() so an idle simulator does not burn a core. Beside a CPU-bound neighbour on this core the
spin would only hand it the core at every yield, so the spin is skipped then and the wait blocks
at once (``dobc_sitl_shared.lockstep_wait``).
"""
from __future__ import annotations

import math
import os
import select
import sys
import time
from collections import deque

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.arrays import TRUTH_ARRAY_ID, TRUTH_LENGTH, TRUTH_NAME, truth_array
from dobc_sitl_shared.hil_codec import ACTUATORS, STATE, clamp_unit, pack_message, parse_datagram, split_frames
from dobc_sitl_shared.lockstep_wait import LONG_GAP_S, WaitPolicy

from . import native
from .sensors import state_fields

__all__ = ["HilBridge", "LinkStats"]

SYSID, COMPID = 1, 51            # the simulator's MAVLink identity (a "sim" component)
ARMED_FLAG = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
sched_yield = os.sched_yield
WATCHDOG_S = 0.05                # resend the state if no answer within this wall time
_TRUTH_NAME = TRUTH_NAME.encode()
_TRUTH_PADDING = [0.0] * (58 - TRUTH_LENGTH)
_NO_NOISE = (0.0,) * 6
_CORRUPT_NOISE = (3.0, -2.0, 1.5, 1.0, -1.0, 0.5)   # --corrupt-truth-state: m and m/s off
BAD_IMU_FAULTS = ("nan",) * 3 + ("range",) * 2      # --bad-imu-at: one per step
TRUTH_EVERY = 20                 # ground truth (TRUTH array) at 50 Hz of simulation time
SIM_STATE_EVERY = 100            # SIM_STATE (for other tools' displays) at 10 Hz


class LinkStats:
    """Counters a user (and the tests) can read: steps, resends, bad datagrams."""

    def __init__(self):
        self.steps = 0
        self.resends = 0
        self.bad_datagrams = 0
        self.peers = 0


class HilBridge:
    """Run plant, disturbances and noise against one autopilot over UDP.

    Parameters
    ----------
    plant : simulator.plant.Plant
    disturbance : callable
        Scenario time (s) -> (d_phi, d_theta, d_psi, d_z), then the wind at the vehicle (w_E,
        w_N, w_U) for a plant with aerodynamics (``simulator.wind.DisturbanceAndWind``).
    noise : simulator.noise.MeasurementNoise
    home : (lat_deg, lon_deg, alt_m)
    sock : socket.socket
        The bound UDP socket to listen on (``dobc_sitl_shared.udp``).
    lockstep : bool
        Wait for each answer (default) or run on the wall clock holding the latest command.
    speed : float or None
        Pace to this many times real time; None runs as fast as the exchange allows.
    drop_every : int
        Test aid: drop every N-th outgoing state datagram (0: none), to prove the watchdog.
    loop_delay_steps : int
        Extra whole steps of latency (a scenario's ``loop_delay_steps``, a campaign factor): the
        answer to step k is held in a first-in first-out queue and applied from step k + N to
        k + N + 1 instead of from k to k + 1; the queue starts full of stopped-rotor commands.
        Still lockstep, so still deterministic. 0 (the default) applies each answer at once.
    truth_every : int
        Send TRUTH every this many steps (default :data:`TRUTH_EVERY`, 50 Hz; 1 for the full
        1 kHz a frequency identification needs, a scenario's ``log_rate_hz``).
    sensing : simulator.sensor_frames.ImuRung or None
        None (the paper rung): each step sends the measured state with ``noise``. An ImuRung:
        each step sends its batch (ODOMETRY when due, the exact state, HIL_SENSOR), and the
        watchdog resends the whole batch; ``noise`` is not drawn.
    """

    def __init__(self, plant, disturbance, noise, home, sock, lockstep: bool = True,
                 speed: float | None = None, drop_every: int = 0, log=sys.stderr,
                 loop_delay_steps: int = 0, truth_every: int = TRUTH_EVERY, sensing=None,
                 corrupt_truth: bool = False, bad_imu_at_s: float | None = None):
        self.plant = plant
        self.disturbance = disturbance
        if truth_every < 1:
            raise ValueError("truth_every must be a whole number of steps >= 1")
        self.truth_every = truth_every
        self.noise = noise
        self.sensing = sensing
        # Testing aids of the imu rung: a wrong HIL_STATE_QUATERNION once armed (TRUTH stays
        # exact), and faulty IMU samples on the steps of BAD_IMU_FAULTS from a scenario time.
        self.corrupt_truth = corrupt_truth
        self.bad_imu_at_s = bad_imu_at_s
        self._step_frames = self._state_frame if sensing is None else self._sensor_frames
        self.home = tuple(home)
        self.lockstep = lockstep
        # Without lockstep the physics runs on the wall clock, as real hardware would see it.
        self.speed = speed if lockstep else 1.0
        self.drop_every = drop_every
        self.log = log
        self.stats = LinkStats()
        self.sock = sock
        self.sock.setblocking(False)
        self.peer = None
        self.mav = mavlink.MAVLink(None, srcSystem=SYSID, srcComponent=COMPID)
        # The C twin of state_fields when the plant runs compiled (the same fields to the bit).
        self._native_fields = native.module.state_fields if plant.compiled else None
        self._geo = native.ned_to_geodetic_terms(*self.home)
        self.omega_cmd = [0.0, 0.0, 0.0, 0.0]
        if loop_delay_steps < 0:
            raise ValueError(f"loop_delay_steps must be 0 or more, got {loop_delay_steps}")
        self.loop_delay_steps = int(loop_delay_steps)
        self._delay_line = deque([[0.0, 0.0, 0.0, 0.0]] * self.loop_delay_steps)
        self.k = 0                  # the step being exchanged: its state is at k * dt
        self.armed_k = None         # the step of the first armed answer: scenario t = 0
        self.running = True
        self.wait_policy = WaitPolicy()
        self._last_spin = (0.0, 0.0)    # the last wait's spin: (lost to other tasks, spun) s
        self._answered = False      # the peer has answered a state since we adopted it
        self._truthless = False     # this step's imu batch carries no HIL_STATE_QUATERNION
        # The disturbance at a scenario time, kept: on the imu rung the next step's, evaluated
        # while the autopilot computes this step's answer (its batch's sensors need it first).
        self._dist_ts, self._dist = math.nan, None

    # -- helpers -------------------------------------------------------------------------------
    def _say(self, text: str) -> None:
        print(f"simulator: t={self.plant.t:9.3f}s {text}", file=self.log, flush=True)

    def _send(self, frame) -> None:
        """Send one datagram, or a step's batch (a tuple of datagrams, in order)."""
        if self.peer is not None:
            try:
                if frame.__class__ is tuple:
                    for datagram in frame:
                        self.sock.sendto(datagram, self.peer)
                else:
                    self.sock.sendto(frame, self.peer)
            except OSError:
                pass   # peer gone (ICMP unreachable): the watchdog keeps offering the state

    def scenario_time(self) -> float:
        """Seconds since the vehicle was first armed, or -1 before.

        Counted in whole steps: a difference of two accumulated float clocks would put the same
        scenario instant a rounding error apart in two runs armed at different times, and a
        disturbance step or a noise sample boundary on either side of it.
        """
        return -1.0 if self.armed_k is None else (self.k - self.armed_k) * self.plant.dt

    def _state_frame(self, time_usec: int, noise=None) -> bytes:
        """HIL_STATE_QUATERNION of the state with ``noise``; None: the scenario's (Table 1)."""
        if noise is None:
            ts = self.scenario_time()
            noise = self.noise.sample(ts) if ts >= 0.0 else _NO_NOISE
        s = self.plant.state
        kf = self.plant.airframe.k_f
        thrust = kf * (s[12] * s[12] + s[13] * s[13] + s[14] * s[14] + s[15] * s[15])
        v = self.plant.airframe
        if self._native_fields is not None:
            return STATE.encode(SYSID, COMPID, *self._native_fields(time_usec, s, noise, thrust,
                                                                     v.m, v.g, self._geo))
        return STATE.encode(SYSID, COMPID, *state_fields(time_usec, s, noise, thrust, v.m, v.g,
                                                          self.home))

    def _sensor_frames(self, time_usec: int) -> tuple:
        """The imu rung's batch of this step: the exact state among the sensors' messages."""
        ts = self.scenario_time()
        dist = self._disturbance(ts) if ts >= 0.0 else self.plant.zero_input
        if self.bad_imu_at_s is not None:
            step = round((ts - self.bad_imu_at_s) / self.plant.dt) if ts >= 0.0 else -1
            self.sensing.fault = (BAD_IMU_FAULTS[step] if 0 <= step < len(BAD_IMU_FAULTS)
                                  else None)
        plant = self.plant
        impulse = plant.contact_impulse
        if impulse is not None:
            plant.contact_impulse = None     # felt once, at the step after the touchdown
        # The exact state on the truth's grid, and on every step until the peer has answered
        # one (its first places home): nothing else of the autopilot's reads it on this rung.
        self._truthless = self._answered and (self.k - (self.armed_k or 0)) % self.truth_every
        return self.sensing.frames(self.k, time_usec, plant.state, dist,
                                   b"" if self._truthless else self._truth_state(time_usec),
                                   impulse)

    def _disturbance(self, ts: float):
        """``disturbance(ts)``, evaluated once for a scenario time: the one kept if it is at
        ``ts`` (a function of the time, so the same inputs)."""
        if ts == self._dist_ts:
            return self._dist
        dist = self.disturbance(ts)
        self._dist_ts, self._dist = ts, dist
        return dist

    def _truth_state(self, time_usec: int) -> bytes:
        """The imu rung's HIL_STATE_QUATERNION: the exact state (or, as a testing aid, a wrong
        one once armed)."""
        return self._state_frame(time_usec, _CORRUPT_NOISE
                                 if self.corrupt_truth and self.scenario_time() >= 0.0
                                 else _NO_NOISE)

    def _resend_frame(self, frame, time_usec: int):
        """What the watchdog resends: the step's datagram as it was, but on the imu rung with
        the truth put in (before HIL_SENSOR, the last frame) when it had none and the peer has
        not answered since it was adopted: a restarted autopilot places home from it."""
        if not self._truthless or self._answered:
            return frame
        self._truthless = False
        state = self._truth_state(time_usec)
        if frame.__class__ is tuple:
            return frame[:-1] + (state, frame[-1])
        sensor = split_frames(frame)[-1]
        return frame[:-len(sensor)] + state + sensor

    def _truth_on_grid(self, time_usec: int, dist) -> None:
        """TRUTH every ``truth_every`` steps and SIM_STATE every SIM_STATE_EVERY, counted from
        the arming step (from 0 before it)."""
        phase = self.k - (self.armed_k or 0)
        if phase % self.truth_every == 0:
            self._send_truth(time_usec, dist, phase % SIM_STATE_EVERY == 0)

    def _send_truth(self, time_usec: int, dist, with_sim_state: bool) -> None:
        s = self.plant.state
        data = truth_array(s, dist, self.scenario_time()) + _TRUTH_PADDING
        self._send_message(self.mav.debug_float_array_encode(time_usec, _TRUTH_NAME, TRUTH_ARRAY_ID,
                                                             data))
        if not with_sim_state:
            return
        roll, pitch, yaw = frames.euler_enu_flu_to_ned_frd(s[6], s[7], s[8])
        q = frames.euler_to_quat(roll, pitch, yaw)
        n, e, d = frames.enu_to_ned(s[0], s[1], s[2])
        lat, lon, alt = frames.ned_to_geodetic(n, e, d, *self.home)
        vn, ve, vd = frames.enu_to_ned(s[3], s[4], s[5])
        msg = self.mav.sim_state_encode(q[0], q[1], q[2], q[3], roll, pitch, yaw, 0.0, 0.0, 0.0,
                                        s[9], -s[10], -s[11], lat, lon, alt, 0.0, 0.0, vn, ve, vd,
                                        int(round(lat * 1e7)), int(round(lon * 1e7)))
        self._send_message(msg)

    def _send_message(self, msg) -> None:
        """Pack ``msg`` with our identity and the next sequence number, and send it."""
        self._send(pack_message(msg, self.mav))
        self.mav.seq = (self.mav.seq + 1) & 0xFF

    def _receive(self, want_usec: int) -> bool:
        """Drain the socket; True once the answer to ``want_usec`` has been applied."""
        got = False
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except BlockingIOError:
                return got
            except OSError:
                return got
            got |= self._apply(data, addr, want_usec)

    def _apply(self, data: bytes, addr, want_usec: int) -> bool:
        """Handle one datagram; True if it was the answer to ``want_usec`` (then applied)."""
        fields = ACTUATORS.decode(data)
        if fields is None:
            msgs = self._parse(data)
            if msgs is None:
                return False
            self._adopt(addr)
            for msg in msgs:
                if msg.get_type() == "HIL_ACTUATOR_CONTROLS":
                    fields = (msg.time_usec, msg.flags, *msg.controls, msg.mode)
            if fields is None:
                return False
        elif addr != self.peer:
            self._adopt(addr)
        if fields[0] != want_usec and self.lockstep:
            return False       # the answer to an earlier (resent) state
        self._answered = True
        omega_max = self.plant.airframe.omega_max
        self.omega_cmd = [clamp_unit(fields[2]) * omega_max, clamp_unit(fields[3]) * omega_max,
                          clamp_unit(fields[4]) * omega_max, clamp_unit(fields[5]) * omega_max]
        if self.armed_k is None and fields[18] & ARMED_FLAG:
            self.armed_k = self.k
            if self.sensing is not None:
                self.sensing.restart_for_flight(self.k)
            self._say("armed: scenario time starts")
        return True

    def _parse(self, data: bytes):
        msgs = parse_datagram(data)
        if not msgs:
            self.stats.bad_datagrams += 1
            if self.stats.bad_datagrams in (1, 10, 100, 1000):
                self._say(f"ignored {self.stats.bad_datagrams} malformed datagram(s)")
            return None
        return msgs

    def _adopt(self, addr) -> None:
        if addr != self.peer:
            self.peer = addr
            self._answered = False
            self.stats.peers += 1
            self._say(f"autopilot at {addr[0]}:{addr[1]}")

    def _wait_answer(self, frame: bytes, time_usec: int) -> None:
        """Lockstep: wait until the answer to ``time_usec`` has been applied.

        The wait spins (polls without blocking, yielding the core between polls) for the budget
        the :class:`~dobc_sitl_shared.lockstep_wait.WaitPolicy` gives, then blocks in select()
        until the watchdog's deadline, resending the state at each. A spin sees the answer
        microseconds after it arrives, where a wake-up costs tens, but only while this process
        has its core to itself: the gaps between polls show when another task had it, and from
        them the policy makes the budget 0 while the core is contended.
        """
        recvfrom, clock, policy = self.sock.recvfrom, time.perf_counter, self.wait_policy
        start = last = clock()
        deadline = start + WATCHDOG_S
        budget = policy.budget(start, *self._last_spin)
        spin_until = start + budget if budget else 0.0
        lost = 0.0          # wall time of the gaps between polls in which another task ran
        while self.running:
            # The poll is written out here (not through _receive): the answer is on the
            # lockstep's critical path, and every microsecond of this loop delays noticing it.
            try:
                data, addr = recvfrom(2048)
            except OSError:     # BlockingIOError: nothing yet; others (ICMP refusals): the same
                now = clock()
                if spin_until:
                    if now - last > LONG_GAP_S:
                        lost += now - last
                    if now < spin_until:
                        last = now
                        sched_yield()   # a runnable process on this core goes first
                        continue
                    self._last_spin = (lost, now - start)   # the spin ran out: block
                    spin_until = 0.0
                if now >= deadline:
                    self.stats.resends += 1
                    if self.peer is not None and self.stats.resends in (1, 10, 100) \
                            or self.stats.resends % 1000 == 0:
                        self._say(f"no answer within {WATCHDOG_S * 1000:.0f} ms, resending "
                                  f"({self.stats.resends} resends so far)")
                    frame = self._resend_frame(frame, time_usec)
                    self._send(frame)
                    deadline = now + WATCHDOG_S
                    continue
                select.select([self.sock], [], [], deadline - now)
                continue
            if self._apply(data, addr, time_usec):
                # Whatever else arrived (a duplicate answer to a resend, a greeting) waits for
                # the next step's poll, which ignores answers to earlier states.
                if spin_until:
                    now = clock()
                    if now - last > LONG_GAP_S:
                        lost += now - last
                    self._last_spin = (lost, now - start)
                return

    # -- the loop ------------------------------------------------------------------------------
    def run(self, duration_s: float | None = None, status_every_s: float = 5.0) -> LinkStats:
        """Step until ``duration_s`` of simulation time (None: until stopped)."""
        plant = self.plant
        wall0 = time.perf_counter()
        ref_wall, ref_sim = wall0, plant.t
        next_status = wall0 + status_every_s
        dt_us = int(round(plant.dt * 1e6))
        k = int(round(plant.t / plant.dt))
        end_k = None if duration_s is None else int(round(duration_s / plant.dt))
        zero = plant.zero_input     # no disturbance (and still air) before arming
        delayed = self._delay_line if self.loop_delay_steps else None
        # The imu rung's work of a step that its batch does not carry, done once it has gone.
        after_send = None if self.sensing is None else self.sensing.after_send
        while self.running and (end_k is None or k < end_k):
            self.k = k
            time_usec = k * dt_us
            frame = self._step_frames(time_usec)
            if not (self.drop_every and k % self.drop_every == self.drop_every - 1):
                self._send(frame)
            # The rest of this step overlaps the autopilot's computation of its answer.
            if after_send is not None:
                after_send()
            ts = self.scenario_time()
            dist = (zero if ts < 0.0 else self._dist if ts == self._dist_ts
                    else self.disturbance(ts))
            if after_send is not None and self.armed_k is not None:
                # The next step's, for its batch (its scenario time is known once armed).
                self._disturbance((k + 1 - self.armed_k) * plant.dt)
            plant.prepare(dist)
            # Truth on the scenario clock's grid once armed, so two runs sample the same instants,
            # the arming step first of all. While disarmed, whether this is the arming step is
            # known only from the answer, so the truth then waits for it.
            armed = self.armed_k is not None
            if armed:
                self._truth_on_grid(time_usec, dist)
            if self.lockstep:
                self._wait_answer(frame, time_usec)
            else:
                self._receive(time_usec)
            if not armed:
                self._truth_on_grid(time_usec, dist)
            if delayed is None:
                plant.step(self.omega_cmd, dist)
            else:           # the answer of N steps ago; this one waits its turn
                delayed.append(self.omega_cmd)
                plant.step(delayed.popleft(), dist)
            k += 1
            self.stats.steps += 1
            now = time.perf_counter()
            if self.speed is not None:
                ahead = (plant.t - ref_sim) / self.speed - (now - ref_wall)
                if ahead > 0.001:
                    time.sleep(ahead)
                elif ahead < -0.1:
                    ref_wall, ref_sim = now, plant.t   # fell behind (e.g. waited for a peer)
            if now >= next_status:
                rtf = plant.t / max(1e-9, now - wall0)
                policy = self.wait_policy
                self._say(f"{rtf:6.1f}x real time, {self.stats.resends} resends, core busy in "
                          f"{policy.contended} of {policy.windows} wait windows")
                next_status = now + status_every_s
        return self.stats

    def close(self) -> None:
        self.sock.close()
