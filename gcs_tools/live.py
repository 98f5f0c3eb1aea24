"""Watch a flight live in Foxglove: the flight's log served over the Foxglove WebSocket protocol.

``gcs fly ... --live [HOST:]PORT`` and ``gcs live`` start a Foxglove WebSocket server (the
``foxglove-sdk`` package's, protocol ``foxglove.websocket.v1``; default ``127.0.0.1:8765``,
Foxglove's own default) and tee into it what the flight's recorder writes: every channel of the
MCAP log (the MAVLink topics ``/mavlink/<MESSAGE>``, the 3D scene and ``/figures`` of
``gcs_tools/scene3d.py``) is announced with the log's topic, encodings, schema and metadata, and
each message sent is the log's record, byte for byte, stamped with the log's time (simulation
time). So a layout (``docs/foxglove/``) opens the live connection and a log alike.

The live stream is thinned, never the log: each stream (a channel, and for a DEBUG_FLOAT_ARRAY
channel each named array, TRUTH and DIST_EST) sends at most ``rate_hz`` messages a second of wall
time (``LIVE_RATE_HZ``, 20), the whole-path scenes at most ``SLOW_TOPICS``' rates; the rest is
dropped before it reaches the server, and what is kept goes to it in bursts every ``BURST_S``. At full speed (a SITL
running 10 to 40 times real time) that keeps what a viewer is sent, and what this process spends
on it, to a few hundred messages a second. The server sends from threads of its own (Rust, not
holding Python's lock), and a client that cannot keep up loses its oldest messages there (the SDK's
per-client backlog): neither a viewer nor a misbehaving client ever holds up the recording, and
so the lockstep (docs/performance.md, "Watching live").

Channels are announced ahead, when the server starts, for every topic a flight is sure to have
(the 3D scene's and ``ANNOUNCED_AHEAD``'s, with the schemas the recorder gives them), and are
then used when the recorder's channel of that topic, schema and metadata appears; any other is
announced when its first message is recorded. Announced ahead because the SDK's server (0.30)
sends a new channel's advertisement to a connected client before it takes subscriptions to it:
a client that answers at once is told the channel is unknown and never gets its messages (seen on
a loaded machine for about one channel in three created while a client was connected).
"""
from __future__ import annotations

import json
import time

from dobc_sitl_shared.recorder import SCHEMA_ENCODING, TOPIC_PREFIX, message_schema

__all__ = ["LiveServer", "parse_address", "DEFAULT_HOST", "DEFAULT_PORT", "LIVE_RATE_HZ",
           "SLOW_TOPICS", "BURST_S", "LiveError"]

DEFAULT_HOST, DEFAULT_PORT = "127.0.0.1", 8765
LIVE_RATE_HZ = 20.0
BURST_S = 0.05      # wall time the messages kept are held, to go to the server together
# The ground-station link's streams (autopilot/services/telemetry.py) and the heartbeat: their
# channels are announced when the server starts (below, "announced ahead").
ANNOUNCED_AHEAD = ("HEARTBEAT", "SYS_STATUS", "EXTENDED_SYS_STATE", "ATTITUDE",
                   "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT",
                   "POSITION_TARGET_LOCAL_NED", "ATTITUDE_TARGET", "DEBUG_FLOAT_ARRAY",
                   "ACTUATOR_OUTPUT_STATUS", "SIM_STATE", "HOME_POSITION", "SYSTEM_TIME",
                   "MISSION_CURRENT", "STATUSTEXT", "ODOMETRY")
SLOW_TOPICS = {"/scene/flown": 2.0, "/scene/reference": 1.0}    # whole paths, resent whole


class LiveError(RuntimeError):
    """The live server could not start (a bad address, a port in use, no foxglove-sdk)."""


