"""Flying the paper's missions from the ground station: arm, take off, mission or setpoints, land.

- ``waypoint``: the scenario's way-points become a MAVLink mission (take-off, way-points with hold
  times, land), uploaded in GLOBAL_RELATIVE_ALT about the scenario's home as QGroundControl does,
  then started with DO_SET_MODE AUTO.MISSION (as MAVSDK does). The flight ends when the vehicle
  has landed and disarmed after the last item.
- ``trajectory``: the spiral of eqs (27)-(29) streamed as SET_POSITION_TARGET_LOCAL_NED with
  velocity and acceleration feed-forward, in OFFBOARD mode; then AUTO.LAND.
- ``attitude``: climb with position setpoints, then SET_ATTITUDE_TARGET with thrust ignored (the
  autopilot holds the altitude) following the scenario's roll/pitch/yaw profiles; then AUTO.LAND.

Timing (docs/design.md, "Scripted flights do not depend on the ground station's timing"): the
reference starts 0.5 s of simulation time after the exact arming instant, which the simulator's
truth stream gives; setpoints are computed on a fixed grid of reference time and sent up to 0.5 s
of simulation time ahead (``LOOKAHEAD_S``), stamped with the time they are meant for, and the
autopilot holds each one until then. Mission mode is selected before arming. So a flight is the
same at any simulation speed and however late this program runs; a keep-alive goes out at least
every 0.1 s of wall time.
"""
from __future__ import annotations

import math
import sys
import time

from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import frames
from dobc_sitl_shared.controllers import CTRL_TYPE, controller_name
from dobc_sitl_shared.estimators import ESTIMATORS
from dobc_sitl_shared.observers import observer_name
from dobc_sitl_shared.protocol import LOCKSTEP_PARAM, rate_param
from dobc_sitl_shared.px4_modes import AutoSubMode, MainMode
from dobc_sitl_shared.signals import Profile

from .link import GcsLink, LinkError
from .mission_files import MissionItem, item_to_message
from .references import spiral

__all__ = ["fly_scenario", "mission_for", "wait_ready", "FlightResult"]

AUTO, OFFBOARD = MainMode.AUTO, MainMode.OFFBOARD
LOITER, MISSION, LAND = AutoSubMode.LOITER, AutoSubMode.MISSION, AutoSubMode.LAND
POSITION_MASK = 0        # position, velocity, acceleration, yaw all used; yaw rate ignored below
YAW_RATE_IGNORE = 2048
ATT_THRUST_IGNORE = 64
ATT_RATES_IGNORE = 1 | 2 | 4


class FlightResult:
    """What a flight did: whether it finished, its sim and wall time, and what it said."""

    def __init__(self):
        self.completed = False
        self.reason = ""
        self.sim_time_s = 0.0
        self.wall_time_s = 0.0
        self.reached = []
        self.t0_sim_s = 0.0
        self.t0_wall_s = None      # wall clock at arming
        self.flight_wall_s = 0.0   # wall time from arming to the end (no start-up)
        self.observer = None       # what the autopilot reports flying (DOB_OBSERVER)
        self.controller = None     # and its controller (CTRL_TYPE), read after the params
        self.lockstep = None       # offboard flights: "held", or "broken" (not the scripted one)
        self.uid = None            # the autopilot's AUTOPILOT_VERSION.uid


