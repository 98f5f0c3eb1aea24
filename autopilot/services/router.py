"""One object that owns the ground-station services and routes messages to them.

The daemon owns the sockets; it calls :meth:`Router.handle` with every decoded message from a
ground station and :meth:`Router.poll` once per control step, always passing simulation time
(telemetry rates, timestamps) and wall time (heartbeat, protocol timeouts) explicitly.

Addressing, as the MAVLink guide says: messages from any system other than ours are accepted
(our own system id is an echo of our own traffic); a message with target fields is for us when
``target_system`` is ours or 0 (broadcast) and ``target_component`` is ours or 0, and for
mission messages also MAV_COMP_ID_MISSIONPLANNER (190), which some ground stations address the
mission manager as (PX4 accepts it too). Anything else is someone else's and is ignored
silently; answers go to the sender's system and component.
"""
from __future__ import annotations

from collections import deque
from importlib import metadata
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.parameters import ParameterTable
from autopilot.services.commands import CommandService
from autopilot.services.heartbeat import Heartbeat
from autopilot.services.mission_protocol import MissionProtocol
from autopilot.services.offboard import OffboardService
from autopilot.services.params import ParamService
from autopilot.services.signing_report import SigningReport
from autopilot.services.statustext import StatusText
from autopilot.services.telemetry import MessageBuilders, Telemetry
from autopilot.services.timesync import TimeSync
from autopilot.services.vehicle_api import Vehicle

__all__ = ["Router"]

# Telemetry leaves at most this many messages a control step, the rest in the next steps: the
# streams fall due together (every 20 ms four of them), and packing and sending four messages to
# two links in one step would delay the next HIL state. The messages keep the time they were
# sampled at; a backlog beyond OUTBOX_FLUSH_AT (streams asked for at kHz rates) goes out at once,
# and so does any backlog ahead of a service's answer (Router._send_in_order), to keep the order.
OUTBOX_PER_STEP = 1
OUTBOX_FLUSH_AT = 16


def _package_version() -> tuple[int, int, int]:
    """``(major, minor, patch)`` of the installed project, (0, 0, 0) when run from a bare tree."""
    try:
        parts = metadata.version("dobc-sitl").split(".")[:3]
        return tuple(int(p) if p.isdigit() else 0 for p in parts + ["0"] * (3 - len(parts)))
    except metadata.PackageNotFoundError:
        return (0, 0, 0)


