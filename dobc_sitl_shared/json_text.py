"""A message's recorded JSON text, built by code compiled once per message type.

The recorder stores each message as the JSON object ``{field: value, ..., "_raw": base64}``,
exactly what ``json.JSONEncoder(separators=(",", ":")).encode`` makes of the message's field
values, NaN and infinities as ``null`` (:func:`generic_json_text`). That generic path, a dict
and then the encoder, spends most of its time in arrays such as DEBUG_FLOAT_ARRAY's 58 floats
and ACTUATOR_OUTPUT_STATUS's 32, nearly all zeros. :func:`text_builder` compiles, per message
type, a builder of the same text that does less (``docs/performance.md`` has the numbers):

* one format string per message type with the keys already in it;
* an array's tail that MAVLink 2 truncated off the wire (the payload ends before it, so those
  bytes are zero) is written from a prepared ``,0.0,0.0...`` instead of one float repr each;
  the values are checked to be zero first, so a message built locally (whose values are the
  sender's, not the wire's) gets the same text as well;
* non-finite floats (NaN marks the unused parts of a set-point) become ``null`` in the text,
  in messages without strings; anything else unusual (a non-finite float beside a string, an
  int in a float field, a value of a type JSON does not take) goes the generic way, which
  gives the reference text or raises as before.

For a message without strings the recorder takes the whole record, ``,"_raw":`` and the
frame's base64 included, from one C call (:func:`wire_bytes_builder`, ``json_text`` of
``dobc_sitl_shared/_framing.c``: the same bytes, the floats through CPython's own repr).

``tests/test_json_text.py`` checks the text equals the generic path's on every message of the
common dialect, parsed and built locally, with random, zero, NaN and infinite contents.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable
from json.encoder import encode_basestring_ascii
from operator import attrgetter
from typing import Any

from dobc_sitl_shared.hil_codec import TWIN, wire_index

__all__ = ["generic_json_text", "text_builder", "wire_bytes_builder", "wire_text_builder"]

_to_json = json.JSONEncoder(separators=(",", ":")).encode
_FLOAT_TYPES = frozenset({"float", "double"})


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def generic_json_text(names: tuple[str, ...], values: tuple, raw_b64: str) -> str:
    """The reference: the fields and ``_raw`` through ``json``, non-finite floats as null."""
    fields = dict(zip(names, values))
    fields["_raw"] = raw_b64
    text = _to_json(fields)
    # Cheap test first: only messages that print a non-finite float (or a string that happens
    # to contain the word) pay for the exact replacement.
    if "NaN" in text or "Infinity" in text:
        text = _to_json({k: _finite_or_none(v) for k, v in fields.items()})
    return text


class _Fallback(Exception):
    """The compiled text cannot be trusted for this message: take the generic path."""


def _wire_string(raw: bytes) -> str:
    """A char field's attribute as pymavlink's decoder makes it from the padded bytes."""
    return raw.split(b"\x00", 1)[0].decode("ascii", errors="replace")


def _wire_offsets(msg_class: type) -> dict[str, tuple[int, int]]:
    """Field name -> (byte offset in the payload, size of one element)."""
    # The struct format has one group of items per wire field, in wire order: "Q", "58f", "10s".
    groups, count = [], ""
    for ch in msg_class.unpacker.format.lstrip("<"):
        if ch.isdigit():
            count += ch
        else:
            groups.append((int(count or 1), struct.calcsize("<" + ch)))
            count = ""
    result, offset = {}, 0
    for name, (count, size) in zip(msg_class.ordered_fieldnames, groups):
        result[name] = (offset, size)
        offset += count * size
    return result


def _compile(msg_class: type, from_wire: bool = False):
    """``text(m, plen)`` for one message class (the fields part of the text).

    ``m`` is the message object, or with ``from_wire`` its unpacked wire tuple
    (``hil_codec.wire_fields``), whose values are the ones pymavlink's decoder puts in the
    object's attributes (strings: the bytes up to the first NUL, as ASCII).
    """
    lengths = dict(zip(msg_class.ordered_fieldnames, msg_class.array_lengths))
    wire = _wire_offsets(msg_class)
    starts = wire_index(msg_class)
    parts, args, body, consts = [], [], [], {}
    for k, (name, mav_type) in enumerate(zip(msg_class.fieldnames, msg_class.fieldtypes)):
        key = encode_basestring_ascii(name) + ":"
        n = lengths.get(name, 0)
        tip = starts[name]
        value = f"m[{tip}]" if from_wire else f"m.{name}"
        if mav_type == "char":
            parts.append(key + "%s")
            args.append(f"_s(_c({value}))" if from_wire else f"_s({value})")
        elif n == 0:
            if mav_type in _FLOAT_TYPES:
                parts.append(key + "%s")
                args.append(f"_f({value})")
            else:
                parts.append(key + "%d")
                args.append(value)
        else:
            rep = "_f" if mav_type in _FLOAT_TYPES else "_i"
            zero = "0.0" if mav_type in _FLOAT_TYPES else "0"
            offset, size = wire[name]
            consts[f"_Z{k}"] = ",".join([zero] * n)                       # all zero
            consts[f"_T{k}"] = tuple("," + ",".join([zero] * j) for j in range(n + 1))
            body += [
                f"a = m[{tip}:{tip + n}]" if from_wire else f"a = m.{name}",
                f"j = (plen - {offset} + {size - 1}) // {size}",          # significant items
                f"if j < {n}:",
                "    if j < 0: j = 0",
            ]
            if not from_wire:    # a message built locally may hold values the wire made zero
                body.append(f"    if _any(a[j:]): j = {n}")
            body += [
                f"if j >= {n}: s{k} = _j(_map({rep}, a))",
                f"elif j == 0: s{k} = _Z{k}",
                f"else: s{k} = _j(_map({rep}, a[:j])) + _T{k}[{n} - j]",
            ]
            parts.append(key + "[%s]")
            args.append(f"s{k}")
    template = "{" + ",".join(parts)
    # A key that contains the letters (GENERATOR_STATUS.time_until_maintenance) makes the cheap
    # non-finite test below always true: count the letters in the keys instead.
    static = template.count("nan") + template.count("inf")
    check = (
        "'nan' in t or 'inf' in t"
        if static == 0
        else f"t.count('nan') + t.count('inf') != {static}"
    )
    lines = ["def text(m, plen):"]
    lines += ["    " + line for line in body]
    lines.append(f"    t = {template!r} % ({', '.join(args)},)")
    if static == 0 and "char" not in msg_class.fieldtypes:
        # Only float reprs can hold the letters: nan, inf, -inf become JSON's null in place.
        lines.append(f"    if {check}: t = t.replace('-inf', 'null').replace('inf', 'null')"
                     ".replace('nan', 'null')")
    else:
        lines.append(f"    if {check}: raise _Fallback")      # a string may hold them too
    lines.append("    return t")
    source = "\n".join(lines)
    scope = {
        "_f": float.__repr__, "_i": int.__repr__, "_s": encode_basestring_ascii, "_j": ",".join,
        "_map": map, "_any": any, "_Fallback": _Fallback, "_c": _wire_string, **consts,
    }
    exec(compile(source, f"<json_text {msg_class.msgname}>", "exec"), scope)  # noqa: S102
    return scope["text"]


def text_builder(msg_class: type) -> Callable[[Any, bytes, str], str]:
    """``build(msg, raw, raw_b64)``: the recorded JSON text of one message of ``msg_class``.

    ``raw`` is the message's MAVLink frame (its payload length says which array tails are
    zero), ``raw_b64`` the same in base64, the value of ``_raw``. The text equals
    :func:`generic_json_text` of the message's fields, which it falls back on when in doubt.
    """
    names = tuple(msg_class.fieldnames)
    getter = attrgetter(*names)
    values = getter if len(names) > 1 else (lambda m: (getter(m),))
    compiled = _compile(msg_class)

    def build(msg: Any, raw: bytes, raw_b64: str) -> str:
        try:
            return compiled(msg, raw[1]) + ',"_raw":"' + raw_b64 + '"}'
        except (_Fallback, TypeError, ValueError, AttributeError):
            return generic_json_text(names, values(msg), raw_b64)

    return build


def wire_text_builder(msg_class: type) -> Callable[[tuple, bytes, str], str | None]:
    """``build(fields, raw, raw_b64)``: the same text as :func:`text_builder`'s for the message
    pymavlink would decode from ``raw``, made from its unpacked wire tuple ``fields``
    (``hil_codec.wire_fields``) without building the message object; None where the compiled
    code cannot vouch for the text (the caller then builds the object and uses
    :func:`text_builder`)."""
    compiled = _compile(msg_class, from_wire=True)

    def build(fields: tuple, raw: bytes, raw_b64: str) -> str | None:
        try:
            return compiled(fields, raw[1]) + ',"_raw":"' + raw_b64 + '"}'
        except (_Fallback, TypeError, ValueError, AttributeError):
            return None

    return build


def _wire_spec(msg_class: type) -> bytes | None:
    """What the C ``json_text`` needs to write :func:`wire_text_builder`'s record of
    ``msg_class`` (``dobc_sitl_shared/_framing.c`` says the layout), or None for a message with a
    string (its text stays Python's). The fields in the text's order (``fieldnames``), each with
    its struct code, its key as the template has it, its wire offset and its item count (0: a
    scalar), as :func:`_compile` reads them."""
    groups, count = [], ""
    for ch in msg_class.unpacker.format.lstrip("<"):
        if ch.isdigit():
            count += ch
        else:
            groups.append(ch)
            count = ""
    if any(code in "sc" for code in groups):
        return None
    code_of = dict(zip(msg_class.ordered_fieldnames, groups))
    lengths = dict(zip(msg_class.ordered_fieldnames, msg_class.array_lengths))
    wire = _wire_offsets(msg_class)
    spec = [struct.pack("<HH", msg_class.unpacker.size, len(msg_class.fieldnames))]
    for name in msg_class.fieldnames:
        key = (encode_basestring_ascii(name) + ":").encode("ascii")
        spec.append(struct.pack("<BBHH", ord(code_of[name]), len(key), wire[name][0],
                                lengths.get(name, 0)) + key)
    return b"".join(spec)


def wire_bytes_builder(msg_class: type) -> Callable[[bytes], bytes | None] | None:
    """``build(raw)``: the record :class:`~dobc_sitl_shared.recorder.Recorder` writes for the
    checked frame ``raw`` of ``msg_class`` (``wire_text_builder``'s text with ``raw``'s base64,
    encoded), in one C call; None where the C twin is not used (not built, DOBC_PURE_PYTHON, or
    written for another version of this Python) or the message has a string."""
    spec = _wire_spec(msg_class)
    if spec is None or not TWIN.available():
        return None
    json_text = TWIN.module.json_text
    return lambda raw: json_text(spec, raw)