def mission_for(scenario) -> list[MissionItem]:
    """The way-point scenario as mission items (global relative altitude about its home)."""
    ref = scenario.reference
    home = (scenario.home["lat_deg"], scenario.home["lon_deg"], scenario.home["alt_m"])
    frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    items = [MissionItem(seq=0, frame=frame, command=mavlink.MAV_CMD_NAV_TAKEOFF,
                         x=home[0], y=home[1], z=float(ref["takeoff_alt_m"]), current=1)]
    for wp in ref["waypoints"]:
        e, n, u = wp["enu_m"]
        lat, lon, _ = frames.ned_to_geodetic(n, e, 0.0, *home)
        items.append(MissionItem(seq=len(items), frame=frame, command=mavlink.MAV_CMD_NAV_WAYPOINT,
                                 param1=float(wp.get("hold_s", 0.0)),
                                 param2=float(wp.get("acceptance_m", 0.5)),
                                 x=lat, y=lon, z=float(u)))
    if ref.get("land", True):
        last = items[-1]
        items.append(MissionItem(seq=len(items), frame=frame, command=mavlink.MAV_CMD_NAV_LAND,
                                 x=last.x, y=last.y, z=0.0))
    return items


class _Progress:
    """One status line: a carriage-return line on a terminal, a line every 10 s otherwise."""

    def __init__(self, total_s: float, label: str, stream=sys.stderr, quiet: bool = False):
        self.total, self.label, self.stream, self.quiet = total_s, label, stream, quiet
        self.tty = stream.isatty()
        self.next_wall = 0.0
        self.last = (None, 0.0)

    def show(self, t_s: float, extra: str = "") -> None:
        if self.quiet:
            return
        now = time.monotonic()
        if now < self.next_wall:
            return
        self.next_wall = now + (0.2 if self.tty else 10.0)
        frac = min(1.0, max(0.0, t_s / self.total))
        bar = "#" * int(frac * 30)
        # Speed over the last interval shown (simulation seconds per wall second).
        last_t, last_wall = self.last
        self.last = (t_s, now)
        speed = "    -" if last_t is None or t_s < last_t else \
            f"{(t_s - last_t) / max(1e-6, now - last_wall):5.1f}"
        line = f"{self.label} [{bar:<30}] {max(0.0, t_s):6.1f}/{self.total:.0f} s {speed}x {extra}"
        if self.tty:
            self.stream.write("\r" + line[:120].ljust(120))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()


def identify(link: GcsLink, expect_uid: int | None = None) -> tuple[str, int]:
    """``(observer, uid)`` of the autopilot on ``link``, read over MAVLink.

    ``expect_uid``: the token of the SITL this program spawned; an autopilot reporting another
    uid is someone else's (its datagrams reach our port), and the flight is refused.
    """
    uid = link.autopilot_version().uid
    if expect_uid is not None and uid != expect_uid:
        raise LinkError(f"the autopilot on {link.url} reports uid {uid}, not {expect_uid}, the "
                        "token of the SITL this program spawned: another autopilot's messages "
                        "reach this port; not flying")
    number = link.param_get("DOB_OBSERVER")
    try:
        return observer_name(number), uid
    except ValueError as exc:
        raise LinkError(f"the autopilot's {exc}") from None


def flown_controller(link: GcsLink) -> str:
    """The controller the autopilot on ``link`` reports (``CTRL_TYPE``, read over MAVLink)."""
    try:
        return controller_name(link.param_get(CTRL_TYPE))
    except ValueError as exc:
        raise LinkError(f"the autopilot's {exc}") from None


def wait_ready(link: GcsLink, timeout: float) -> None:
    """Wait for a heartbeat and for the pre-arm checks to pass (SYS_STATUS pre-arm bit)."""
    link.wait_heartbeat(timeout)
    prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    link.wait_for(lambda m: m.get_type() == "SYS_STATUS" and m.onboard_control_sensors_health
                  & prearm, timeout, "the pre-arm checks to pass (SYS_STATUS)")


# What a scripted flight needs at full rate is what the metrics read (targets, truth, estimate,
# rotor commands); the displays' streams are slowed so that the ground station's share of the two
# cores stays small at high speed-ups. Intervals in us of simulation time.
REFERENCE_LEAD_S = 0.5   # reference start after arming, sim time; below the 1 s extrapolation limit
LOOKAHEAD_S = 0.5        # setpoints are sent this far ahead of the simulation time they are for
HOLD_LEAD_S = 0.05       # before arming, the lockstep holds the simulation this far ahead of it

