"""Parameter protocol over a tiny ParameterTable, with real MAVLink bytes in between."""
import math
import struct

import pytest
from gcs_wire import AP_COMP, AP_SYS, Wire
from pymavlink.dialects.v20 import common as mavlink

from autopilot.parameters import ParamError, ParameterTable, ParamSpec
from autopilot.services.params import ParamService, decode_value, encode_value
from autopilot.services.statustext import StatusText

LONG = "ABCDEFGHIJKLMNOP"          # exactly 16 characters: no NUL on the wire


def make_table():
    return ParameterTable([
        ParamSpec("BS_PHI_A1", 0.1, 0.0, 10.0, "float", "gain", "Table A2"),
        ParamSpec("DOB_OBSERVER", 1, 0, 5, "int", "observer", "design"),
        ParamSpec(LONG, -3, -100, 100, "int", "long name", "test"),
        ParamSpec("K_NEG", -2.5, -5.0, 5.0, "float", "negative", "test"),
        ParamSpec("K5", 5.0, 0.0, 10.0, "float", "", "test"),
    ])


@pytest.fixture
def link():
    wire = Wire()
    table = make_table()
    service = ParamService(table, wire.send, StatusText(wire.send), per_poll=2, min_interval_s=0.01)
    return wire, table, service


def as_int(pv):
    return struct.unpack("<i", struct.pack("<f", pv.param_value))[0]


def test_request_list_streams_all_paced(link):
    wire, table, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_request_list_message(AP_SYS, AP_COMP)), 0, 0.0)
    assert wire.take() == []                           # nothing until polled
    service.poll(0.0)
    assert [m.param_index for m in wire.take()] == [0, 1]
    service.poll(0.005)                                # within min_interval_s: nothing
    assert wire.take() == []
    service.poll(0.01)
    service.poll(0.02)
    service.poll(0.03)
    msgs = wire.take()
    assert [m.param_index for m in msgs] == [2, 3, 4]
    assert not service.streaming
    assert all(m.param_count == 5 for m in msgs)
    assert msgs[0].param_id == LONG and len(msgs[0].param_id) == 16
    assert msgs[0].param_type == mavlink.MAV_PARAM_TYPE_INT32 and as_int(msgs[0]) == -3
    assert msgs[1].param_id == "K_NEG" and msgs[1].param_value == -2.5


def test_new_list_request_restarts_stream(link):
    wire, _, service = link
    req = wire.from_gcs(mavlink.MAVLink_param_request_list_message(AP_SYS, AP_COMP))
    service.handle(req, 0, 0.0)
    service.poll(0.0)
    service.handle(req, 0, 0.0)
    service.poll(1.0)
    assert [m.param_index for m in wire.take()] == [0, 1, 0, 1]


def test_read_by_index_and_by_id(link):
    wire, _, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_request_read_message(AP_SYS, AP_COMP, b"", 1)), 0, 0.0)
    (pv,) = wire.take()
    assert (pv.param_id, pv.param_index, as_int(pv)) == ("DOB_OBSERVER", 1, 1)
    service.handle(wire.from_gcs(mavlink.MAVLink_param_request_read_message(
        AP_SYS, AP_COMP, LONG.encode(), -1)), 0, 0.0)
    (pv,) = wire.take()
    assert (pv.param_id, pv.param_index) == (LONG, 2)
    # Index wins over a wrong name, as the guide says.
    service.handle(wire.from_gcs(mavlink.MAVLink_param_request_read_message(
        AP_SYS, AP_COMP, b"NONSENSE", 0)), 0, 0.0)
    assert wire.take()[0].param_id == "BS_PHI_A1"


@pytest.mark.parametrize("param_id, index", [(b"NOPE", -1), (b"", 5), (b"", 300)])
def test_read_unknown_is_explained(link, param_id, index):
    wire, _, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_request_read_message(AP_SYS, AP_COMP, param_id, index)), 0, 0.0)
    assert wire.types() == ["STATUSTEXT"]


def test_set_float_accepted(link):
    wire, table, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(
        AP_SYS, AP_COMP, b"BS_PHI_A1", 2.5, mavlink.MAV_PARAM_TYPE_REAL32)), 0, 0.0)
    (pv,) = wire.take()
    assert (pv.param_id, pv.param_value, pv.param_index, pv.param_count) == ("BS_PHI_A1", 2.5, 0, 5)
    assert table.get("BS_PHI_A1") == 2.5


