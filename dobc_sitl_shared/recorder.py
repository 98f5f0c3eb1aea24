"""Record pymavlink messages to an MCAP file that Foxglove opens as it is.

Layout (also in ``docs/logs.md``):

* one channel per (message type, link), topic ``/mavlink/<MESSAGE_NAME>``, channel
  metadata ``{"link": <link>, "msgid": <id>}``;
* JSON message encoding, one ``jsonschema`` schema per message type, built from
  pymavlink's field definitions (types, array lengths, units, enum names);
* each message's JSON carries its MAVLink frame, exactly as received or sent, base64
  in ``_raw``: keeping it in the same record as the decoded fields means the two
  can never drift apart, and ``.tlog`` export is byte-exact;
* log time is simulation time in ns (given by the caller, else the message's
  ``time_usec`` / ``time_boot_ms``, else the latest simulation time this recorder
  saw, which also stands in for a stamp beyond MCAP's 64 bits); publish time is
  wall-clock Unix time in ns at recording;
* the decoded fields are the message object's attribute values: for a parsed
  message exactly what was on the wire; for one built and packed locally, the
  sender's values before the wire rounded floats to float32 (``_raw`` has those);
* NaN and infinities are written as ``null`` (JSON has no NaN; Foxglove parses
  strict JSON); the exact value is still in ``_raw``;
* the mcap library's file layout (``dobc_sitl_shared.mcap_writer``, which writes the same bytes as
  its ``Writer`` at a quarter of the cost a message);
* zstd-compressed chunks of at most ``chunk_size`` bytes, flushed by a background
  thread every ``flush_interval_s`` of wall time, so a killed recorder loses at most
  that much (the file is then read with a streaming reader up to the cut), and a
  finished one (``finish()``, also on SIGINT/SIGTERM through
  :func:`finish_on_signals`, or at interpreter exit) loses nothing;
* other channels (the 3D view's Foxglove messages, ``gcs_tools/scene3d.py``) are added with
  :meth:`Recorder.add_channel` and written with :meth:`Recorder.write`; every message written, of
  any channel, is also given to the callables in :attr:`Recorder.taps` (the live view,
  ``gcs_tools/live.py``), which :attr:`Recorder.channels` describes by channel id;
* a write that fails (disk full, a file size limit, the file system gone read-only) stops the
  recording, not the program: one line on stderr says so, :attr:`Recorder.error` holds it,
  later messages are dropped, and the file keeps what was written before, readable like a
  killed recorder's (tests/test_recorder_disk.py).
"""

from __future__ import annotations

import atexit
import base64
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dobc_sitl_shared.hil_codec import decode_frame, wire_index
from dobc_sitl_shared.json_text import text_builder, wire_bytes_builder, wire_text_builder
from dobc_sitl_shared.mcap_writer import MAX_TIME_NS, ChunkedWriter

__all__ = [
    "TOPIC_PREFIX",
    "SCHEMA_ENCODING",
    "RecorderClosedError",
    "Recorder",
    "ChannelSpec",
    "message_schema",
    "finish_on_signals",
]

TOPIC_PREFIX = "/mavlink/"
SCHEMA_ENCODING = "jsonschema"
_LIBRARY = "dobc-sitl dobc_sitl_shared.recorder"
_MESSAGE_ENCODING = "json"
# Enums with more members than this are named but not listed in a field's
# description: MAV_CMD alone would add tens of kilobytes to one schema.
_MAX_LISTED_ENUM_VALUES = 32
_FLOAT_TYPES = frozenset({"float", "double"})  # every other non-char MAVLink type is an integer
# Time fields in order of preference, with their factor to nanoseconds.
_TIME_FIELDS = (("time_usec", 1_000), ("time_boot_ms", 1_000_000))
_SIGNAL_LOCK_WAIT_S = 0.2


class RecorderClosedError(RuntimeError):
    """A message was given to a recorder that has already finished."""


