"""The ground station's MAVLink connection: pymavlink underneath, the protocols a GCS runs on top.

Everything that arrives passes through :meth:`GcsLink.recv`, which keeps the vehicle's latest
state (heartbeat, simulation time, mission progress, status texts) and, when a recorder is
attached, logs the message. Requests follow the MAVLink guide's client side: commands are resent
with an incremented ``confirmation`` until acknowledged; mission transfers re-request or resend
on timeout; parameters are fetched with PARAM_REQUEST_LIST and read back by index where missing.
Every request is sent once and then up to ``retries`` (:data:`RETRIES`, 5, the mission guide's
number, unless the link is made with another) more times on timeout: 1 s for commands,
parameters and mission items, 1.5 s (the guide's protocol timeout) for a MISSION_COUNT or
PARAM_REQUEST_LIST nobody answered. On a link that loses 20 % of the datagrams each way a request
and its answer both pass with p = 0.64, so one request fails for good with p = 0.36^6 = 0.2 %;
with 15 retries, p = 0.36^16 = 8e-8 (docs/reliability.md, "Load and loss"; ``gcs --retries N``).
Timeouts here are wall time: this program runs on the wall clock, whatever the simulation speed.
"""
from __future__ import annotations

import math
import os
import socket
import struct
import time
from collections import deque

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared import udp
from dobc_sitl_shared.arrays import TRUTH_ARRAY_ID, TRUTH_SCENARIO_TIME
from dobc_sitl_shared.hil_codec import decode_frame, frame_class, wire_fields, wire_index
from dobc_sitl_shared.px4_modes import split_custom_mode
from dobc_sitl_shared.signing import WallClockSigning, accept_signed, allow_unsigned

__all__ = ["GcsLink", "LinkError", "connect_url"]

GCS_SYSID, GCS_COMPID = 255, 190
ITEM_TIMEOUT_S = 0.25 * 4
PROTOCOL_TIMEOUT_S = 1.5
RETRIES = 5
BATCH_S = 0.005
STATUSTEXT_LEN = 50   # characters in one STATUSTEXT; a chunk this long is followed by another


# What _track reads beyond the simulation time: these always become message objects.
_TRACKED = frozenset({mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_STATUSTEXT,
                      mavlink.MAVLINK_MSG_ID_MISSION_ITEM_REACHED,
                      mavlink.MAVLINK_MSG_ID_MISSION_CURRENT})
_DFA = mavlink.MAVLink_debug_float_array_message
_DFA_SCENARIO_TIME = 3 + TRUTH_SCENARIO_TIME   # in the wire tuple (time_usec, array_id, name, data)
_STAMPS: dict = {}                # message class -> (index in the wire tuple, factor to us)


def _armed_at(stamp_us: int, scenario_time_s: float) -> float:
    """The arming instant from the simulator's TRUTH array, which carries its scenario time (s
    since arming, -1 before): exact on the 1 ms grid (float32 is fine to 0.5 ms for flights
    shorter than an hour)."""
    return round(stamp_us * 1e-3 - scenario_time_s * 1e3) * 1e-3


def _stamp_of(cls, fields):
    """The simulation time (us) a message stamps, as :meth:`GcsLink._track` reads it: TRUTH and
    DIST_EST arrays by ``time_usec``, everything else by ``time_boot_ms``; None if unstamped."""
    where = _STAMPS.get(cls)
    if where is None:
        name = "time_usec" if cls is _DFA else "time_boot_ms"
        starts = wire_index(cls)
        where = _STAMPS[cls] = (starts[name], 1 if cls is _DFA else 1000) \
            if name in starts else ()
    return fields[where[0]] * where[1] if where else None


class LinkError(RuntimeError):
    """A request failed: no answer, or a refusal; the message says which and what to do."""


def connect_url(url: str | None, instance: int) -> str:
    """The connection URL: ``url`` or the autopilot's default GCS port of ``instance``."""
    return url or f"udpin:127.0.0.1:{14550 + instance}"


def autopilot_link_of(url: str, instance: int) -> int:
    """Which of the autopilot's links (0 QGroundControl's, 1 the API one) sends to ``url``:
    1 for the API link's default port (14540 + instance), else 0."""
    return 1 if url.rpartition(":")[2] == str(14540 + instance) else 0