FLIGHT_RATES_US = {
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 100_000,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: -1,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 100_000,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 200_000,
}


# What an identification reads at the scenario's ``log_rate_hz`` (docs/frequency.md): the
# estimate, the attitude target the controller tracked, the rotor commands. The simulator sends
# its TRUTH at that rate itself.
FULL_RATE_STREAMS = (
    mavlink.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_TARGET,
    mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS,
)


def _set_rates(link, log_rate_hz: float | None = None) -> None:
    for msgid, interval in FLIGHT_RATES_US.items():
        link.set_message_interval(msgid, interval)
    if log_rate_hz is not None:
        for msgid in FULL_RATE_STREAMS:
            link.set_message_interval(msgid, round(1e6 / log_rate_hz))


class _Disarmed(Exception):
    """The vehicle disarmed while a scripted stream was flying it (a failsafe landed it): the
    flight's result, with the autopilot's reason."""


def _failsafe_text(link) -> str:
    """The newest "Failsafe: ..." STATUSTEXT (whole: the link joins a long text's chunks), or ''."""
    return next((t for t in reversed(link.texts) if t.startswith("Failsafe:")), "")


def _check_armed(link, armed_wall: float | None) -> None:
    """Raise :class:`_Disarmed` if a heartbeat since ``armed_wall`` says disarmed."""
    if armed_wall is not None and link.disarmed_since(armed_wall):
        why = _failsafe_text(link)
        raise _Disarmed("the vehicle disarmed during the scripted flight"
                        + (f" ({why})" if why else ""))


def _stream_until(link, start, end, send, period_s, progress, label_fn, wall_timeout,
                  then_more: bool = False, armed_wall: float | None = None,
                  first_text: int | None = None):
    """Stream ``send(t)`` for the grid t = start + n period_s up to ``end``, ahead of time.

    Each setpoint is sent up to ``LOOKAHEAD_S`` of simulation time before the time it is meant
    for, stamped with that time; the autopilot holds it until then, and with the offboard
    lockstep on (:func:`_start_scripted`) it holds the simulation until the setpoint of each step
    has arrived. So the vehicle sees the same setpoints at the same simulation times whatever
    the speed of the simulation and however late this program runs. The newest one is resent
    every 0.1 s of wall time, so a slow simulation does not look like a lost stream.

    With ``then_more`` (another stream follows on at ``end``) the grid stops before ``end`` and
    this returns once its last setpoint is sent, so that the next stream's first setpoint goes
    out ahead of time too. Otherwise the grid includes ``end``, and this returns once the
    autopilot has answered the state at ``end`` and waits, held by the lockstep, for what comes
    next (a landing then starts in the step after ``end``, however late it is commanded).

    ``armed_wall``: the wall time the vehicle was armed at; a heartbeat since then saying
    disarmed (a failsafe landed it, and the lockstep ended with the flight) raises
    :class:`_Disarmed` instead of streaming on. ``first_text``: the index of the flight's first
    STATUSTEXT in ``link.texts`` (:func:`_wait_clock`).
    """
    n = 0
    last = None
    last_wall = time.monotonic()
    deadline = last_wall + wall_timeout
    stop = end - 1e-9 if then_more else end + 1e-9      # the grid's last point: before, or at end
    while True:
        link.pump(timeout=0.005)
        _check_armed(link, armed_wall)
        t = link.sim_time_s()
        now = time.monotonic()
        while True:
            g = start + n * period_s
            if g >= stop or g > t + LOOKAHEAD_S:
                break
            send(g)
            last, last_wall, n = g, now, n + 1
        if g >= stop:     # g: the first grid time not sent; the stream has gone out
            if not then_more:
                _wait_clock(link, end, max(30.0, deadline - now), armed_wall, first_text)
            return
        if now - last_wall > 0.1:
            # Keep-alive: the newest setpoint again (the autopilot replaces a queued one of the
            # same time), or this stream's first one, which is then queued for its time.
            send(last if last is not None else start)
            last_wall = now
        progress.show(t, label_fn(t))
        if now > deadline:
            raise LinkError(f"flight did not finish within {wall_timeout:.0f} s of wall time")


