"""A fast MAVLink 2 codec for the two messages of the HIL hot path.

HIL_STATE_QUATERNION (115) and HIL_ACTUATOR_CONTROLS (93) cross the HIL link once per 1 ms step in
each direction. This codec builds and reads exactly the same bytes as pymavlink's generic encode
and parse (the tests compare them), with less work per message (``docs/performance.md``), taking
the field layout and CRC_EXTRA from pymavlink's own message classes so the wire format has a
single source. Anything else, and any frame this fast path does not
recognise (signed, truncated, other message), goes to pymavlink's parser.

Beyond the hot path, :func:`pack_message` and :func:`decode_frame` give pymavlink's bytes and
message objects for any message, faster than its generic code (telemetry, ground truth, the
ground station's receive path); :func:`frame_class` recognises a signed frame too, whose
signature ``dobc_sitl_shared/signing.py`` makes and checks. A leaf module shared by the
simulator, the autopilot and the ground station.
"""
from __future__ import annotations

import struct
from operator import attrgetter, itemgetter

from pymavlink.dialects.v20 import common as mavlink

from .twins import Twin, load

try:
    from fastcrc.crc16 import mcrf4xx as _crc
except ImportError:   # pragma: no cover - fastcrc comes with pymavlink; keep a correct fallback
    from pymavlink.generator.mavcrc import x25crc_slow

    def _crc(data: bytes) -> int:
        return x25crc_slow(data).crc

__all__ = ["FastFrame", "STATE", "ACTUATORS", "clamp_unit", "decode_frame", "frame_class",
           "frame_crc", "wire_index", "wire_fields", "is_one_frame", "pack_message",
           "parse_datagram", "MAVLINK_IFLAG_SIGNED", "SIGNATURE_BLOCK_LEN"]

_HEADER = struct.Struct("<BBBBBBBHB")   # magic, len, incompat, compat, seq, sys, comp, msgid lo16, hi8
_CRC = struct.Struct("<H")
MAVLINK_IFLAG_SIGNED = mavlink.MAVLINK_IFLAG_SIGNED
SIGNATURE_BLOCK_LEN = mavlink.MAVLINK_SIGNATURE_BLOCK_LEN   # link id 1, timestamp 6, signature 6
_SIGNED_OVERHEAD = 12 + SIGNATURE_BLOCK_LEN                 # header 10 and CRC 2 besides
# The C twin of the framing below (dobc_sitl_shared/_framing.c, the same bytes; tests/test_hil_codec.py
# compares them), or None for the Python reference (DOBC_PURE_PYTHON, or a twin written for
# another version of FastFrame's Python: dobc_sitl_shared/twins.py).
TWIN = Twin(load("dobc_sitl_shared._framing"), "MAVLink framing", "dobc_sitl_shared/_framing.c")
_native_frame = TWIN.module.frame if TWIN.available() else None
_native_check = TWIN.module.check if _native_frame is not None else None