RECEIVE_BUFFER_BYTES = 4 << 20
"""The UDP receive buffer asked for (the kernel caps it at net.core.rmem_max).

A SITL at 20 times real time sends about 6600 datagrams a second; the default buffer (208 KiB)
holds about 30 ms of them, so a ground station descheduled that long on a busy 2-core machine
lost messages (a MISSION_ITEM_REACHED among them, now and then). 4 MiB holds about half a second.
"""


def _widen_receive_buffer(sock) -> None:
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
    except OSError:
        pass   # a platform that refuses keeps its default, as before


def _open(url: str, sock=None):
    """pymavlink's connection for ``url``; a ``udpin:`` one on a socket of our own.

    pymavlink binds ``udpin:`` ports with SO_REUSEADDR, with which a second ground station on the
    same port would share its datagrams with us, each getting some (``dobc_sitl_shared/udp.py``); our
    socket binds the port exclusively (or is the one ``sock`` given).
    """
    host_port = url[len("udpin:"):] if url.startswith("udpin:") else None
    try:
        if host_port is None:
            return mavutil.mavlink_connection(url, source_system=GCS_SYSID,
                                              source_component=GCS_COMPID, dialect="common")
        host, _, port = host_port.rpartition(":")
        if sock is None:
            sock = udp.bind(int(port), "the ground station's port", host=host,
                            hint="another ground station listens there; use --connect or "
                                 "--instance for another port")
        conn = mavutil.mavlink_connection(f"udpin:{host}:0", source_system=GCS_SYSID,
                                          source_component=GCS_COMPID, dialect="common")
    except udp.PortInUse as exc:
        raise LinkError(str(exc)) from None
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot open {url}: {getattr(exc, 'strerror', None) or exc}") from None
    conn.port.close()
    conn.port, conn.fd = sock, sock.fileno()
    return conn


def _setup_signing(conn, key: bytes):
    """pymavlink's signing on ``conn`` (``mavutil``'s ``setup_signing``) with this project's
    clock and unsigned allowance (``dobc_sitl_shared/signing.py``); returns the signing state.

    The link id is this process's id modulo 256, so two ground-station programs running at once
    with the same system and component ids (``gcs fly`` and a ``gcs params set`` beside it) are
    two streams to the autopilot, each with its own increasing timestamps, not one stream whose
    timestamps go back and forth.
    """
    if conn.first_byte:
        # What pymavlink does at the first MAVLink 2 frame received: a new parser object, which
        # would drop the signing set up on the old one. Signing is MAVLink 2 only: switch now.
        conn.auto_mavlink_version(b"\xfd")
    conn.mav.signing = WallClockSigning()
    conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=allow_unsigned,
                       link_id=os.getpid() & 0xFF)
    conn.mav.signing.tick()
    return conn.mav.signing