LANDING_LIMIT_S = 60.0
"""Simulation time a scripted flight's landing may take before the flight counts as failed: a
landing from the scripts' end points takes seconds; a vehicle that hovers above its descending
reference (backstepping's altitude law has no integral action: a thrust coefficient 30 % above
the model holds it about a metre up) never lands, and would otherwise be waited for until the
wall-clock timeout."""


def _land_and_wait(link, progress, total_s, wall_timeout) -> str:
    """Land and wait for the disarm; '' once landed, else why not (a flight result: the flight's
    metrics still count, and the flight is not completed)."""
    link.set_mode(AUTO, LAND)
    since = time.monotonic()
    since_sim = link.sim_time_s()
    deadline = since + wall_timeout
    while not link.disarmed_since(since):
        link.pump(timeout=0.05)
        now = link.sim_time_s()
        progress.show(now, "landing")
        if now > since_sim + LANDING_LIMIT_S:
            link.set_mode(AUTO, LOITER)      # left hovering where it is, as a pilot would
            return (f"the vehicle did not land within {LANDING_LIMIT_S:.0f} s of simulation "
                    "time of the landing command")
        if time.monotonic() > deadline:
            raise LinkError("the vehicle did not land and disarm in time")
    return ""


def fly_scenario(link: GcsLink, scenario, quiet: bool = False, wall_timeout: float = 1800.0,
                 ready_timeout: float = 30.0, expect_uid: int | None = None,
                 params: dict | None = None) -> FlightResult:
    """Fly ``scenario`` (a loaded :class:`dobc_sitl_shared.config.Scenario`) to its end.

    ``expect_uid``: refuse to fly unless the autopilot reports this AUTOPILOT_VERSION.uid (the
    token of a spawned SITL, :func:`identify`). ``params``: autopilot parameters ``{NAME:
    value}`` set over MAVLink (PARAM_SET, checked against the echo) before arming, in the order
    given, as a ground station would (a refused one raises :class:`LinkError`). The scenario's
    ``estimator`` is set first as ``EST_TYPE`` (an ``EST_TYPE`` in ``params`` overrides it), and
    the pre-arm checks are awaited after the parameters: an estimator must be chosen before the
    imu rung's can pass.
    """
    result = FlightResult()
    wall0 = time.monotonic()
    if link.heartbeat is None:          # (run_flight waits for a spawned one's first itself)
        link.wait_heartbeat(ready_timeout)
    result.observer, result.uid = identify(link, expect_uid)
    for name, value in ({"EST_TYPE": ESTIMATORS.index(scenario.estimator)} | (params or {})).items():
        link.param_set(name, value)
    result.controller = flown_controller(link)      # after the params: they may set CTRL_TYPE
    wait_ready(link, ready_timeout)
    # The metrics need every sample: lift this link's budget for the flight (docs/protocol.md,
    # "Link budgets"), and set it back after, for whoever uses the link next.
    budget = rate_param(link.autopilot_link)
    previous = link.param_get(budget)
    link.param_set(budget, 0)
    _set_rates(link, scenario.log_rate_hz)
    progress = _Progress(scenario.duration_s, scenario.name, quiet=quiet)
    kind = scenario.kind
    try:
        if kind == "waypoint":
            _fly_mission(link, scenario, progress, result, wall_timeout)
        elif kind == "trajectory":
            _fly_trajectory(link, scenario, progress, result, wall_timeout)
        else:
            _fly_attitude(link, scenario, progress, result, wall_timeout)
    finally:
        progress.done()
    result.sim_time_s = link.sim_time_s() - result.t0_sim_s
    _drain(link)
    link.param_set(budget, previous)
    result.wall_time_s = time.monotonic() - wall0
    if result.t0_wall_s is not None:
        result.flight_wall_s = time.monotonic() - result.t0_wall_s
    result.reached = list(link.reached)
    return result