class FastFrame:
    """Encoder and decoder of one message type, bit-exact with pymavlink's MAVLink 2 framing.

    Parameters
    ----------
    message_class : type
        The pymavlink message class (its ``unpacker``, ``crc_extra`` and ``id`` are used).
    """

    def __init__(self, message_class):
        self.cls = message_class
        self.msgid = message_class.id
        self.body = message_class.unpacker
        self.size = self.body.size
        self.crc_extra = bytes([message_class.crc_extra])
        self._extra = message_class.crc_extra
        self.seq = 0

    def encode(self, sysid: int, compid: int, *values) -> bytes:
        """Pack the fields, in wire order (``ordered_fieldnames``, arrays flattened), into a frame."""
        return self.frame(sysid, compid, self.body.pack(*values))

    def frame(self, sysid: int, compid: int, payload: bytes, seq: int | None = None) -> bytes:
        """Frame a full-length payload (packed by the caller in this message's wire layout).

        ``seq`` None numbers the frame from this codec's own counter; a caller sharing a link's
        sequence with pymavlink passes that sequence number instead.
        """
        if seq is None:
            seq, self.seq = self.seq, (self.seq + 1) & 0xFF
        if _native_frame is not None:
            return _native_frame(payload, seq, sysid, compid, self.msgid, self._extra)
        return self.frame_py(sysid, compid, payload, seq)

    def frame_py(self, sysid: int, compid: int, payload: bytes, seq: int) -> bytes:
        """:meth:`frame` in Python: the reference of the C twin."""
        payload = payload.rstrip(b"\x00") or b"\x00"
        header = _HEADER.pack(0xFD, len(payload), 0, 0, seq, sysid, compid,
                              self.msgid & 0xFFFF, self.msgid >> 16)
        frame = header + payload
        return frame + _CRC.pack(_crc(frame[1:] + self.crc_extra))

    def decode(self, data: bytes):
        """Return the flat field tuple if ``data`` is exactly one valid unsigned frame of this type.

        Returns ``None`` for anything else (the caller then uses pymavlink's parser), so a
        malformed datagram is never mistaken for a state or a command.
        """
        if _native_check is not None:
            if type(data) is not bytes:
                data = bytes(data)
            payload = _native_check(data, self.msgid, self.size, self._extra)
            return None if payload is None else self.body.unpack(payload)
        return self.decode_py(data)

    def decode_py(self, data: bytes):
        """:meth:`decode` in Python: the reference of the C twin."""
        n = len(data)
        if n < 12 or data[0] != 0xFD or data[2] != 0:
            return None
        plen = data[1]
        if n != plen + 12 or plen > self.size:
            return None
        if data[7] | (data[8] << 8) | (data[9] << 16) != self.msgid:
            return None
        if _crc(data[1:10 + plen] + self.crc_extra) != data[10 + plen] | (data[11 + plen] << 8):
            return None
        payload = data[10:10 + plen]
        if plen < self.size:
            payload = payload + bytes(self.size - plen)
        return self.body.unpack(payload)


class _Packer:
    """Flattens a message object's fields into its wire layout (``ordered_fieldnames``)."""

    def __init__(self, cls):
        self.codec = FastFrame(cls)
        names, arrays = [], []
        for name, length in zip(cls.ordered_fieldnames, cls.array_lengths):
            is_char = cls.fieldtypes[cls.fieldnames.index(name)] == "char"
            names.append(f"_{name}_raw" if is_char else name)   # pymavlink keeps raw bytes there
            arrays.append(length > 0 and not is_char)
        one = attrgetter(*names)
        self.get = one if len(names) > 1 else (lambda m: (one(m),))
        self.arrays = tuple(arrays) if any(arrays) else None
        self.body = cls.unpacker

    def payload(self, msg) -> bytes:
        values = self.get(msg)
        if self.arrays is not None:
            flat = []
            for value, is_array in zip(values, self.arrays):
                if is_array:
                    flat.extend(value)
                else:
                    flat.append(value)
            values = flat
        return self.body.pack(*values)


_PACKERS: dict = {}


def pack_message(msg, mav) -> bytes:
    """``msg.pack(mav)``'s bytes (unsigned MAVLink 2), without its byte-by-byte trailing-zero loop.

    pymavlink strips a payload's trailing zero bytes one at a time in Python; this strips them
    in one step. The frame carries ``mav``'s identity and its sequence
    number (the caller advances it, as after ``msg.pack``); a signing link goes to pymavlink.
    """
    if mav.signing.sign_outgoing:
        return msg.pack(mav)
    packer = _PACKERS.get(type(msg))
    if packer is None:
        packer = _PACKERS[type(msg)] = _Packer(type(msg))
    return packer.codec.frame(mav.srcSystem, mav.srcComponent, packer.payload(msg), mav.seq)


def frame_crc(frame: bytes, crc_extra: int) -> int:
    """MAVLink's checksum of a frame's header and payload ``frame`` (its magic byte, ``frame[0]``,
    is left out, as the protocol says) with the message's CRC_EXTRA."""
    return _crc(frame[1:] + bytes((crc_extra,)))


