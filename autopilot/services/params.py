"""The MAVLink parameter protocol over the :class:`autopilot.parameters.ParameterTable`.

* PARAM_REQUEST_LIST: every parameter as PARAM_VALUE, in the table's fixed order, paced (at most
  ``per_poll`` per :meth:`ParamService.poll` and one batch per ``min_interval_s`` of wall time)
  so a burst never floods a slow link. A new request restarts the stream.
* PARAM_REQUEST_READ: one PARAM_VALUE at once, by ``param_index`` when it is >= 0, else by
  ``param_id``.
* PARAM_SET: always answered with PARAM_VALUE, carrying the value now in force: the new one, or
  the old one when the table refused (out of range, wrong type, rejected by a listener), with
  the reason as STATUSTEXT. An unknown name has no value to answer with: STATUSTEXT only.
* ``param_id``: up to 16 characters, with no NUL when exactly 16 (pymavlink pads and strips).
* Encoding: float parameters travel as MAV_PARAM_TYPE_REAL32. Integer parameters travel
  **bytewise** (PX4 style, advertised as MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE in
  AUTOPILOT_VERSION): the int32 is sent as MAV_PARAM_TYPE_INT32 with its four bytes in the float
  field. Incoming values are decoded by the type the GCS states (bytewise for integer types, the
  plain float for REAL32) and then converted by the table, so an integral REAL32 also sets an
  integer parameter. Limitation: pymavlink moves the float through a Python float (double),
  which quiets signalling NaNs, so the int32 values whose bit patterns are signalling NaNs
  (-8388607 ... -4194305 and 2139095041 ... 2143289343) cannot cross; no parameter of ours has
  such a range.
"""
from __future__ import annotations

import struct
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.parameters import ParamError, ParameterTable
from autopilot.services.statustext import StatusText

__all__ = ["ParamService", "encode_value", "decode_value"]

# Bytewise layouts of the integer MAV_PARAM_TYPEs inside the 4 bytes of param_value.
_BYTEWISE = {
    mavlink.MAV_PARAM_TYPE_UINT8: "<B3x", mavlink.MAV_PARAM_TYPE_INT8: "<b3x",
    mavlink.MAV_PARAM_TYPE_UINT16: "<H2x", mavlink.MAV_PARAM_TYPE_INT16: "<h2x",
    mavlink.MAV_PARAM_TYPE_UINT32: "<I", mavlink.MAV_PARAM_TYPE_INT32: "<i",
}
_FLOAT = struct.Struct("<f")
_INT32 = struct.Struct("<i")


def encode_value(value: float | int, is_int: bool) -> tuple[float, int]:
    """``(param_value, param_type)`` for PARAM_VALUE.

    Parameters
    ----------
    value : float or int
        The parameter's value.
    is_int : bool
        True for integer parameters: INT32, bytewise; else REAL32.

    Examples
    --------
    >>> encode_value(1, True)[1] == mavlink.MAV_PARAM_TYPE_INT32
    True
    >>> decode_value(*encode_value(-7, True))
    -7
    """
    if is_int:
        return _FLOAT.unpack(_INT32.pack(int(value)))[0], mavlink.MAV_PARAM_TYPE_INT32
    return float(value), mavlink.MAV_PARAM_TYPE_REAL32


def decode_value(param_value: float, param_type: int) -> float | int:
    """The number a PARAM_SET carries, read according to its ``param_type``.

    Raises
    ------
    ParamError
        For the 64-bit types, which cannot fit in the float field, and unknown types.
    """
    if param_type == mavlink.MAV_PARAM_TYPE_REAL32:
        return param_value
    layout = _BYTEWISE.get(param_type)
    if layout is None:
        raise ParamError(f"param_type {param_type} unsupported")
    return struct.unpack(layout, _FLOAT.pack(param_value))[0]


class ParamService:
    """Serves one :class:`ParameterTable` to ground stations.

    Parameters
    ----------
    table : ParameterTable
        The parameters; their set and order must not change while the service runs.
    send : callable
        ``send(msg)`` with a pymavlink message object.
    statustext : StatusText
        Where refusals are explained.
    per_poll : int
        Most PARAM_VALUE messages of a list stream sent by one :meth:`poll`.
    min_interval_s : float
        Least wall time between two batches of a list stream, s.
    """

    HANDLED = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
    """Message types :meth:`handle` takes."""

    def __init__(self, table: ParameterTable, send: Callable[[mavlink.MAVLink_message], None],
                 statustext: StatusText, *, per_poll: int = 4, min_interval_s: float = 0.001):
        self._table = table
        self._send = send
        self._text = statustext
        self._per_poll = per_poll
        self._min_interval_s = min_interval_s
        self._names = table.names()
        self._is_int = [table.spec(n).type == "int" for n in self._names]
        self._ids = [n.encode("ascii") for n in self._names]
        self._next_index = len(self._names)      # next index of the list stream; len = idle
        self._next_batch_s = -float("inf")
        self._setting = False
        table.subscribe(self._on_change)

    def _on_change(self, name: str, value) -> None:
        """A value the autopilot changed itself (not by a PARAM_SET): tell the ground stations,
        as PX4 does, so their copies stay true."""
        if not self._setting:
            self._send_value(self._table.index(name))

    @property
    def streaming(self) -> bool:
        """True while a PARAM_REQUEST_LIST stream is still being sent."""
        return self._next_index < len(self._names)

    def handle(self, msg: mavlink.MAVLink_message, now_sim_us: int, now_wall_s: float) -> None:
        """Process one parameter message addressed to us (the router checked the target ids)."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            self._next_index = 0
        elif kind == "PARAM_REQUEST_READ":
            self._read(msg)
        else:
            self._set(msg)

    def poll(self, now_wall_s: float) -> None:
        """Send the next few PARAM_VALUE messages of a list stream, if one is running."""
        if self._next_index >= len(self._names) or now_wall_s < self._next_batch_s:
            return
        end = min(self._next_index + self._per_poll, len(self._names))
        for index in range(self._next_index, end):
            self._send_value(index)
        self._next_index = end
        self._next_batch_s = now_wall_s + self._min_interval_s

    def _read(self, msg) -> None:
        if msg.param_index >= 0:
            if msg.param_index >= len(self._names):
                self._text(mavlink.MAV_SEVERITY_WARNING, f"No parameter #{msg.param_index}")
                return
            self._send_value(msg.param_index)
        elif msg.param_id in self._table:
            self._send_value(self._table.index(msg.param_id))
        else:
            self._text(mavlink.MAV_SEVERITY_WARNING, f"Unknown parameter {msg.param_id[:16]}")

    def _set(self, msg) -> None:
        name = msg.param_id
        if name not in self._table:
            self._text(mavlink.MAV_SEVERITY_WARNING, f"Unknown parameter {name[:16]}")
            return
        self._setting = True
        try:
            self._table.set(name, decode_value(msg.param_value, msg.param_type))
        except ParamError as err:
            reason = err.reason if err.reason.startswith(name) else f"{name}: {err.reason}"
            self._text(mavlink.MAV_SEVERITY_WARNING, reason)
        finally:
            self._setting = False
        self._send_value(self._table.index(name))     # the value in force, new or old

    def _send_value(self, index: int) -> None:
        value, param_type = encode_value(self._table.get(self._names[index]), self._is_int[index])
        self._send(mavlink.MAVLink_param_value_message(self._ids[index], value, param_type,
                                                       len(self._names), index))