DRAIN_SIM_S = 0.05   # after the end: the autopilot's paced telemetry left is at most 16 steps
DRAIN_WALL_S = 1.0   # a vehicle whose clock stopped (or a real one, slower) ends the wait


def _drain(link) -> None:
    """Take what the autopilot still sends about the flight after the end was seen.

    The disarm heartbeat goes out at once, while the telemetry sampled in the last steps before
    it leaves the autopilot's paced outbox over the next steps (``autopilot/services/router.py``).
    A ground station stopping at the heartbeat would keep or lose those last samples depending on
    its timing, and two runs would log different flights' ends (seen: 7 of 13 300 DEBUG_FLOAT_ARRAYs
    fewer, and rms errors 1e-4 apart). Messages arrive in the order they were sent, so everything
    sampled before the end has arrived once the stream's simulation time is ``DRAIN_SIM_S`` past it.
    """
    until = link.sim_time_s() + DRAIN_SIM_S
    deadline = time.monotonic() + DRAIN_WALL_S
    while link.sim_time_s() < until and time.monotonic() < deadline:
        link.pump(timeout=0.01)


def _fly_mission(link, scenario, progress, result, wall_timeout) -> None:
    items = mission_for(scenario)
    link.mission_upload([item_to_message(i) for i in items])
    link.reached.clear()
    link.mission_current = None
    # Mission mode first, then arm: the mission then starts at the arming instant itself, as the
    # scenario's disturbances do, and the flight does not depend on the ground station's latency.
    link.set_mode(AUTO, MISSION)
    before = link.sim_time_s()
    link.arm()
    armed_wall = time.monotonic()
    result.t0_sim_s = _armed_instant(link, before)
    result.t0_wall_s = time.monotonic()
    deadline = time.monotonic() + wall_timeout
    n = len(items)
    while True:
        link.pump(timeout=0.05)
        done_items = len(link.reached)
        t = link.sim_time_s() - result.t0_sim_s
        progress.show(t, f"item {min(done_items + 1, n)}/{n}")
        if link.disarmed_since(armed_wall):
            in_order = link.reached == sorted(set(link.reached)) and set(link.reached) <= set(range(n))
            if done_items >= n or (in_order and _completed_after_all(link, n)):
                result.completed = in_order
                result.reason = "" if in_order else f"items reached out of order: {link.reached}"
            else:
                result.reason = f"disarmed after {done_items} of {n} items"
            return
        if t > 3.0 * scenario.duration_s + 60.0 or time.monotonic() > deadline:
            result.reason = f"mission not finished after {t:.0f} s of simulation time"
            return


MISSION_CURRENT_WAIT = 3   # streamed MISSION_CURRENTs to wait for after the disarm


def _completed_after_all(link, n: int, wall_s: float = 10.0) -> bool:
    """Whether a mission of ``n`` items completed, by MISSION_CURRENT (state COMPLETE, seq n).

    For a link that lost MISSION_ITEM_REACHEDs (each is sent once): MISSION_CURRENT is streamed
    (1 Hz of simulation time) and sent at completion, so one of the next few says it, lossy
    link or not.
    """
    deadline = time.monotonic() + wall_s
    seen = 0
    last = None
    while True:
        current = link.mission_current
        if current is not None and current.mission_state == mavlink.MISSION_STATE_COMPLETE \
                and current.seq == current.total == n:
            return True
        if current is not last and current is not None:
            seen += 1
            last = current
        if seen > MISSION_CURRENT_WAIT or time.monotonic() > deadline:
            return False
        link.pump(timeout=0.05)