def frame_class(data: bytes, signed: bool = False):
    """The pymavlink message class of ``data`` if it is exactly one unsigned MAVLink 2 frame of a
    known message with a correct CRC, else None (pymavlink's parser then says what it is).

    ``signed``: exactly one *signed* frame instead (incompat flags 0x01, 13 bytes of link id,
    timestamp and signature after the CRC), framing and CRC checked, its signature not
    (:func:`dobc_sitl_shared.signing.accept_signed` does that).
    """
    n = len(data)
    if n < 12 or data[0] != 0xFD or n != data[1] + (_SIGNED_OVERHEAD if signed else 12) \
            or data[2] != (MAVLINK_IFLAG_SIGNED if signed else 0):
        return None
    cls = mavlink.mavlink_map.get(data[7] | (data[8] << 8) | (data[9] << 16))
    if cls is None:
        return None
    plen = data[1]
    crc = data[10 + plen] | (data[11 + plen] << 8)
    return cls if _crc(data[1:10 + plen] + bytes((cls.crc_extra,))) == crc else None


class _Decoder:
    """Builds a message object from its unpacked wire tuple, as ``MAVLink.decode`` does."""

    def __init__(self, cls):
        self.cls = cls
        self.body = cls.unpacker
        starts = list(wire_index(cls).values())           # by wire order
        zeros = cls.unpacker.unpack(bytes(cls.unpacker.size))
        self.fields = []
        for order in cls.orders:                          # constructor order (fieldnames)
            tip, length = starts[order], cls.lengths[order]
            kind = 2 if isinstance(zeros[tip], bytes) else (1 if length > 1 else 0)
            self.fields.append((tip, length, kind))
        plain = all(kind == 0 for _, _, kind in self.fields)
        self.pick = itemgetter(*(tip for tip, _, _ in self.fields)) if plain else None

    def args(self, t):
        pick = self.pick
        if pick is not None:
            args = pick(t)
            return args if len(self.fields) > 1 else (args,)
        args = []
        for tip, length, kind in self.fields:
            if kind == 0:
                args.append(t[tip])
            elif kind == 1:
                args.append(list(t[tip:tip + length]))
            else:
                args.append(t[tip].rstrip(b"\x00"))       # a string ends at its first NUL pad
        return args


_DECODERS: dict = {}


def wire_index(cls) -> dict[str, int]:
    """Field name -> index of its first item in ``cls``'s unpacked wire tuple
    (:func:`wire_fields`), in wire order (``ordered_fieldnames``)."""
    index, at = {}, 0
    for name, count in zip(cls.ordered_fieldnames, cls.lengths):
        index[name] = at
        at += count
    return index


def wire_fields(cls, data: bytes) -> tuple:
    """The flat field tuple of the checked frame ``data`` of ``cls``, in wire order: arrays
    flattened, strings as their padded bytes, the payload's truncated zeros restored."""
    plen = data[1]
    size = cls.unpacker.size
    payload = data[10:10 + plen]
    if plen < size:
        payload += bytes(size - plen)
    elif plen > size:
        payload = payload[:size]
    return cls.unpacker.unpack(payload)


def decode_frame(data: bytes, cls=None, fields: tuple | None = None, verified: bool = False):
    """The message object ``MAVLink.decode`` makes of ``data``, or None.

    ``data`` must be exactly one unsigned MAVLink 2 frame (a ground station's UDP datagram);
    None for anything else, an unknown message or a bad CRC (pymavlink's parser then says what
    it is). Field values, header, payload, CRC and frame bytes are those pymavlink's decoder
    gives (tested on every common message), without its generic field loops. A caller that has
    already checked the frame (:func:`frame_class`) and unpacked it (:func:`wire_fields`) passes
    both; a signed frame (``frame_class(data, signed=True)``) must come with its class, and with
    ``verified`` if its signature was found good (``get_signed()`` and ``get_link_id()`` then
    say so, as after pymavlink's check).
    """
    if cls is None:
        cls = frame_class(data)
        if cls is None:
            return None
    msgid = cls.id
    decoder = _DECODERS.get(msgid)
    if decoder is None:
        decoder = _DECODERS[msgid] = _Decoder(cls)
    if fields is None:
        fields = wire_fields(cls, data)
    plen = data[1]
    msg = decoder.cls(*decoder.args(fields))
    msg._msgbuf = bytearray(data)
    incompat = data[2]
    tail = 2 + SIGNATURE_BLOCK_LEN if incompat & MAVLINK_IFLAG_SIGNED else 2
    msg._payload = msg._msgbuf[6:-tail]                   # sic: pymavlink's offset
    msg._crc = data[10 + plen] | (data[11 + plen] << 8)
    msg._header = mavlink.MAVLink_header(msgid, incompat, data[3], plen, data[4], data[5], data[6])
    if verified:
        msg._signed = True
        msg._link_id = data[-SIGNATURE_BLOCK_LEN]
    return msg