def _field_schema(
    msg_class: type, name: str, mav_type: str, array_length: int, enums: dict
) -> dict:
    if mav_type == "char":
        prop: dict[str, Any] = {"type": "string"}
        if array_length:
            prop["maxLength"] = array_length
    else:
        # Floats may be null: NaN and infinities are written so (JSON has neither).
        scalar = {"type": ["number", "null"]} if mav_type in _FLOAT_TYPES else {"type": "integer"}
        if array_length:
            prop = {
                "type": "array",
                "items": scalar,
                "minItems": array_length,
                "maxItems": array_length,
            }
        else:
            prop = scalar
    notes = [mav_type + (f"[{array_length}]" if array_length else "")]
    unit = msg_class.fieldunits_by_name.get(name)
    if unit:
        notes.append(f"unit {unit}")
    enum_name = msg_class.fieldenums_by_name.get(name)
    if enum_name:
        bitmask = msg_class.fielddisplays_by_name.get(name) == "bitmask"
        notes.append(f"{'bitmask' if bitmask else 'enum'} {enum_name}")
        members = enums.get(enum_name, {})
        real = {v: e.name for v, e in members.items() if not e.name.endswith("_ENUM_END")}
        if 0 < len(real) <= _MAX_LISTED_ENUM_VALUES:
            notes.append(", ".join(f"{v}={n}" for v, n in sorted(real.items())))
    prop["description"] = "; ".join(notes)
    prop["mavlinkType"] = mav_type  # lets readers choose exact dtypes (uint64)
    return prop


def message_schema(msg_class: type) -> dict:
    """The jsonschema of one MAVLink message type, as stored in the MCAP file.

    Parameters
    ----------
    msg_class : type
        A pymavlink message class (``type(msg)``).

    Returns
    -------
    dict
        A jsonschema object with one property per MAVLink field, in pymavlink's
        ``fieldnames`` order, plus ``_raw`` (the frame, base64).
    """
    # array_lengths follows the wire order (ordered_fieldnames), fieldtypes the
    # declaration order (fieldnames): pair each by its own order.
    lengths = dict(zip(msg_class.ordered_fieldnames, msg_class.array_lengths))
    enums = getattr(sys.modules.get(msg_class.__module__), "enums", {})
    properties = {
        name: _field_schema(msg_class, name, mav_type, lengths.get(name, 0), enums)
        for name, mav_type in zip(msg_class.fieldnames, msg_class.fieldtypes)
    }
    properties["_raw"] = {
        "type": "string",
        "contentEncoding": "base64",
        "description": "the MAVLink frame as received or sent (header, payload, CRC, signature)",
    }
    return {
        "title": f"mavlink.{msg_class.msgname}",
        "description": (msg_class.__doc__ or "").strip().split("\n\n")[0].replace("\n", " "),
        "type": "object",
        "properties": properties,
        "required": list(properties),
    }