def _grid_after(armed_at: float, t0: float, period_s: float) -> float:
    """The first time at or after arming on the grid t0 + n period_s (n may be negative): where
    a stream that starts at ``t0`` begins, so that its setpoints cover every step from arming."""
    return t0 - math.floor((t0 - armed_at) / period_s + 1e-9) * period_s


def _on_ms_grid(t_s: float) -> float:
    """``t_s`` rounded to the whole millisecond of the stamps, exactly representable as such."""
    return round(t_s * 1000.0) / 1000.0


def _reference_time(t_sim: float, t0: float) -> float:
    """``t_sim - t0`` on the whole-millisecond grid of the stamps, exactly.

    A float difference would put a reference step exactly on a grid point on either side of it,
    depending on the start time, and two flights of the same scenario apart.
    """
    return _on_ms_grid(t_sim - t0)


def _position_sender(link, t0_ref, fn):
    """Position setpoints of ``fn(tau)`` (ENU) stamped ``t``, tau = ``t`` minus ``t0_ref[0]``.

    Before the reference starts (or while its start is unknown): the start point, at rest.
    """
    mav = link.conn.mav
    zero = (0.0, 0.0, 0.0)

    def send(t_sim):
        t0 = t0_ref[0]
        if t0 is None or t_sim < t0:
            (x, y, z), (vx, vy, vz), (ax, ay, az) = fn(0.0)[0], zero, zero
        else:
            (x, y, z), (vx, vy, vz), (ax, ay, az) = fn(_reference_time(t_sim, t0))
        n, e, d = frames.enu_to_ned(x, y, z)
        vn, ve, vd = frames.enu_to_ned(vx, vy, vz)
        an, ae, ad = frames.enu_to_ned(ax, ay, az)
        mav.set_position_target_local_ned_send(int(round(t_sim * 1000)), 1, 1,
                                               mavlink.MAV_FRAME_LOCAL_NED,
                                               POSITION_MASK | YAW_RATE_IGNORE,
                                               n, e, d, vn, ve, vd, an, ae, ad, math.pi / 2, 0.0)
    return send


def _armed_instant(link, not_before: float, wait_s: float = 30.0) -> float:
    """Simulation time of the arming just commanded (a mission flight's start).

    Exact from a SITL's truth stream (every 20 ms of simulation time), which carries the scenario
    time the simulator started at arming; else, once the simulation has run 0.2 s further without
    it (or if its scenario clock started before ``not_before``, the newest simulation time seen
    before arming), the newest simulation time seen.
    """
    deadline = time.monotonic() + wait_s
    sim_limit = max(not_before, link.sim_time_s()) + 0.2
    while link.armed_at_sim_s is None and time.monotonic() < deadline \
            and link.sim_time_s() < sim_limit:
        link.recv(timeout=0.01)
    armed_at = link.armed_at_sim_s
    if armed_at is not None and armed_at >= not_before:
        return armed_at
    if armed_at is not None:
        print("gcs: the simulator's scenario clock started at an earlier arming; timing this flight "
              "from the ground station's clock (restart the simulator for exact timing)",
              file=sys.stderr)
    return link.sim_time_s()


def _wait_clock(link, t_s: float, wall_timeout: float = 30.0,
                armed_wall: float | None = None, first_text: int | None = None) -> None:
    """Wait until the autopilot's clock (TIMESYNC) reads ``t_s``, where the lockstep holds it
    (``armed_wall``: as :func:`_stream_until`)."""
    want_us = round(t_s * 1e6)
    deadline = time.monotonic() + wall_timeout
    while True:
        now_us = link.timesync()
        if now_us == want_us:
            return
        _check_armed(link, armed_wall)
        if now_us > want_us:
            if armed_wall is not None and _failsafe_since(link, first_text):
                _await_failsafe_end(link, armed_wall, deadline)
            raise LinkError(f"the autopilot ran past t = {t_s:.3f} s (at {now_us * 1e-6:.3f} s): "
                            "the offboard lockstep did not hold it")
        if time.monotonic() > deadline:
            raise LinkError(f"the autopilot did not reach t = {t_s:.3f} s within "
                            f"{wall_timeout:.0f} s (at {now_us * 1e-6:.3f} s)")
        link.pump(timeout=0.002)