STATE = FastFrame(mavlink.MAVLink_hil_state_quaternion_message)
"""HIL_STATE_QUATERNION: time_usec, q w x y z, rates (3), lat, lon, alt, vx, vy, vz, ias, tas, acc (3)."""
ACTUATORS = FastFrame(mavlink.MAVLink_hil_actuator_controls_message)
"""HIL_ACTUATOR_CONTROLS: time_usec, flags, controls (16), mode."""


def clamp_unit(c: float) -> float:
    """``c`` clamped to [0, 1], a control's range; NaN and -0.0 give 0.0.

    Exactly ``min(1.0, max(0.0, c))`` (the codec test checks it), without two calls.
    """
    return c if 0.0 < c <= 1.0 else (1.0 if c > 1.0 else 0.0)


def is_one_frame(data: bytes) -> bool:
    """True if ``data`` is exactly one unsigned MAVLink 2 frame of a known message, CRC correct.

    The cheap test (no parser, no message object) of a datagram the autopilot relays
    without reading it: the simulator's ground truth. False says nothing more: ask
    :func:`parse_datagram`.
    """
    cls = frame_class(data)
    return cls is not None and data[1] <= cls.unpacker.size


def split_frames(data: bytes) -> list:
    """The MAVLink 2 frames of a datagram that holds several back to back (the imu rung's batch
    of a step, ``docs/protocol.md``), each as its own bytes, in order.

    ``[data]`` when it holds one frame, and also when the frames' lengths do not tile it exactly
    (garbage, a truncated frame, MAVLink 1): the caller's usual checks then judge it whole. Only
    the headers' lengths are read; each frame's CRC is checked where it is decoded.

    >>> one = STATE.encode(1, 51, *([0] * 19))
    >>> split_frames(one + one) == [one, one], split_frames(one) == [one]
    (True, True)
    >>> split_frames(one + one[:5]) == [one + one[:5]]
    True
    """
    n = len(data)
    frames = []
    start = 0
    while start < n:
        if n - start < 12 or data[start] != 0xFD:
            return [data]
        end = start + 12 + data[start + 1] + (
            SIGNATURE_BLOCK_LEN if data[start + 2] & MAVLINK_IFLAG_SIGNED else 0)
        if end > n:
            return [data]
        frames.append(data[start:end])
        start = end
    return frames if frames else [data]


def parse_datagram(data: bytes, signing=None) -> list:
    """The valid MAVLink messages of one UDP datagram, through pymavlink; [] for garbage.

    ``signing``: a pymavlink signing state the parser shares (a signed link's); what it refuses
    is not returned, and counted in its ``reject_count``.

    A fresh parser for every datagram: a datagram holds whole frames, and a parser
    kept from one datagram to the next would keep a truncated frame's bytes and swallow the start
    of the next datagram with them, from any sender. Frames that fail their CRC (pymavlink's
    BAD_DATA) and parser errors are dropped, and so are frames of message ids this dialect does
    not define: pymavlink passes them without a CRC check (it has no CRC_EXTRA for them), so one
    random datagram in eight that starts with a magic byte would otherwise be a "valid" message,
    and its sender a ground station the autopilot sends telemetry to, or the simulator's new
    autopilot (tests/test_sitl_fuzz.py found it).
    """
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    if signing is not None:
        parser.signing = signing
    try:
        msgs = parser.parse_buffer(data) or []
    except Exception:   # pymavlink raises several types on garbage; none may stop the caller
        return []
    return [m for m in msgs if m.get_type() != "BAD_DATA" and not isinstance(m, mavlink.MAVLink_unknown)]