class GcsLink:
    """A ground-station connection to one autopilot (system 1, component 1).

    Parameters
    ----------
    url : str
        pymavlink connection string, e.g. ``udpin:127.0.0.1:14550``.
    recorder : dobc_sitl_shared.recorder.Recorder, optional
        Records every received message.
    sock : socket.socket, optional
        A bound UDP socket to listen on instead of opening ``url`` (``gcs --spawn`` binds it
        before it starts the SITL that sends to it); ``url`` then only names it.
    autopilot_link : int
        Which of the autopilot's links this is (:func:`autopilot_link_of`): whose budget
        (``MAV_<i>_RATE``) a flight lifts.
    signing_key : bytes, optional
        MAVLink 2 signing: sign everything sent with this 32-byte key and accept only messages
        signed with it (``gcs --signing-key FILE``; ``docs/security.md``).
    retries : int, optional
        How many times a request without an answer is sent again (default :data:`RETRIES`;
        ``gcs --retries N``): more on a lossy link.
    """

    def __init__(self, url: str, recorder=None, sock=None, autopilot_link: int = 0,
                 signing_key: bytes | None = None, retries: int | None = None):
        retries = RETRIES if retries is None else retries
        if retries < 0:
            raise ValueError(f"retries must be 0 or more, not {retries}")
        self.retries = retries
        self.conn = _open(url, sock)
        self.autopilot_link = autopilot_link
        self.conn.mav.robust_parsing = True
        if isinstance(self.conn, mavutil.mavudp):
            _widen_receive_buffer(self.conn.port)
        # The fast path of _next decodes the frames itself (signed ones with their signature
        # checked by dobc_sitl_shared.signing.accept_signed).
        self._datagrams = isinstance(self.conn, mavutil.mavudp)
        self.signing = None
        if signing_key is not None:
            self.signing = _setup_signing(self.conn, signing_key)
        self._pending = deque()
        self.url = url
        self.recorder = recorder
        self.target = (1, 1)
        self.heartbeat = None
        self.heartbeat_wall = 0.0
        self.sim_time_us = 0
        self.texts: list[str] = []   # whole texts: a chunked STATUSTEXT's chunks joined
        self._open_chunks: dict[int, tuple[int, int]] = {}   # id -> (its index in texts, next chunk_seq)
        self.reached: list[int] = []
        self.mission_current = None
        self.armed_at_sim_s = None   # simulation time of the first arming, from a SITL's truth
        self.listeners = []

    # -- receiving ----------------------------------------------------------------------------
    def recv(self, timeout: float = 0.1):
        """One message (or None after ``timeout`` s), with the bookkeeping every message gets."""
        msg = self._next()
        if msg is None and timeout > 0:
            # Sleep, then take whatever arrived: one wake-up per batch instead of one per
            # datagram, so a fast SITL's lockstep pair keeps its two cores.
            time.sleep(min(timeout, BATCH_S))
            msg = self._next()
        if msg is None or msg.get_type() == "BAD_DATA":
            return None
        self._deliver(msg)
        return msg

    def _deliver(self, msg) -> None:
        self._track(msg)
        if self.recorder is not None:
            try:
                # Log time: the message's own sim-time stamp, else the newest one seen.
                self.recorder.record(msg, link="gcs")
            except ValueError:
                pass
        for listener in self.listeners:
            listener(msg)

    def pump(self, timeout: float = 0.05) -> int:
        """Take every message that has arrived, waiting up to ``timeout`` s for the first.

        What a loop that reacts to the vehicle's state calls: its checks then run once a batch
        instead of once a message (a fast SITL sends a few thousand a second). Returns how many
        messages were taken. The messages themselves are not returned, so a frame that only
        needs logging and the simulation-time bookkeeping (all but the few :meth:`_track`
        reads) is not made into a message object at all: it is recorded from its unpacked
        fields (``Recorder.record_wire``, the same record).
        """
        n = 0
        got = self._next(bulk=True)
        if got is None and timeout > 0:
            time.sleep(min(timeout, BATCH_S))
            got = self._next(bulk=True)
        while got is not None:
            n += 1
            if got is not True and got.get_type() != "BAD_DATA":
                self._deliver(got)
            got = self._next(bulk=True)
        return n

    def _next(self, bulk: bool = False):
        """The next message that arrived, or None (BAD_DATA included: the caller drops it).

        Over UDP each datagram holds whole frames, and nearly always one: that frame is decoded
        directly (``decode_frame``: the same message object, without pymavlink's byte-by-byte
        framing and generic field loops; a fast SITL sends a few thousand a second). On a
        signed link that frame must be signed, and its signature is checked first
        (``accept_signed``: pymavlink's rules on pymavlink's signing state); one it refuses is
        counted there and dropped. Anything else (several frames, garbage, a bad CRC, an
        unsigned frame on a signed link, a parser holding bytes from before) goes through the
        parser as before; streams (TCP, serial) always do. Every microsecond this program
        spends here is taken from the lockstep pair on a 2-core machine (docs/performance.md).

        With ``bulk`` (for :meth:`pump`, which drops the messages), a frame that needs no object
        is handled here and True returned instead.
        """
        if self._pending:
            return self._pending.popleft()
        conn = self.conn
        signing = self.signing
        if signing is not None:
            signing.tick()              # what we send next is signed at least at the wall clock
        if not self._datagrams:
            return conn.recv_match(blocking=False)
        mav = conn.mav
        bulk = bulk and not self.listeners
        while True:
            data = conn.recv()
            if not data:
                return None
            if conn.first_byte:
                conn.auto_mavlink_version(data)
            if mav.buf_len() == 0:
                # None: not one good frame of a known message (signed, on a signed link)
                cls = frame_class(data, signed=signing is not None)
                if cls is not None:
                    mav.total_packets_received += 1
                    verified = False
                    if signing is not None:
                        verified = accept_signed(mav, data, cls.id)
                        if verified is None:      # refused, counted: pymavlink's BAD_DATA
                            mav.total_receive_errors += 1
                            continue
                    fields = wire_fields(cls, data)
                    if bulk and cls.id not in _TRACKED:
                        self._track_fields(cls, fields)
                        if self.recorder is not None:
                            self.recorder.record_wire(cls, fields, data, link="gcs")
                        return True
                    return decode_frame(data, cls, fields, verified)
            self._pending.extend(mav.parse_buffer(data) or ())
            if self._pending:
                return self._pending.popleft()

    def _track_fields(self, cls, fields) -> None:
        """:meth:`_track` for a message that only moves the simulation time (its wire fields)."""
        stamp = _stamp_of(cls, fields)
        if stamp is not None:
            if stamp > self.sim_time_us:
                self.sim_time_us = stamp
            if cls is _DFA and fields[1] == TRUTH_ARRAY_ID and self.armed_at_sim_s is None \
                    and fields[_DFA_SCENARIO_TIME] >= 0.0:
                self.armed_at_sim_s = _armed_at(stamp, fields[_DFA_SCENARIO_TIME])

    def _track(self, msg) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.get_srcSystem() == self.target[0] \
                and msg.get_srcComponent() == self.target[1]:
            self.heartbeat = msg
            self.heartbeat_wall = time.monotonic()
        # Simulation time: the newest stamp the autopilot has sent (all its stamps are sim time).
        if kind == "DEBUG_FLOAT_ARRAY":
            stamp = msg.time_usec
            if msg.array_id == TRUTH_ARRAY_ID and self.armed_at_sim_s is None \
                    and len(msg.data) > TRUTH_SCENARIO_TIME and msg.data[TRUTH_SCENARIO_TIME] >= 0.0:
                self.armed_at_sim_s = _armed_at(stamp, msg.data[TRUTH_SCENARIO_TIME])
        else:
            ms = getattr(msg, "time_boot_ms", None)
            stamp = None if ms is None else ms * 1000
        if stamp is not None and stamp > self.sim_time_us:
            self.sim_time_us = stamp
        if kind == "STATUSTEXT":
            self._add_text(msg)
        elif kind == "MISSION_ITEM_REACHED":
            if not self.reached or self.reached[-1] != msg.seq:
                self.reached.append(msg.seq)
        elif kind == "MISSION_CURRENT":
            self.mission_current = msg

    def _add_text(self, msg) -> None:
        """Keep a STATUSTEXT's text; the chunks of a long one (MAVLink 2 ``id`` non-zero,
        ``chunk_seq`` 0, 1, ...) are joined into one entry of ``texts``, which is complete at the
        chunk shorter than 50 characters (the one that held the NUL). A chunk out of order, or of
        an id not open, starts an entry of its own: nothing received is dropped."""
        text_id = getattr(msg, "id", 0)          # MAVLink 1's STATUSTEXT has no id
        seq = getattr(msg, "chunk_seq", 0)
        open_ = self._open_chunks.pop(text_id, None) if text_id else None
        if open_ is not None and open_[1] == seq:
            index = open_[0]
            self.texts[index] += msg.text
        else:
            index = len(self.texts)
            self.texts.append(msg.text)
        if text_id and len(msg.text) == STATUSTEXT_LEN:
            self._open_chunks[text_id] = (index, seq + 1)

    def sim_time_s(self) -> float:
        """The autopilot's simulation time as last seen in its telemetry, s."""
        return self.sim_time_us * 1e-6

    def wait_for(self, predicate, timeout: float, what: str):
        """Receive until ``predicate(msg)`` is true; raise LinkError naming ``what`` on timeout."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(timeout=min(0.1, max(0.0, deadline - time.monotonic())))
            if msg is not None and predicate(msg):
                return msg
        raise LinkError(f"timed out after {timeout:.1f} s waiting for {what}")

    def wait_heartbeat(self, timeout: float = 10.0):
        """Wait for the autopilot's heartbeat."""
        try:
            return self.wait_for(lambda m: m.get_type() == "HEARTBEAT"
                                 and m.get_srcSystem() == 1 and m.get_srcComponent() == 1,
                                 timeout, f"a heartbeat on {self.url}")
        except LinkError:
            if self.signing is not None and self.signing.reject_count:
                raise LinkError(f"no correctly signed autopilot heartbeat on {self.url} within "
                                f"{timeout:.0f} s ({self.signing.reject_count} messages rejected "
                                "for their signature): does the autopilot run with the same "
                                "--signing-key?") from None
            raise LinkError(f"no autopilot heartbeat on {self.url} within {timeout:.0f} s; is the "
                            "autopilot running (and on this --instance)?") from None

    def disarmed_since(self, wall: float) -> bool:
        """True if a heartbeat received after wall time ``wall`` says disarmed."""
        return self.heartbeat_wall > wall and not self.armed

    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def mode(self) -> tuple[int, int]:
        """(main, sub) of the PX4 custom mode in the last heartbeat."""
        if self.heartbeat is None:
            return (0, 0)
        return split_custom_mode(self.heartbeat.custom_mode)

    # -- commands -----------------------------------------------------------------------------
    def command(self, command: int, *params: float, timeout: float = 1.0,
                retries: int | None = None):
        """COMMAND_LONG with retries (default the link's); returns the COMMAND_ACK, raises
        LinkError unless accepted."""
        retries = self.retries if retries is None else retries
        p = list(params) + [0.0] * (7 - len(params))
        n_texts = len(self.texts)
        for confirmation in range(retries + 1):
            self.conn.mav.command_long_send(self.target[0], self.target[1], command, confirmation,
                                            *p)
            try:
                ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                                    timeout, f"COMMAND_ACK of command {command}")
            except LinkError:
                continue
            if ack.result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_IN_PROGRESS):
                return ack
            name = mavlink.enums["MAV_RESULT"][ack.result].name if ack.result in \
                mavlink.enums["MAV_RESULT"] else str(ack.result)
            if len(self.texts) == n_texts:
                self._drain(0.2)    # the reason's STATUSTEXT may follow the ACK
            reason = " ".join(self.texts[n_texts:])
            raise LinkError(f"command {_command_name(command)} refused: {name}"
                            + (f" ({reason})" if reason else ""))
        raise LinkError(f"command {_command_name(command)} not acknowledged after {retries + 1} "
                        "tries" + self._signing_hint())

    def _signing_hint(self) -> str:
        """Why an autopilot that signs may not answer us: we do not sign."""
        hb = self.heartbeat
        if self.signing is None and hb is not None and hb.get_header().incompat_flags & 1:
            return ("; the autopilot signs its messages and accepts only signed ones: pass "
                    "--signing-key FILE with its key")
        return ""

    def arm(self, force: bool = False):
        return self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)

    def disarm(self, force: bool = False):
        return self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196 if force else 0)

    def set_mode(self, main: int, sub: int = 0):
        return self.command(mavlink.MAV_CMD_DO_SET_MODE,
                            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub)

    def set_message_interval(self, msgid: int, interval_us: float):
        return self.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msgid, interval_us)

    def timesync(self, timeout: float = 0.5) -> int:
        """The autopilot's clock (TIMESYNC), us: the simulation time of the last state it
        answered."""
        for _ in range(self.retries + 1):
            token = time.monotonic_ns()
            self.conn.mav.timesync_send(0, token)
            try:
                reply = self.wait_for(lambda m: m.get_type() == "TIMESYNC" and m.tc1 != 0
                                      and m.ts1 == token, timeout, "TIMESYNC")
            except LinkError:
                continue
            return reply.tc1 // 1000
        raise LinkError("the autopilot does not answer TIMESYNC")

    def autopilot_version(self, timeout: float = 1.0):
        """The autopilot's AUTOPILOT_VERSION (REQUEST_MESSAGE 148), its identity and capabilities."""
        msgid = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        for _ in range(self.retries + 1):
            self.command(mavlink.MAV_CMD_REQUEST_MESSAGE, msgid)
            try:
                return self.wait_for(lambda m: m.get_type() == "AUTOPILOT_VERSION", timeout,
                                     "AUTOPILOT_VERSION")
            except LinkError:
                continue
        raise LinkError("the autopilot sent no AUTOPILOT_VERSION")

    # -- parameters ---------------------------------------------------------------------------
    def params_list(self, timeout: float = 10.0) -> dict[str, float]:
        """All parameters by name (PARAM_REQUEST_LIST, then reads of any index missed)."""
        values, count = {}, None
        seen = set()
        self.conn.mav.param_request_list_send(*self.target)
        deadline = time.monotonic() + timeout
        quiet_until = time.monotonic() + 1.0
        list_requests = 1
        while time.monotonic() < deadline:
            msg = self.recv(0.1)
            if msg is not None and msg.get_type() == "PARAM_VALUE":
                count = msg.param_count
                seen.add(msg.param_index)
                values[_param_name(msg)] = param_value(msg)
                quiet_until = time.monotonic() + 0.5
            if count is not None and len(seen) >= count:
                return values
            if time.monotonic() > quiet_until and count is None and list_requests <= self.retries:
                # Not one PARAM_VALUE yet: the request (or the whole answer) was lost.
                self.conn.mav.param_request_list_send(*self.target)
                list_requests += 1
                quiet_until = time.monotonic() + PROTOCOL_TIMEOUT_S
            elif time.monotonic() > quiet_until and count is not None:
                for index in sorted(set(range(count)) - seen)[:10]:
                    self.conn.mav.param_request_read_send(*self.target, b"", index)
                quiet_until = time.monotonic() + 0.5
        raise LinkError(f"parameter list incomplete after {timeout:.0f} s "
                        f"({len(seen)} of {count if count is not None else '?'})")

    def param_get(self, name: str, timeout: float = 1.0) -> float:
        for _ in range(self.retries + 1):
            self.conn.mav.param_request_read_send(*self.target, name.encode(), -1)
            try:
                msg = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and _param_name(m) == name,
                                    timeout, f"PARAM_VALUE {name}")
                return param_value(msg)
            except LinkError:
                if any("unknown parameter" in t.lower() and name in t for t in self.texts[-3:]):
                    break
        raise LinkError(f"no parameter {name!r} (or no answer); 'gcs params list' shows the names")

    def param_set(self, name: str, value: float, timeout: float = 1.0) -> float:
        """Set a parameter; returns the value the autopilot echoed; raises if it kept another."""
        n_texts = len(self.texts)
        for _ in range(self.retries + 1):
            self.conn.mav.param_set_send(*self.target, name.encode(), float(value),
                                         mavlink.MAV_PARAM_TYPE_REAL32)
            try:
                msg = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and _param_name(m) == name,
                                    timeout, f"PARAM_VALUE {name}")
            except LinkError:
                continue
            echoed = param_value(msg)
            if _close(echoed, value):
                return echoed
            self._drain(0.1)
            reason = " ".join(self.texts[n_texts:]) or "no reason given"
            raise LinkError(f"{name} = {value:g} refused, kept {echoed:g}: {reason}")
        raise LinkError(f"no answer to PARAM_SET {name}; is the name right? "
                        "('gcs params list' shows them)")

    def _drain(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.recv(0.02)

    # -- missions -----------------------------------------------------------------------------
    def mission_upload(self, messages, timeout: float = 10.0) -> None:
        """Upload MISSION_ITEM_INT messages (the client side of the mission protocol).

        Fails after ``timeout`` s without a request from the vehicle, or when it refuses.
        """
        count = len(messages)
        n_texts = len(self.texts)
        mav = self.conn.mav
        mav.mission_count_send(*self.target, count, mavlink.MAV_MISSION_TYPE_MISSION)
        deadline = time.monotonic() + timeout
        last_request = time.monotonic()
        sent_count_retries = 0
        while time.monotonic() < deadline:
            msg = self.recv(0.1)
            # No request for the protocol timeout (other traffic goes on): the MISSION_COUNT or
            # the final ACK was lost, or the vehicle gave up; a MISSION_COUNT starts it again.
            if time.monotonic() - last_request > PROTOCOL_TIMEOUT_S and sent_count_retries < self.retries:
                mav.mission_count_send(*self.target, count, mavlink.MAV_MISSION_TYPE_MISSION)
                sent_count_retries += 1
                last_request = time.monotonic()
            if msg is None:
                continue
            kind = msg.get_type()
            if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                if msg.seq >= count:
                    continue
                last_request = time.monotonic()
                deadline = last_request + timeout    # without progress
                item = messages[msg.seq]
                if kind == "MISSION_REQUEST_INT":
                    mav.send(item)
                else:
                    mav.send(_legacy_item(item))
            elif kind == "MISSION_ACK":
                if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                    return
                if msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED and sent_count_retries < self.retries:
                    # The vehicle's retries of an item ran out (a lossy link): start again.
                    mav.mission_count_send(*self.target, count, mavlink.MAV_MISSION_TYPE_MISSION)
                    sent_count_retries += 1
                    last_request = time.monotonic()
                    continue
                name = mavlink.enums["MAV_MISSION_RESULT"][msg.type].name
                self._drain(0.2)    # the reason's STATUSTEXT may follow the ACK
                reason = " ".join(self.texts[n_texts:])
                raise LinkError(f"mission refused: {name}" + (f" ({reason})" if reason else ""))
        raise LinkError(f"mission upload timed out after {timeout:.0f} s")

    def mission_download(self, timeout: float = 10.0) -> list:
        """Download the mission as MISSION_ITEM_INT messages (fails after ``timeout`` s without an
        item)."""
        mav = self.conn.mav
        for _ in range(self.retries + 1):
            mav.mission_request_list_send(*self.target, mavlink.MAV_MISSION_TYPE_MISSION)
            try:
                msg = self.wait_for(lambda m: m.get_type() == "MISSION_COUNT",
                                    PROTOCOL_TIMEOUT_S, "MISSION_COUNT")
                break
            except LinkError:
                continue
        else:
            raise LinkError("no MISSION_COUNT from the autopilot")
        count = msg.count
        items = [None] * count
        deadline = time.monotonic() + timeout     # without progress: each item moves it on
        for seq in range(count):
            for _ in range(self.retries + 1):
                mav.mission_request_int_send(*self.target, seq, mavlink.MAV_MISSION_TYPE_MISSION)
                try:
                    items[seq] = self.wait_for(lambda m: m.get_type() == "MISSION_ITEM_INT"
                                               and m.seq == seq, ITEM_TIMEOUT_S, f"item {seq}")
                    deadline = time.monotonic() + timeout
                    break
                except LinkError:
                    if time.monotonic() > deadline:
                        raise
            else:
                raise LinkError(f"mission item {seq} never came")
        mav.mission_ack_send(*self.target, mavlink.MAV_MISSION_ACCEPTED,
                             mavlink.MAV_MISSION_TYPE_MISSION)
        return items

    def mission_clear(self, timeout: float = 3.0) -> None:
        for _ in range(self.retries + 1):
            self.conn.mav.mission_clear_all_send(*self.target, mavlink.MAV_MISSION_TYPE_MISSION)
            try:
                ack = self.wait_for(lambda m: m.get_type() == "MISSION_ACK", timeout / RETRIES,
                                    "MISSION_ACK")
            except LinkError:
                continue
            if ack.type == mavlink.MAV_MISSION_ACCEPTED:
                return
            raise LinkError(f"clear refused: {mavlink.enums['MAV_MISSION_RESULT'][ack.type].name}")
        raise LinkError("no answer to MISSION_CLEAR_ALL")

    def close(self) -> None:
        self.conn.close()


def _param_name(msg) -> str:
    name = msg.param_id
    if isinstance(name, bytes):
        name = name.decode("ascii", "replace")
    return name.rstrip("\x00")


_INT_TYPES = {mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT8, mavlink.MAV_PARAM_TYPE_INT16,
              mavlink.MAV_PARAM_TYPE_UINT16, mavlink.MAV_PARAM_TYPE_INT32,
              mavlink.MAV_PARAM_TYPE_UINT32}


def param_value(msg) -> float:
    """A PARAM_VALUE's value; integer types travel bytewise in the float (PX4's encoding)."""
    if msg.param_type in _INT_TYPES:
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return msg.param_value


def _close(a: float, b: float) -> bool:
    return a == b or math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-12)


def _command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else str(command)


def _legacy_item(item):
    """MISSION_ITEM for a MISSION_ITEM_INT (for autopilots that ask with MISSION_REQUEST)."""
    scale = 1e-7 if item.frame in (0, 3, 5, 6, 10, 11) else 1e-4
    return mavlink.MAVLink_mission_item_message(
        item.target_system, item.target_component, item.seq, item.frame, item.command,
        item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4,
        item.x * scale, item.y * scale, item.z, item.mission_type)