def parse_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` as ``(host, port)``; the host defaults to 127.0.0.1.

    >>> parse_address("8765"), parse_address("0.0.0.0:9000"), parse_address("[::1]:8765")
    (('127.0.0.1', 8765), ('0.0.0.0', 9000), ('::1', 8765))
    >>> parse_address("localhost:http")
    Traceback (most recent call last):
    ...
    ValueError: --live takes [HOST:]PORT with PORT a number 0 to 65535, not 'localhost:http'
    """
    host, sep, port = text.rpartition(":")
    host = host.strip("[]") if sep else DEFAULT_HOST
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535 or not host:
        raise ValueError(f"--live takes [HOST:]PORT with PORT a number 0 to 65535, not {text!r}")
    return host, number


def _multiplexed(spec) -> bool:
    """Whether a channel carries several named streams (DEBUG_FLOAT_ARRAY's TRUTH, DIST_EST):
    its schema has a ``name`` field, and each name is thinned on its own."""
    if spec.schema_encoding != SCHEMA_ENCODING:
        return False
    try:
        return "name" in json.loads(spec.schema_data).get("properties", {})
    except ValueError:
        return False


class LiveServer:
    """A Foxglove WebSocket server fed from a recorder's taps.

    Serves the messages of the recorder :meth:`attach` gives it, from then on.

    Parameters
    ----------
    host, port : str, int
        Where to listen; port 0 picks a free one (:attr:`port` says which).
    rate_hz : float
        The most messages a second of wall time sent of each stream.

    Raises
    ------
    LiveError
        foxglove-sdk is not installed, or the address cannot be listened on.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 rate_hz: float = LIVE_RATE_HZ):
        if not rate_hz > 0:
            raise ValueError(f"the live rate must be positive, not {rate_hz!r} Hz")
        try:
            import foxglove
        except ImportError:
            raise LiveError("the live view needs foxglove-sdk: pip install -e '.[live]'") from None
        self._foxglove = foxglove
        foxglove.set_log_level("ERROR")       # its per-connection lines would drown the progress
        self._context = foxglove.Context()    # ours alone: nothing else logs to this server
        try:
            self.server = foxglove.start_server(name="dobc-sitl", host=host, port=port,
                                                context=self._context)
        except RuntimeError as exc:
            raise LiveError(f"cannot serve live on {host}:{port}: {exc}") from None
        self.host, self.port = host, self.server.port
        self.recorder = None
        self._period = 1.0 / rate_hz
        self._channels: dict[int, tuple] = {}     # channel id -> (foxglove channel, period, named)
        self._ahead = {spec: self._channel(*spec) for spec in _ahead_specs()}
        self._next: dict = {}                     # stream -> wall time its next message may go
        self._held: list[tuple] = []              # (channel, data, log time) kept, not yet sent
        self._send_at = 0.0
        self.sent = self.dropped = 0

    def attach(self, recorder) -> None:
        """Serve what ``recorder`` writes (one recorder at a time: its channels are announced
        as they are first written)."""
        self.detach()
        self.recorder = recorder
        recorder.taps.append(self)

    def detach(self) -> None:
        """Stop serving the recorder's messages (what is held is sent first)."""
        if self.recorder is not None and self in self.recorder.taps:
            self.recorder.taps.remove(self)
        self._send_held()
        self.recorder = None

    @property
    def url(self) -> str:
        """The address a Foxglove client opens."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    def __call__(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        entry = self._channels.get(channel_id)
        if entry is None:
            entry = self._channels[channel_id] = self._announce(channel_id)
        channel, period, named = entry
        key = channel_id
        if named:
            start = data.find(b'"name":"')
            key = (channel_id, data[start:data.find(b'"', start + 8)])
        now = time.monotonic()
        due = self._next.get(key, 0.0)
        if now < due:
            self.dropped += 1
            return
        # Bursts (a batch of datagrams handled at once) pass up to one period early, so a stream
        # slower than the rate is never thinned by the jitter of its arrival.
        self._next[key] = max(due, now - period) + period
        self._held.append((channel, data, log_time_ns))
        if now >= self._send_at:
            self._send_at = now + BURST_S
            self._send_held()

    def _send_held(self) -> None:
        """Hand the held messages to the server at once: its sending thread then wakes once a
        burst, not once a message (each wake-up takes a core from the lockstep pair for a
        moment; docs/performance.md, "Watching live")."""
        for channel, data, log_time_ns in self._held:
            channel.log(data, log_time=log_time_ns)
        self.sent += len(self._held)
        self._held.clear()

    def _announce(self, channel_id: int) -> tuple:
        spec = self.recorder.channels[channel_id]
        metadata = tuple(sorted((str(k), str(v)) for k, v in spec.metadata.items()))
        key = (spec.topic, spec.message_encoding, spec.schema_name, spec.schema_encoding,
               bytes(spec.schema_data), metadata)
        channel = self._ahead.pop(key, None) or self._channel(*key)
        period = max(self._period, 1.0 / SLOW_TOPICS.get(spec.topic, float("inf")))
        return channel, period, _multiplexed(spec)

    def _channel(self, topic, message_encoding, schema_name, schema_encoding, schema_data,
                 metadata):
        fg = self._foxglove
        return fg.Channel(topic, message_encoding=message_encoding,
                          schema=fg.Schema(name=schema_name, encoding=schema_encoding,
                                           data=schema_data),
                          metadata=dict(metadata), context=self._context)

    def close(self) -> None:
        """Stop serving (clients are disconnected); the recorder goes on without it."""
        self.detach()
        for channel in [c for c, _, _ in self._channels.values()] + list(self._ahead.values()):
            channel.close()
        self._channels.clear()
        self._ahead.clear()
        self.server.stop()

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()


def _ahead_specs() -> list[tuple]:
    """The channels announced when the server starts: the scene's (where foxglove-sdk makes
    them) and the ground-station link's ``ANNOUNCED_AHEAD`` streams, as the recorder makes them."""
    from pymavlink.dialects.v20 import common as mavlink

    from .scene3d import channel_specs
    specs = [spec + ((),) for spec in channel_specs()]
    for name in ANNOUNCED_AHEAD:
        cls = mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")]
        specs.append((TOPIC_PREFIX + name, "json", f"mavlink.{name}", SCHEMA_ENCODING,
                      json.dumps(message_schema(cls)).encode(),
                      (("link", "gcs"), ("msgid", str(cls.id)))))
    return specs


def watch(connect, address: str, scenario: str | None = None, log_path: str | None = None,
          duration_s: float | None = None, rate_hz: float = LIVE_RATE_HZ) -> None:
    """``gcs live``: serve what a running autopilot sends until Ctrl-C or ``duration_s``.

    ``connect(recorder)`` opens the ground-station link (recording into ``recorder``) and waits
    for the autopilot's heartbeat. Nothing is set on the vehicle: it streams what it was asked
    for (a ``gcs fly`` on another link, a ground station, its defaults). The 3D view and
    ``/figures`` are made as in a ``gcs fly`` log, the reference drawn from ``scenario`` if
    named. ``log_path``: also keep what is served (else it is recorded to a temporary file, removed
    at the end: the recorder is what makes the records served).
    """
    import os
    import sys
    import tempfile

    from dobc_sitl_shared.config import load_scenario
    from dobc_sitl_shared.recorder import Recorder

    from .scene3d import FlightScene

    loaded = load_scenario(scenario) if scenario else None
    with LiveServer(*parse_address(address), rate_hz=rate_hz) as server:
        path = log_path
        if path is None:
            fd, path = tempfile.mkstemp(suffix=".mcap", prefix="gcs-live-")
            os.close(fd)
        recorder = Recorder(path)
        try:
            recorder.taps.append(FlightScene(recorder, loaded))
            server.attach(recorder)
            link = connect(recorder)
            print(f"live: {server.url} serves the autopilot on {link.url} (Foxglove: Open "
                  "connection, Foxglove WebSocket); Ctrl-C stops", file=sys.stderr, flush=True)
            end = None if duration_s is None else time.monotonic() + duration_s
            try:
                while end is None or time.monotonic() < end:
                    link.pump(timeout=0.05)
            except KeyboardInterrupt:
                pass
            finally:
                link.close()
        finally:
            recorder.finish()
            if log_path is None:
                os.remove(path)
