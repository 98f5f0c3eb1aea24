"""The recorder's compiled JSON text equals the generic json path's, on every common message."""

import base64
import json
import math
import random

import pytest
from mavlink_samples import random_value
from pymavlink.dialects.v20 import common as mavlink

from dobc_sitl_shared.hil_codec import decode_frame, wire_fields
from dobc_sitl_shared.json_text import (
    _compile,
    _Fallback,
    generic_json_text,
    text_builder,
    wire_bytes_builder,
    wire_text_builder,
)


def _reference(msg, frame):
    names = tuple(type(msg).fieldnames)
    return generic_json_text(names, tuple(getattr(msg, n) for n in names),
                             base64.b64encode(frame).decode("ascii"))


def _ours(msg, frame):
    return text_builder(type(msg))(msg, frame, base64.b64encode(frame).decode("ascii"))


@pytest.mark.parametrize("odd", [False, True], ids=["finite", "odd floats"])
def test_same_text_as_json_for_every_common_message_parsed_and_built(odd):
    rng = random.Random(31 + odd)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    compiled_hits = checked = 0
    for cls in mavlink.mavlink_map.values():
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
        compiled = _compile(cls)
        for _ in range(12):
            args = [random_value(rng, t, lengths[f], odd) for f, t in zip(cls.fieldnames, cls.fieldtypes)]
            built = cls(*args)
            frame = bytes(built.pack(mav))
            parsed = decode_frame(frame)
            for msg in (built, parsed):
                assert _ours(msg, frame) == _reference(msg, frame), cls.msgname
                checked += 1
                try:
                    compiled(msg, frame[1])
                except (_Fallback, TypeError):
                    continue
                compiled_hits += 1
    assert checked > 2 * 12 * 200
    if not odd:
        assert compiled_hits == checked                  # the compiled code made every text
    else:
        assert 0.3 * checked < compiled_hits < checked   # non-finite values went the generic way


def test_zero_tails_are_read_from_the_wire_but_checked_against_the_values():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    data = [0.25, -1.5, 3.0] + [0.0] * 55
    msg = mavlink.MAVLink_debug_float_array_message(123456, b"DIST_EST", 2, data)
    frame = bytes(msg.pack(mav))
    assert frame[1] == 20 + 3 * 4                       # the wire dropped the 55 zeros
    text = _ours(decode_frame(frame), frame)
    assert json.loads(text)["data"] == data and text == _reference(decode_frame(frame), frame)
    # A locally built message whose tail packs to zero bytes but is not zero: 1e-50 is 0 as a
    # float32, and the recorder keeps the sender's value, as the json path does.
    tiny = mavlink.MAVLink_debug_float_array_message(1, b"X", 1, [1.0] + [0.0] * 56 + [1e-50])
    frame = bytes(tiny.pack(mav))
    assert frame[1] == 20 + 4
    assert json.loads(_ours(tiny, frame))["data"][-1] == 1e-50
    assert _ours(tiny, frame) == _reference(tiny, frame)
    # All zero, and negative zero, which is not zero on the wire.
    for arr in ([0.0] * 58, [-0.0] * 58, [0.0] * 57 + [-0.0]):
        m = mavlink.MAVLink_debug_float_array_message(1, b"Z", 1, arr)
        frame = bytes(m.pack(mav))
        assert _ours(m, frame) == _reference(m, frame) == _ours(decode_frame(frame), frame)


def test_non_finite_floats_become_null_and_odd_types_go_the_generic_way():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    att = mavlink.MAVLink_attitude_target_message(5, 7, [1.0, math.nan, 0.0, 0.0],
                                                  math.inf, -math.inf, 0.0, 0.5)
    frame = bytes(att.pack(mav))
    fields = json.loads(_ours(att, frame))
    assert fields["q"] == [1.0, None, 0.0, 0.0] and fields["body_roll_rate"] is None
    assert fields["body_pitch_rate"] is None and fields["thrust"] == 0.5
    assert _ours(att, frame) == _reference(att, frame)
    assert _ours(att, frame).startswith(_compile(type(att))(att, frame[1]))   # no fallback
    # An int in a float field (what a caller may pass; the wire has the float): json's "0".
    ints = mavlink.MAVLink_attitude_message(1, 0, 1, 2, 0.0, 0.0, 0.0)
    frame = bytes(ints.pack(mav))
    assert _ours(ints, frame) == _reference(ints, frame)
    assert '"roll":0,"pitch":1' in _ours(ints, frame)
    # A key that contains "nan" (GENERATOR_STATUS.time_until_maintenance) still compiles.
    gen = mavlink.MAVLink_generator_status_message(1, 2, 3.0, 4.0, 5.0, 6.0, 7, 8.0, 9, 10, 11)
    frame = bytes(gen.pack(mav))
    assert _ours(gen, frame).startswith(_compile(type(gen))(gen, frame[1]))   # no fallback
    assert _ours(gen, frame) == _reference(gen, frame)


@pytest.mark.parametrize("odd", [False, True], ids=["finite", "odd floats"])
def test_the_c_record_is_the_python_record_of_every_common_message_without_strings(odd):
    """``_framing.c``'s json_text (wire_bytes_builder) against the recorder's Python record of
    the decoded frame and the generic json path: random contents, NaN and infinities, zero
    tails cut by MAVLink 2, and a frame with a signature block after its CRC."""
    if wire_bytes_builder(mavlink.MAVLink_hil_sensor_message) is None:
        pytest.skip("dobc_sitl_shared/_framing.c is not built or not used")
    rng = random.Random(47 + odd)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    covered = checked = 0
    for cls in mavlink.mavlink_map.values():
        build = wire_bytes_builder(cls)
        if build is None:
            assert "s" in cls.unpacker.format or "c" in cls.unpacker.format, cls.msgname
            continue
        covered += 1
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
        wire = wire_text_builder(cls)
        for k in range(12):
            args = [random_value(rng, t, lengths[f], odd) for f, t in zip(cls.fieldnames, cls.fieldtypes)]
            if k == 0:      # all zero: the payload cut to one byte
                args = [[0] * len(a) if isinstance(a, list) else 0 for a in args]
            frame = bytes(cls(*args).pack(mav))
            if k == 1:      # a signature block after the CRC: in _raw, not in the fields
                frame += bytes(rng.randrange(256) for _ in range(13))
            b64 = base64.b64encode(frame).decode("ascii")
            want = _reference(decode_frame(frame[:12 + frame[1]]), frame)
            fields = wire_fields(cls, frame)
            assert build(frame) == want.encode(), cls.msgname
            assert wire(fields, frame, b64) in (want, None), cls.msgname
            checked += 1
    assert covered >= 180 and checked == 12 * covered