def _await_failsafe_end(link, armed_wall: float, deadline: float) -> None:
    """A failsafe took the vehicle out of the scripted flight (out of OFFBOARD, where alone the
    lockstep holds the simulation): its landing ends the flight, as one during the stream does
    (:func:`_check_armed` raises :class:`_Disarmed` with its reason once the vehicle has
    disarmed). Raises that, or :class:`_Disarmed` saying it had not disarmed
    :data:`LANDING_LIMIT_S` of simulation time later (a failsafe that holds)."""
    since_sim = link.sim_time_s()
    while time.monotonic() < deadline and link.sim_time_s() < since_sim + LANDING_LIMIT_S:
        _check_armed(link, armed_wall)
        link.pump(timeout=0.01)
    raise _Disarmed(f"a failsafe ended the scripted flight, and the vehicle had not disarmed "
                    f"{LANDING_LIMIT_S:.0f} s later ({_failsafe_text(link)})")


def _failsafe_ended(link, first_text: int, armed_wall: float, wall_timeout: float) -> None:
    """After a stream that ran to its end: if a failsafe fired since the text ``first_text``
    (the flight's first), the flight is the failsafe's (:func:`_await_failsafe_end`). The
    stream's end alone does not show it: with the vehicle out of OFFBOARD the clock runs on,
    and the ground station may read it at the stream's very end on its way past."""
    if _failsafe_since(link, first_text):
        _await_failsafe_end(link, armed_wall, time.monotonic() + wall_timeout)


def _failsafe_since(link, first_text: int | None) -> bool:
    """Has a failsafe taken the vehicle out of OFFBOARD since the text ``first_text`` (the
    flight's first; None: no flight, nothing to look at)?"""
    return first_text is not None and any(_took_over(t) for t in link.texts[first_text:])


def _took_over(text: str) -> bool:
    """Is ``text`` a failsafe's that took the vehicle out of OFFBOARD (land, return, hold,
    terminate; not ``warn``, after which it flies on as scripted)?"""
    return text.startswith("Failsafe:") and not text.endswith(": warn")


def _start_scripted(link, send) -> float:
    """OFFBOARD with the offboard lockstep on, armed at a step this program chose.

    PX4 needs a setpoint stream before OFFBOARD: ``send`` (the stream's start point, at rest)
    first, on arrival. Then ``COM_OF_LOCKSTEP`` 1: the autopilot answers a state only once it
    holds a setpoint stamped at or after it. One setpoint stamped ``hold`` lets the simulation run
    to ``hold`` and stop there; the arming command, sent once TIMESYNC says the autopilot is
    there, takes effect in the very next step. Returns that arming instant, s.
    """
    for _ in range(5):
        send(link.sim_time_s())
        link.recv(timeout=0.02)
    link.set_mode(OFFBOARD)
    link.param_set(LOCKSTEP_PARAM, 1)
    hold = _on_ms_grid(link.timesync() * 1e-6 + HOLD_LEAD_S)
    send(hold)
    _wait_clock(link, hold)
    send(hold)      # again: arming in OFFBOARD wants a setpoint heard within the last second
    link.arm()
    return _on_ms_grid(hold + 0.001)


def _lockstep_report(link, result) -> None:
    """A flight whose lockstep broke is not the scripted one: say so (the autopilot did)."""
    broken = [t for t in link.texts if t.startswith("Offboard lockstep broken")]
    result.lockstep = "broken" if broken else "held"
    if broken:
        result.completed = False
        result.reason = f"not the scripted flight: {broken[0]}"