@dataclass(frozen=True)
class ChannelSpec:
    """What a channel of the file is: what a live view needs to announce the same channel."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes
    metadata: dict


@dataclass
class _Channel:
    """What recording one (message type, link) needs, computed once."""

    channel_id: int
    text: Callable[[Any, bytes, str], str]
    wire_text: Callable[[tuple, bytes, str], str | None]
    time_field: str | None
    time_index: int | None          # of time_field in the unpacked wire tuple
    time_factor_ns: int
    wire_bytes: Callable[[bytes], bytes | None] | None   # the whole record in C, or None


class Recorder:
    """Record pymavlink messages to an MCAP file.

    Parameters
    ----------
    path : path-like
        Output file, overwritten.
    metadata : dict of str to str, optional
        Written as an MCAP metadata record named ``"flight"`` (scenario, observer,
        seed, ...), read back by :func:`gcs_tools.logreader.read_log`.
    chunk_size : int
        Uncompressed bytes after which a chunk is closed. Small chunks bound the
        memory held and the loss when killed; 64 KiB still compresses JSON about 10x.
    flush_interval_s : float
        Wall time between background flushes; the most a SIGKILL loses.

    Notes
    -----
    :meth:`record` may be called from several threads (one lock serialises them).
    Use as a context manager, or call :meth:`finish`.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        metadata: dict[str, str] | None = None,
        chunk_size: int = 64 * 1024,
        flush_interval_s: float = 0.5,
    ) -> None:
        self.path = os.fspath(path)
        self._file = open(self.path, "wb")
        self._writer = ChunkedWriter(self._file, chunk_size=chunk_size)   # zstd chunks
        self._writer.start(library=_LIBRARY)
        if metadata:
            self._writer.add_metadata("flight", {str(k): str(v) for k, v in metadata.items()})
        self._schemas: dict[type, int] = {}
        self._schema_specs: dict[int, tuple[str, str, bytes]] = {}
        self._channels: dict[tuple[type, str], _Channel] = {}
        self.channels: dict[int, ChannelSpec] = {}     # by channel id, every channel of the file
        # Called with (channel_id, log_time_ns, data) after each message is written, outside the
        # lock, in the recording thread: what a live view tees off (gcs_tools/live.py). A tap that
        # raises is removed, with one line on stderr; the recording goes on.
        self.taps: list[Callable[[int, int, bytes], None]] = []
        self._last_time_ns = 0
        self.error: str | None = None      # why recording stopped (a write failed), else None
        self._count = 0
        self._flushed_count = 0
        self._finished = False
        self._lock = threading.Lock()
        self._pending_signal: tuple[int, Any] | None = None
        self._on_pending_signal: Callable[[int, Any], None] | None = None
        self._stop = threading.Event()
        self._flusher = threading.Thread(
            target=self._flush_periodically,
            args=(flush_interval_s,),
            name="mcap-flush",
            daemon=True,
        )
        self._flusher.start()
        atexit.register(self.finish)

    # ---------------------------------------------------------------- recording

    @property
    def message_count(self) -> int:
        """Messages recorded so far."""
        return self._count

    def record(self, msg: Any, link: str = "gcs", log_time_ns: int | None = None) -> None:
        """Record one message (nothing, once a write failed: :attr:`error`).

        Parameters
        ----------
        msg : pymavlink message
            Parsed, or packed (``mav.send`` packs it): its frame must exist.
        link : str
            Which link it travelled on (``"gcs"``, ``"hil"``, ...); becomes the
            channel's metadata.
        log_time_ns : int, optional
            Simulation time in ns. Default: the message's ``time_usec`` or
            ``time_boot_ms``, else the latest log time recorded.

        Raises
        ------
        RecorderClosedError
            After :meth:`finish`.
        ValueError
            A message without a frame (never packed) or BAD_DATA.
        """
        if self.error is not None:
            return
        try:
            self._record(msg, link, log_time_ns)
        except OSError as exc:
            self._fail(exc)

    def _record(self, msg: Any, link: str, log_time_ns: int | None) -> None:
        channel = self._channels.get((type(msg), link)) or self._new_channel(type(msg), link)
        if log_time_ns is None:
            if channel.time_field is None:
                log_time_ns = self._last_time_ns
            else:
                log_time_ns = self._stamp_ns(getattr(msg, channel.time_field), channel)
        elif not 0 <= log_time_ns <= MAX_TIME_NS:
            raise ValueError(f"log time {log_time_ns} ns is not an MCAP time (0 to 2**64 - 1)")
        self._last_time_ns = log_time_ns
        raw = msg.get_msgbuf()
        if not raw:
            raise ValueError(
                f"{msg.get_type()} has no MAVLink frame: pack it (mav.send does) before recording"
            )
        text = channel.text(msg, raw, base64.b64encode(raw).decode("ascii"))
        self._write(channel.channel_id, log_time_ns, text.encode())

    def record_wire(self, msg_class: type, fields: tuple, raw: bytes, link: str = "gcs") -> None:
        """Record a received frame from its unpacked fields: what :meth:`record` writes for the
        message pymavlink decodes from ``raw``, without building that message object.

        Parameters
        ----------
        msg_class : type
            The frame's message class (``hil_codec.frame_class``: a checked frame).
        fields : tuple
            ``hil_codec.wire_fields(msg_class, raw)``.
        raw : bytes
            The frame.
        link : str
            As for :meth:`record`.
        """
        if self.error is not None:
            return
        try:
            self._record_wire(msg_class, fields, raw, link)
        except OSError as exc:
            self._fail(exc)

    def _record_wire(self, msg_class: type, fields: tuple, raw: bytes, link: str) -> None:
        channel = self._channels.get((msg_class, link)) or self._new_channel(msg_class, link)
        data = None if channel.wire_bytes is None else channel.wire_bytes(raw)
        if data is None:
            text = channel.wire_text(fields, raw, base64.b64encode(raw).decode("ascii"))
            if text is None:        # the compiled code cannot vouch for it: the object's way
                self._record(decode_frame(raw, msg_class, fields), link, None)
                return
            data = text.encode()
        if channel.time_index is None:
            log_time_ns = self._last_time_ns
        else:
            log_time_ns = self._stamp_ns(fields[channel.time_index], channel)
        self._last_time_ns = log_time_ns
        self._write(channel.channel_id, log_time_ns, data)

    def _stamp_ns(self, stamp: int, channel: _Channel) -> int:
        """A message's own time stamp as a log time, ns; the last log time for a stamp no clock
        makes (beyond MCAP's 64 bits)."""
        log_time_ns = stamp * channel.time_factor_ns
        return self._last_time_ns if log_time_ns > MAX_TIME_NS else log_time_ns

    def _write(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        with self._lock:
            if self._finished:
                raise RecorderClosedError(f"{self.path}: recorder already finished")
            self._writer.add_message(channel_id, log_time_ns, data, time.time_ns())
            self._count += 1
        for tap in tuple(self.taps) if self.taps else ():
            try:
                tap(channel_id, log_time_ns, data)
            except Exception as exc:       # a tap's failure ends the tap, never the recording
                self._drop_tap(tap, exc)
        if self._pending_signal is not None:
            self._run_pending_signal()  # a signal arrived inside the locked section above

    def _drop_tap(self, tap, exc: Exception) -> None:
        if tap in self.taps:
            self.taps.remove(tap)
            print(f"recorder: {tap!r} failed ({type(exc).__name__}: {exc}) and gets no more "
                  "messages; the recording goes on", file=sys.stderr, flush=True)

    def _new_channel(self, msg_class: type, link: str) -> _Channel:
        if msg_class.__name__ == "MAVLink_bad_data":   # what a parser makes of garbage
            raise ValueError("BAD_DATA is not a MAVLink message and is not recorded")
        with self._lock:
            if self._finished:
                raise RecorderClosedError(f"{self.path}: recorder already finished")
            schema_id = self._schemas.get(msg_class)
            if schema_id is None:
                data = json.dumps(message_schema(msg_class)).encode()
                schema_id = self._register_schema(f"mavlink.{msg_class.msgname}", SCHEMA_ENCODING,
                                                  data)
                self._schemas[msg_class] = schema_id
            channel_id = self._register_channel(TOPIC_PREFIX + msg_class.msgname, _MESSAGE_ENCODING,
                                                schema_id, {"link": link, "msgid": str(msg_class.id)})
        names = msg_class.fieldnames
        time_field, factor = next(((f, k) for f, k in _TIME_FIELDS if f in names), (None, 0))
        channel = _Channel(channel_id, text_builder(msg_class), wire_text_builder(msg_class),
                           time_field,
                           None if time_field is None else wire_index(msg_class)[time_field],
                           factor, wire_bytes_builder(msg_class))
        self._channels[(msg_class, link)] = channel
        return channel

    def _register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = self._writer.register_schema(name, encoding, data)
        self._schema_specs[schema_id] = (name, encoding, data)
        return schema_id

    def _register_channel(self, topic: str, message_encoding: str, schema_id: int,
                          metadata: dict) -> int:
        channel_id = self._writer.register_channel(topic, message_encoding, schema_id, metadata)
        self.channels[channel_id] = ChannelSpec(topic, message_encoding,
                                                *self._schema_specs[schema_id], dict(metadata))
        return channel_id

    def add_channel(self, topic: str, message_encoding: str, schema_name: str,
                    schema_encoding: str, schema_data: bytes,
                    metadata: dict[str, str] | None = None) -> int:
        """A channel of messages that are not MAVLink (e.g. ``foxglove.SceneUpdate`` in protobuf),
        with its own schema; returns its id, for :meth:`write`.

        Raises
        ------
        RecorderClosedError
            After :meth:`finish`.
        """
        with self._lock:
            if self._finished:
                raise RecorderClosedError(f"{self.path}: recorder already finished")
            schema_id = self._register_schema(schema_name, schema_encoding, schema_data)
            return self._register_channel(topic, message_encoding, schema_id, metadata or {})

    def write(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        """Write one encoded message to a channel of :meth:`add_channel` (nothing, once a write
        failed). The log time is the caller's (simulation time, ns) and does not become the
        time of later unstamped MAVLink messages."""
        if self.error is not None:
            return
        if not 0 <= log_time_ns <= MAX_TIME_NS:
            raise ValueError(f"log time {log_time_ns} ns is not an MCAP time (0 to 2**64 - 1)")
        try:
            self._write(channel_id, log_time_ns, data)
        except OSError as exc:
            self._fail(exc)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """One more MCAP metadata record (what became known during the flight, e.g. the
        autopilot's identity), read back like ``"flight"``."""
        if self.error is not None:
            return
        try:
            with self._lock:
                if self._finished:
                    raise RecorderClosedError(f"{self.path}: recorder already finished")
                self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})
        except OSError as exc:
            self._fail(exc)

    # ----------------------------------------------------------- flush / finish

    def flush(self) -> None:
        """Close the current chunk and write it to the file now."""
        try:
            with self._lock:
                if not self._finished and self.error is None and self._count != self._flushed_count:
                    self._writer.flush()
                    self._flushed_count = self._count
        except OSError as exc:
            self._fail(exc)
        if self._pending_signal is not None:
            self._run_pending_signal()

    def _flush_periodically(self, interval_s: float) -> None:
        while not self._stop.wait(interval_s):
            self.flush()

    def finish(self) -> None:
        """Write the summary and close the file; later calls do nothing."""
        self._stop.set()
        failed = None
        with self._lock:
            done_before, self._finished = self._finished, True
            if not done_before:
                try:
                    if self.error is None:
                        self._writer.finish()
                    self._file.close()
                except OSError as exc:
                    failed = exc
        if failed is not None:
            self._fail(failed)
        if done_before:
            return
        atexit.unregister(self.finish)
        if threading.current_thread() is not self._flusher:
            self._flusher.join(timeout=5.0)
        if self._pending_signal is not None:
            self._run_pending_signal()

    def _fail(self, exc: OSError) -> None:
        """A write failed: say so once, stop recording, close the file (what it holds stays)."""
        with self._lock:
            if self.error is not None:
                return
            self.error = (f"cannot write {self.path}: {exc.strerror or exc}; recording stopped "
                          f"after {self._count} messages (the log up to there stays readable)")
            try:
                self._file.close()
            except OSError:
                pass     # the buffered bytes cannot be written either
        self._stop.set()
        print(f"recorder: {self.error}", file=sys.stderr, flush=True)

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.finish()

    # ---------------------------------------------------------------- signals

    def _finish_from_signal(
        self, signum: int, frame: Any, then: Callable[[int, Any], None]
    ) -> None:
        # A handler runs in the main thread between two bytecodes, possibly while
        # that thread holds the lock in the middle of add_message: finishing then
        # would corrupt the chunk, and waiting for the lock would never end. Another
        # thread (the flusher) holds it for milliseconds at most, so a lock not
        # free soon is ours: defer to the end of the interrupted locked section.
        if not self._lock.acquire(timeout=_SIGNAL_LOCK_WAIT_S):
            self._pending_signal = (signum, frame)
            self._on_pending_signal = then
            return
        self._lock.release()
        self.finish()
        then(signum, frame)

    def _run_pending_signal(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # handlers' follow-ups (KeyboardInterrupt) belong to the main thread
        (signum, frame), then = self._pending_signal, self._on_pending_signal
        self._pending_signal = self._on_pending_signal = None
        self.finish()
        then(signum, frame)


def _chain(previous: Any) -> Callable[[int, Any], None]:
    """What to do after finishing: what would have happened without us."""

    def proceed(signum: int, frame: Any) -> None:
        if callable(previous):
            previous(signum, frame)  # e.g. Python's SIGINT handler: KeyboardInterrupt
        elif previous != signal.SIG_IGN:
            # Default action: die of the same signal, so the exit status says so.
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)

    return proceed


def finish_on_signals(
    recorder: Recorder, signums: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)
) -> None:
    """Finish ``recorder`` when one of ``signums`` arrives, then act as before.

    The previously installed handler still runs afterwards (SIGINT still raises
    KeyboardInterrupt; SIGTERM with the default action still terminates the process),
    so several recorders can each install their own. Call from the main thread.
    A signal the process ignores (a shell's background job ignores SIGINT) stays ignored:
    finishing the file on it would only make the next write fail while the process goes on.

    Parameters
    ----------
    recorder : Recorder
    signums : tuple of int
        Signals to handle.
    """
    for signum in signums:
        previous = signal.getsignal(signum)
        if previous == signal.SIG_IGN:
            continue
        then = _chain(previous)
        signal.signal(signum, lambda s, f, then=then: recorder._finish_from_signal(s, f, then))
