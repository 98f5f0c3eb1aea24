"""STATUSTEXT: 50-character chunks with id/chunk_seq, NUL-terminated last chunk, ASCII only."""
from gcs_wire import Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.statustext import StatusText


def sent(*texts):
    wire = Wire()
    st = StatusText(wire.send)
    for text in texts:
        st(mavlink.MAV_SEVERITY_WARNING, text)
    return wire.sent


def test_short_text_is_one_unchunked_message():
    (m,) = sent("Arming denied")
    assert (m.text, m.id, m.chunk_seq, m.severity) == ("Arming denied", 0, 0, mavlink.MAV_SEVERITY_WARNING)


def test_exactly_50_characters_fits_without_nul():
    (m,) = sent("x" * 50)
    assert m.text == "x" * 50 and m.id == 0


def test_long_text_is_chunked_and_reassembles():
    text = "".join(chr(65 + k % 26) for k in range(120))
    msgs = sent(text)
    assert [m.chunk_seq for m in msgs] == [0, 1, 2] and len({m.id for m in msgs}) == 1
    assert msgs[0].id != 0 and "".join(m.text for m in msgs) == text


def test_multiple_of_50_gets_an_empty_terminating_chunk():
    msgs = sent("y" * 100)
    assert [len(m.text) for m in msgs] == [50, 50, 0]


def test_ids_differ_between_texts_and_non_ascii_replaced():
    a, b = sent("a" * 60, "b" * 60)[::2]
    assert a.id != b.id
    (m,) = sent("Höhe 5 m")
    assert m.text == "H?he 5 m"


def test_very_long_text_is_cut():
    msgs = sent("z" * 2000)
    assert len(msgs) == 10 and msgs[-1].text.endswith("...")