class Router:
    """The ground-station side of the autopilot.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle the services act on.
    send : callable
        ``send(msg)`` with a pymavlink message object: the daemon packs it with our system and
        component ids and transmits it to every ground-station link (replies, heartbeats).
    send_stream : callable, optional
        The same for telemetry samples, which each link may thin to its budget; default ``send``.
    params : ParameterTable
        The parameters served.
    sysid, compid : int
        Our MAVLink system and component ids.
    uid : int
        AUTOPILOT_VERSION.uid (tell instances apart, e.g. the instance number).
    signing_report : SigningReport, optional
        With signed links (``--signing-key``): its count goes into SYS_STATUS errors_count1 and
        its texts out through :attr:`statustext`.

    Attributes
    ----------
    mission : MissionProtocol
        The navigator reports progress here (``on_current``, ``on_reached``, ``on_complete``).
    statustext : StatusText
        For other parts that want to tell the ground station something.
    heartbeat, params, telemetry, commands, offboard, timesync
        The other services.
    """

    def __init__(self, vehicle: Vehicle, send: Callable[[mavlink.MAVLink_message], None],
                 params: ParameterTable, *, sysid: int = 1, compid: int = 1, uid: int = 0,
                 send_stream: Callable[[mavlink.MAVLink_message], None] | None = None,
                 signing_report: SigningReport | None = None):
        self.sysid, self.compid = sysid, compid
        self._vehicle = vehicle
        self._was_armed = False
        self._last_poll_us = -1
        self._send = send
        self._send_stream = send if send_stream is None else send_stream
        self._outbox = deque()
        ordered = self._send_in_order
        self.statustext = StatusText(ordered)
        self.heartbeat = Heartbeat(vehicle, ordered)
        self.params = ParamService(params, ordered, self.statustext)
        self.mission = MissionProtocol(vehicle, ordered, self.statustext)
        builders = MessageBuilders(vehicle, _package_version(), uid).builders()
        builders[mavlink.MAVLINK_MSG_ID_MISSION_CURRENT] = (
            lambda now_sim_us: self.mission.mission_current_message())
        self.signing_report = signing_report
        if signing_report is not None:
            # Signed links: rejections are counted in SYS_STATUS and told in STATUSTEXTs.
            signing_report.statustext = self.statustext
            sys_status = mavlink.MAVLINK_MSG_ID_SYS_STATUS
            builders[sys_status] = signing_report.counted(builders[sys_status])
        self.telemetry = Telemetry(self._outbox.append, builders)
        self.commands = CommandService(vehicle, ordered, self.statustext, self.telemetry,
                                       self.mission)
        self.offboard = OffboardService(vehicle, self.statustext)
        self.timesync = TimeSync(ordered)
        components = frozenset({0, compid})
        mission_components = components | {mavlink.MAV_COMP_ID_MISSIONPLANNER}
        self._routes = {}
        for service in (self.params, self.mission, self.commands, self.offboard, self.timesync):
            accepted = mission_components if service is self.mission else components
            for kind in service.HANDLED:
                self._routes[kind] = (service.handle, accepted)

    def handle(self, msg: mavlink.MAVLink_message, now_sim_us: int, now_wall_s: float) -> None:
        """Route one decoded message from a ground station to its service (or ignore it).

        Parameters
        ----------
        msg : pymavlink message
            As decoded by pymavlink (bad-CRC frames arrive as BAD_DATA and are ignored).
        now_sim_us : int
            Simulation time, us.
        now_wall_s : float
            Wall time, s (any monotonic origin).
        """
        route = self._routes.get(msg.get_type())
        if route is None or msg.get_srcSystem() == self.sysid:
            return
        handler, components = route
        # Messages without target fields (TIMESYNC) are for everyone.
        if getattr(msg, "target_system", 0) not in (0, self.sysid) \
                or getattr(msg, "target_component", 0) not in components:
            return
        handler(msg, now_sim_us, now_wall_s)

    def _send_in_order(self, msg: mavlink.MAVLink_message) -> None:
        """Send a service's message now, after any telemetry still queued.

        Pacing delays telemetry but never reorders what leaves: a ground station that sees a
        PARAM_VALUE echo (or a COMMAND_ACK, a STATUSTEXT) has already seen every stream sample
        taken before it.
        """
        outbox = self._outbox
        while outbox:
            self._send_stream(outbox.popleft())
        self._send(msg)

    def poll(self, now_sim_us: int, now_wall_s: float) -> None:
        """Periodic work, once per control step: heartbeat, telemetry, param stream, timeouts."""
        self.heartbeat.poll(now_wall_s)
        new_step = now_sim_us != self._last_poll_us
        if not self._vehicle.armed:
            self._was_armed = False
        elif not self._was_armed and new_step:
            # The first step flown armed (a poll between steps, with the old time, waits for it;
            # a simulator restart is a new step too): streams then sample at arming + n
            # intervals, at any simulation speed.
            self.telemetry.restart_phase(now_sim_us)
            self._was_armed = True
        self._last_poll_us = now_sim_us
        self.telemetry.poll(now_sim_us)
        outbox = self._outbox
        if outbox:
            # Paced during steps; a poll between steps (the simulation waits) sends everything.
            n = OUTBOX_PER_STEP if new_step and len(outbox) <= OUTBOX_FLUSH_AT else len(outbox)
            for _ in range(n):
                self._send_stream(outbox.popleft())
        self.params.poll(now_wall_s)
        self.mission.poll(now_wall_s)