def _fly_trajectory(link, scenario, progress, result, wall_timeout) -> None:
    period = 1.0 / float(scenario.reference.get("setpoint_rate_hz", 50.0))
    t0 = [None]
    send = _position_sender(link, t0, spiral)
    first_text = len(link.texts)
    armed_at = _start_scripted(link, send)
    armed_wall = time.monotonic()
    t0[0] = result.t0_sim_s = _on_ms_grid(armed_at + REFERENCE_LEAD_S)
    result.t0_wall_s = time.monotonic()
    duration = scenario.duration_s

    def label(t):
        tau = t - t0[0]
        radius = (tau - 20.0) / 2.0 if 20.0 < tau < 80.0 else (140.0 - tau) / 2.0 \
            if 80.0 <= tau < 140.0 else 0.0      # eqs (27), (28)
        return f"spiral r={radius:4.1f} m"

    try:
        _stream_until(link, _grid_after(armed_at, t0[0], period), t0[0] + duration, send,
                      period, _Shifted(progress, t0), label, wall_timeout, armed_wall=armed_wall,
                      first_text=first_text)
        _failsafe_ended(link, first_text, armed_wall, wall_timeout)
    except _Disarmed as exc:
        result.reason = str(exc)
    else:
        result.reason = _land_and_wait(link, _Shifted(progress, t0), duration, wall_timeout)
    result.completed = not result.reason
    _lockstep_report(link, result)


class _Shifted:
    """Progress in reference time (from the start of the flight)."""

    def __init__(self, progress, t0):
        self.progress, self.t0 = progress, t0

    def show(self, t, extra=""):
        self.progress.show(t - (self.t0[0] or 0.0), extra)


def _fly_attitude(link, scenario, progress, result, wall_timeout) -> None:
    ref = scenario.reference
    path = scenario.path
    profiles = [Profile.from_config(ref.get(axis, []), path, f"reference.{axis}")
                for axis in ("roll", "pitch", "yaw")]
    climb_alt, climb_s = float(ref["climb_alt_m"]), float(ref["climb_s"])
    t0 = [None]
    climb = _position_sender(link, t0, lambda tau: ((0.0, 0.0, climb_alt * min(1.0, tau / 3.0)),
                                                    (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    mav = link.conn.mav

    def attitude(t_sim):
        tau = _reference_time(t_sim, t0[0])
        roll_e, pitch_e, yaw_e = (p(tau) for p in profiles)
        q = frames.euler_to_quat(*frames.euler_enu_flu_to_ned_frd(roll_e, pitch_e, yaw_e))
        mav.set_attitude_target_send(int(round(t_sim * 1000)), 1, 1,
                                     ATT_THRUST_IGNORE | ATT_RATES_IGNORE, list(q), 0.0, 0.0, 0.0,
                                     math.nan)

    first_text = len(link.texts)
    armed_at = _start_scripted(link, climb)
    armed_wall = time.monotonic()
    t0[0] = result.t0_sim_s = _on_ms_grid(armed_at + REFERENCE_LEAD_S)
    result.t0_wall_s = time.monotonic()
    shifted = _Shifted(progress, t0)
    # 50 Hz unless the scenario asks for more (an identification sweeps beyond 25 Hz).
    period = 1.0 / float(ref.get("setpoint_rate_hz", 50.0))
    try:
        _stream_until(link, _grid_after(armed_at, t0[0], 0.02), t0[0] + climb_s, climb, 0.02,
                      shifted, lambda t: "climb", wall_timeout, then_more=True,
                      armed_wall=armed_wall)
        _stream_until(link, t0[0] + climb_s, t0[0] + scenario.duration_s, attitude, period,
                      shifted, lambda t: "attitude", wall_timeout, armed_wall=armed_wall,
                      first_text=first_text)
        _failsafe_ended(link, first_text, armed_wall, wall_timeout)
    except _Disarmed as exc:
        result.reason = str(exc)
    else:
        result.reason = _land_and_wait(link, shifted, scenario.duration_s, wall_timeout)
    result.completed = not result.reason
    _lockstep_report(link, result)