def test_set_int_bytewise(link):
    wire, table, service = link
    value, ptype = encode_value(4, True)
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(AP_SYS, AP_COMP, b"DOB_OBSERVER",
                                                                   value, ptype)), 0, 0.0)
    (pv,) = wire.take()
    assert pv.param_type == mavlink.MAV_PARAM_TYPE_INT32 and as_int(pv) == 4
    assert table.get("DOB_OBSERVER") == 4 and isinstance(table.get("DOB_OBSERVER"), int)
    # 4 as a bytewise int is a denormal float (5.6e-45), nothing like 4.0:
    assert 0.0 < pv.param_value < 1e-40


def test_set_int_with_16_char_name_and_negative_value(link):
    wire, table, service = link
    value, ptype = encode_value(-42, True)
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(AP_SYS, AP_COMP, LONG.encode(),
                                                                   value, ptype)), 0, 0.0)
    (pv,) = wire.take()
    assert pv.param_id == LONG and as_int(pv) == -42 and table.get(LONG) == -42


def test_set_int_param_with_integral_real32(link):
    wire, table, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(
        AP_SYS, AP_COMP, b"DOB_OBSERVER", 3.0, mavlink.MAV_PARAM_TYPE_REAL32)), 0, 0.0)
    assert as_int(wire.take()[0]) == 3 and table.get("DOB_OBSERVER") == 3


@pytest.mark.parametrize("name, value, ptype, old", [
    (b"DOB_OBSERVER", encode_value(9, True)[0], mavlink.MAV_PARAM_TYPE_INT32, 1),   # out of range
    (b"DOB_OBSERVER", 2.5, mavlink.MAV_PARAM_TYPE_REAL32, 1),                        # not integral
    (b"BS_PHI_A1", 11.0, mavlink.MAV_PARAM_TYPE_REAL32, 0.1),
    (b"BS_PHI_A1", math.nan, mavlink.MAV_PARAM_TYPE_REAL32, 0.1),
    (b"BS_PHI_A1", 1.0, mavlink.MAV_PARAM_TYPE_REAL64, 0.1),                         # cannot fit
])
def test_refused_set_answers_old_value_and_reason(link, name, value, ptype, old):
    wire, table, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(AP_SYS, AP_COMP, name, value, ptype)), 0, 0.0)
    text, pv = wire.take("STATUSTEXT"), wire.take("PARAM_VALUE")
    assert len(text) == 1 and text[0].text.startswith(name.decode())
    assert len(pv) == 1 and pv[0].param_id == name.decode()
    got = as_int(pv[0]) if pv[0].param_type == mavlink.MAV_PARAM_TYPE_INT32 else pv[0].param_value
    assert got == pytest.approx(old) and table.get(name.decode()) == old


def test_listener_refusal_restores_and_reports(link):
    wire, table, service = link

    def listener(name, value):
        if name == "K5" and value > 8.0:
            raise ParamError("unstable filter")
    table.subscribe(listener)
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(
        AP_SYS, AP_COMP, b"K5", 9.0, mavlink.MAV_PARAM_TYPE_REAL32)), 0, 0.0)
    assert wire.take("STATUSTEXT")[0].text == "K5: unstable filter"
    assert wire.take("PARAM_VALUE")[0].param_value == 5.0 and table.get("K5") == 5.0


def test_set_unknown_name_explained_without_param_value(link):
    wire, _, service = link
    service.handle(wire.from_gcs(mavlink.MAVLink_param_set_message(
        AP_SYS, AP_COMP, b"MIS_TAKEOFF_ALT", 2.0, mavlink.MAV_PARAM_TYPE_REAL32)), 0, 0.0)
    assert wire.types() == ["STATUSTEXT"]


@pytest.mark.parametrize("value, ptype", [
    (0, mavlink.MAV_PARAM_TYPE_INT32), (-1, mavlink.MAV_PARAM_TYPE_INT32),
    (2**31 - 1, mavlink.MAV_PARAM_TYPE_INT32), (-2**31, mavlink.MAV_PARAM_TYPE_INT32),
    (200, mavlink.MAV_PARAM_TYPE_UINT8), (-100, mavlink.MAV_PARAM_TYPE_INT8),
    (60000, mavlink.MAV_PARAM_TYPE_UINT16), (-30000, mavlink.MAV_PARAM_TYPE_INT16),
    (4_000_000_000, mavlink.MAV_PARAM_TYPE_UINT32),
])
def test_bytewise_decode_of_each_integer_type_through_the_wire(value, ptype):
    # What a PX4-style GCS sends: the integer's bytes in the float field.
    fmt = {1: "<B3x", 2: "<b3x", 3: "<H2x", 4: "<h2x", 5: "<I", 6: "<i"}[ptype]
    raw = struct.unpack("<f", struct.pack(fmt, value))[0]
    msg = Wire().from_gcs(mavlink.MAVLink_param_set_message(AP_SYS, AP_COMP, b"X", raw, ptype))
    assert decode_value(msg.param_value, msg.param_type) == value
