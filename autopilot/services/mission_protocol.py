"""The MAVLink mission microservice: upload, download, clear, set current, progress.

Behaviour follows the MAVLink guide (mission protocol), PX4-like where the guide leaves a choice:

Upload (GCS -> vehicle)
    MISSION_COUNT -> MISSION_REQUEST_INT(0) -> MISSION_ITEM_INT(0) -> ... -> MISSION_ACK. Each item
    is validated and converted as it arrives (:func:`autopilot.navigation.mission.item_from_wire`);
    the new mission replaces the old one only when the last item has arrived and the vehicle
    accepted it (:meth:`Vehicle.set_mission`). Any failure keeps the old mission: an invalid item
    (answered with its MAV_MISSION_RESULT, and the reason as STATUSTEXT), an error or cancel ACK
    from the GCS, or a timeout. A request not answered within ``item_timeout_s`` (250 ms) is sent
    again, up to ``max_retries`` (5) times; the transfer is cancelled (ACK OPERATION_CANCELLED)
    when they are used up or ``protocol_timeout_s`` (1.5 s) passed without progress. An item out
    of sequence is ignored and the expected one requested again at once. A MISSION_COUNT from the
    same GCS restarts the upload; from another GCS while busy it gets MAV_MISSION_ERROR. Legacy
    clients: MISSION_ITEM (float) is accepted like MISSION_ITEM_INT, and after one the requests
    switch to MISSION_REQUEST (also after an ACK UNSUPPORTED to our MISSION_REQUEST_INT). A
    MISSION_COUNT of 0 clears the mission. At most ``max_items`` (1000) items (else NO_SPACE).
Download (vehicle -> GCS)
    MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT(seq) -> MISSION_ITEM_INT(seq) ...
    -> MISSION_ACK. Items are returned exactly as uploaded (raw fields), MISSION_REQUEST answered
    with MISSION_ITEM. The GCS drives retries; the vehicle drops the transfer after
    ``download_timeout_s`` (5 s, PX4's) without a request.
Clear
    MISSION_CLEAR_ALL -> MISSION_ACK.
Set current
    MISSION_SET_CURRENT -> MISSION_CURRENT (the resulting current item, unchanged on failure,
    with the reason as STATUSTEXT); the command DO_SET_MISSION_CURRENT uses :meth:`set_current`.
Mission types
    Only MAV_MISSION_TYPE_MISSION (0) is stored. Fence and rally uploads get
    MAV_MISSION_UNSUPPORTED; their downloads get MISSION_COUNT 0 (we have none, truthfully);
    clearing them is accepted.
Progress
    The navigator calls :meth:`on_current`, :meth:`on_reached` and :meth:`on_complete`; they send
    MISSION_CURRENT (with ``mission_state``) and MISSION_ITEM_REACHED. MISSION_CURRENT also
    streams at 1 Hz through the telemetry scheduler (:meth:`mission_current_message`).

Timeouts run on wall time: the GCS counts its own timeouts on its wall clock.
"""
from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.navigation.mission import GLOBAL_FRAMES, MissionItem, MissionItemError, item_from_wire
from autopilot.services.statustext import StatusText
from autopilot.services.vehicle_api import AutoSubMode, MainMode, Vehicle

__all__ = ["MissionProtocol"]

_INT32_MAX = 2**31 - 1          # MISSION_ITEM_INT's "unset" x/y
_INT32_MIN = -2**31
_UINT16_MAX = 0xFFFF
_TYPE_MISSION = mavlink.MAV_MISSION_TYPE_MISSION
_OTHER_TYPES = (mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY)

_IDLE, _RECEIVING, _SENDING = "idle", "receiving", "sending"


def _int_scale(frame: int) -> float:
    """Scale of MISSION_ITEM_INT's integer x/y: degE7, metres x 1e4 for local frames, else 1."""
    if frame in GLOBAL_FRAMES:
        return 1e-7
    if frame == mavlink.MAV_FRAME_MISSION:
        return 1.0
    return 1e-4


def _from_int(value: int, scale: float) -> float:
    return math.nan if value == _INT32_MAX else value * scale


def _to_int(value: float, scale: float) -> int:
    if math.isnan(value):
        return _INT32_MAX
    return max(_INT32_MIN, min(_INT32_MAX - 1, round(value / scale)))


class MissionProtocol:
    """Mission service of one vehicle.

    Parameters
    ----------
    vehicle : Vehicle
        Receives accepted missions and current-item changes; provides home and mode.
    send : callable
        ``send(msg)`` with a pymavlink message object.
    statustext : StatusText
        Where refusals are explained.
    item_timeout_s, protocol_timeout_s : float
        Re-request delay for an item, and the time without progress after which an upload is
        abandoned, wall seconds.
    download_timeout_s : float
        The time without a request after which a download is abandoned, wall seconds. The
        ground station drives a download and re-requests at its own pace (MAVProxy after 2 to
        4 s), so this is PX4's 5 s, not the upload's 1.5 s.
    max_retries : int
        Re-requests of one item before the upload is cancelled.
    max_items : int
        Largest mission accepted.
    """

    HANDLED = frozenset({"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM",
                         "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_REQUEST",
                         "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT"})
    """Message types :meth:`handle` takes."""

    def __init__(self, vehicle: Vehicle, send: Callable[[mavlink.MAVLink_message], None],
                 statustext: StatusText, *, item_timeout_s: float = 0.25,
                 protocol_timeout_s: float = 1.5, download_timeout_s: float = 5.0,
                 max_retries: int = 5, max_items: int = 1000):
        self._vehicle = vehicle
        self._send = send
        self._text = statustext
        self._item_timeout_s = item_timeout_s
        self._protocol_timeout_s = protocol_timeout_s
        self._download_timeout_s = download_timeout_s
        self._max_retries = max_retries
        self._max_items = max_items
        self._handlers = {
            "MISSION_COUNT": self._on_count, "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item, "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request, "MISSION_REQUEST": self._on_request,
            "MISSION_ACK": self._on_ack, "MISSION_CLEAR_ALL": self._on_clear_all,
            "MISSION_SET_CURRENT": self._on_set_current,
        }
        self._items: tuple[MissionItem, ...] = ()
        self._current = 0
        self._started = False
        self._complete = False
        # Transfer state.
        self._state = _IDLE
        self._partner: tuple[int, int] = (0, 0)
        self._count = 0
        self._received: list[MissionItem] = []
        self._use_int = True
        self._last_sent_s = 0.0
        self._last_progress_s = 0.0
        self._retries = 0
        self._sent_all = False
        self._last_upload: tuple[tuple[int, int], int] | None = None  # (partner, count) accepted

    # -- public state ---------------------------------------------------------------------------
    @property
    def items(self) -> tuple[MissionItem, ...]:
        """The accepted mission (``items[k].seq == k``)."""
        return self._items

    @property
    def current_seq(self) -> int:
        """Index of the current item (0 for an empty mission)."""
        return self._current

    @property
    def busy(self) -> bool:
        """True while an upload or download is in progress."""
        return self._state is not _IDLE

    # -- incoming messages ----------------------------------------------------------------------
    def handle(self, msg: mavlink.MAVLink_message, now_sim_us: int, now_wall_s: float) -> None:
        """Process one mission message addressed to us (the router checked the target ids)."""
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        self._handlers[msg.get_type()](msg, sender, now_wall_s)

    def poll(self, now_wall_s: float) -> None:
        """Re-request lost items and abandon stalled transfers."""
        if self._state is _IDLE:
            return
        if self._state is _SENDING:
            if now_wall_s - self._last_progress_s >= self._download_timeout_s:
                self._state = _IDLE      # the GCS drives downloads: it gave up or forgot the ACK
            return
        stalled = now_wall_s - self._last_progress_s >= self._protocol_timeout_s
        waited = now_wall_s - self._last_sent_s >= self._item_timeout_s
        if stalled or (waited and self._retries >= self._max_retries):
            self._cancel_upload("Mission upload timed out", mavlink.MAV_MISSION_OPERATION_CANCELLED)
        elif waited:
            self._retries += 1
            self._request(len(self._received), now_wall_s)

    def _on_count(self, msg, partner, now):
        if msg.mission_type != _TYPE_MISSION:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self._state is not _IDLE and partner != self._partner:
            self._busy(partner)
            return
        if msg.count == 0:
            self._state = _IDLE
            self._commit([], partner)
            return
        if msg.count > self._max_items:
            self._state = _IDLE
            self._ack(partner, mavlink.MAV_MISSION_NO_SPACE)
            self._text(mavlink.MAV_SEVERITY_WARNING,
                       f"Mission of {msg.count} items: max {self._max_items}")
            return
        # A new upload, or the same GCS restarting one (for example after losing our request).
        self._state, self._partner, self._count = _RECEIVING, partner, msg.count
        self._received, self._use_int, self._retries = [], True, 0
        self._last_progress_s = now
        self._request(0, now)

    def _on_item(self, msg, partner, now):
        if self._state is not _RECEIVING or partner != self._partner:
            last = self._last_upload
            if (self._state is _IDLE and last is not None and last[0] == partner
                    and msg.seq == last[1] - 1):
                # The GCS missed our final ACK and sent the last item again.
                self._ack(partner, mavlink.MAV_MISSION_ACCEPTED)
            elif self._state is _IDLE:
                self._ack(partner, mavlink.MAV_MISSION_ERROR)
            else:
                self._busy(partner)
            return
        if msg.mission_type != _TYPE_MISSION:
            self._cancel_upload(f"Mission item of type {msg.mission_type} in a mission upload",
                                mavlink.MAV_MISSION_ERROR)
            return
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        if not is_int:
            self._use_int = False     # answer a legacy client in its own dialect
        expected = len(self._received)
        if msg.seq != expected:
            self._request(expected, now)   # out of sequence (or a duplicate): ask again at once
            return
        if is_int:
            scale = _int_scale(msg.frame)
            x, y = _from_int(msg.x, scale), _from_int(msg.y, scale)
        else:
            x, y = float(msg.x), float(msg.y)
        try:
            item = item_from_wire(msg.seq, msg.frame, msg.command, msg.autocontinue,
                                  (msg.param1, msg.param2, msg.param3, msg.param4), x, y,
                                  float(msg.z), self._vehicle.home)
        except MissionItemError as err:
            self._cancel_upload(f"Mission item {msg.seq}: {err.reason}", err.result)
            return
        self._received.append(item)
        self._retries, self._last_progress_s = 0, now
        if len(self._received) < self._count:
            self._request(len(self._received), now)
            return
        self._state = _IDLE
        self._commit(self._received, partner)

    def _on_request_list(self, msg, partner, now):
        if msg.mission_type in _OTHER_TYPES:
            self._send(mavlink.MAVLink_mission_count_message(partner[0], partner[1], 0,
                                                             msg.mission_type))
            return
        if msg.mission_type != _TYPE_MISSION:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        if self._state is _RECEIVING or (self._state is _SENDING and partner != self._partner
                                         and not self._sent_all):
            self._busy(partner)
            return
        self._send(mavlink.MAVLink_mission_count_message(partner[0], partner[1], len(self._items),
                                                         _TYPE_MISSION))
        if self._items:
            self._state, self._partner, self._sent_all = _SENDING, partner, False
            self._last_progress_s = now
        else:
            self._state = _IDLE

    def _on_request(self, msg, partner, now):
        if self._state is not _SENDING or partner != self._partner:
            return        # no download of ours: a stray or late request (PX4 ignores them too)
        if msg.mission_type != _TYPE_MISSION:
            return
        if msg.seq >= len(self._items):
            self._state = _IDLE
            self._ack(partner, mavlink.MAV_MISSION_INVALID_SEQUENCE)
            return
        self._last_progress_s = now
        self._sent_all = self._sent_all or msg.seq == len(self._items) - 1
        self._send(self._item_message(self._items[msg.seq], partner,
                                      msg.get_type() == "MISSION_REQUEST_INT"))

    def _on_ack(self, msg, partner, now):
        if self._state is _IDLE or partner != self._partner or msg.mission_type != _TYPE_MISSION:
            return
        if self._state is _SENDING:
            self._state = _IDLE          # download finished (or refused by the GCS)
        elif msg.type == mavlink.MAV_MISSION_UNSUPPORTED and self._use_int:
            self._use_int = False        # the GCS cannot do MISSION_ITEM_INT: ask the legacy way
            self._request(len(self._received), now)
        else:
            self._state = _IDLE          # the GCS cancelled the upload: keep the old mission
            self._text(mavlink.MAV_SEVERITY_INFO, "Mission upload cancelled by the GCS")

    def _on_clear_all(self, msg, partner, now):
        if self._state is not _IDLE:
            self._busy(partner)
            return
        if msg.mission_type in _OTHER_TYPES:
            self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, msg.mission_type)
            return
        if msg.mission_type not in (_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_ALL):
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, msg.mission_type)
            return
        self._commit([], partner, msg.mission_type)

    def _on_set_current(self, msg, partner, now):
        ok, reason = self.set_current(msg.seq)
        if not ok:
            self._text(mavlink.MAV_SEVERITY_WARNING, f"Set current refused: {reason}")

    # -- commands and navigator ----------------------------------------------------------------
    def set_current(self, seq: int) -> tuple[bool, str]:
        """Make item ``seq`` current (MISSION_SET_CURRENT, DO_SET_MISSION_CURRENT).

        Always answers with MISSION_CURRENT (the resulting current item).
        """
        if not 0 <= seq < len(self._items):
            ok, reason = False, f"no item {seq} ({len(self._items)} items)"
        else:
            ok, reason = self._vehicle.set_current_mission_item(seq)
            if ok:
                self._current, self._complete = seq, False
        self._send(self.mission_current_message())
        return ok, reason

    def start(self, first_seq: int) -> tuple[bool, str]:
        """Fly the mission from ``first_seq`` (MISSION_START)."""
        if not self._items:
            return False, "no mission"
        if not 0 <= first_seq < len(self._items):
            return False, f"no item {first_seq} ({len(self._items)} items)"
        ok, reason = self._vehicle.start_mission(first_seq)
        if ok:
            self._current, self._complete, self._started = first_seq, False, True
            self._send(self.mission_current_message())
        return ok, reason

    def on_current(self, seq: int) -> None:
        """The navigator started item ``seq``."""
        if 0 <= seq < len(self._items) and (seq != self._current or self._complete):
            self._current, self._complete, self._started = seq, False, True
            self._send(self.mission_current_message())

    def on_reached(self, seq: int) -> None:
        """The navigator reached (or executed) item ``seq``."""
        if 0 <= seq < len(self._items):
            self._send(mavlink.MAVLink_mission_item_reached_message(seq))

    def on_complete(self) -> None:
        """The navigator finished the mission."""
        if self._items and not self._complete:
            self._complete = True
            self._send(self.mission_current_message())

    def mission_current_message(self) -> mavlink.MAVLink_mission_current_message:
        """MISSION_CURRENT now: seq (``total`` once complete), total (UINT16_MAX: none), state."""
        n = len(self._items)
        flying = (self._vehicle.main_mode == MainMode.AUTO
                  and self._vehicle.sub_mode == AutoSubMode.MISSION)
        if flying and n:
            self._started = True
        if n == 0:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif self._complete:
            state = mavlink.MISSION_STATE_COMPLETE
        elif flying:
            state = mavlink.MISSION_STATE_ACTIVE
        elif self._started:
            state = mavlink.MISSION_STATE_PAUSED
        else:
            state = mavlink.MISSION_STATE_NOT_STARTED
        seq = n if self._complete else self._current
        return mavlink.MAVLink_mission_current_message(seq, n if n else _UINT16_MAX, state,
                                                       1 if flying else 2)

    # -- helpers ---------------------------------------------------------------------------------
    def _commit(self, items: list[MissionItem], partner: tuple[int, int],
                mission_type: int = _TYPE_MISSION) -> None:
        """Hand a complete mission (or an empty one: clear) to the vehicle and answer the GCS."""
        ok, reason = self._vehicle.set_mission(tuple(items))
        if not ok:
            self._ack(partner, mavlink.MAV_MISSION_DENIED, mission_type)
            self._text(mavlink.MAV_SEVERITY_WARNING, f"Mission refused: {reason}")
            return
        self._items = tuple(items)
        self._current, self._started, self._complete = 0, False, False
        self._last_upload = (partner, len(items)) if items else None
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)
        self._send(self.mission_current_message())

    def _cancel_upload(self, reason: str, result: int) -> None:
        self._state = _IDLE
        self._ack(self._partner, result)
        self._text(mavlink.MAV_SEVERITY_WARNING, reason)

    def _busy(self, partner: tuple[int, int]) -> None:
        self._ack(partner, mavlink.MAV_MISSION_ERROR)
        self._text(mavlink.MAV_SEVERITY_WARNING, "Mission transfer already in progress")

    def _ack(self, partner: tuple[int, int], result: int,
             mission_type: int = _TYPE_MISSION) -> None:
        self._send(mavlink.MAVLink_mission_ack_message(partner[0], partner[1], result,
                                                       mission_type))

    def _request(self, seq: int, now: float) -> None:
        cls = (mavlink.MAVLink_mission_request_int_message if self._use_int
               else mavlink.MAVLink_mission_request_message)
        self._send(cls(self._partner[0], self._partner[1], seq, _TYPE_MISSION))
        self._last_sent_s = now

    def _item_message(self, item: MissionItem, partner: tuple[int, int], as_int: bool):
        current = 1 if item.seq == self._current else 0
        if as_int:
            scale = _int_scale(item.frame)
            x, y = _to_int(item.x, scale), _to_int(item.y, scale)
            cls = mavlink.MAVLink_mission_item_int_message
        else:
            x, y = item.x, item.y
            cls = mavlink.MAVLink_mission_item_message
        return cls(partner[0], partner[1], item.seq, item.frame, item.command, current,
                   int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
                   x, y, item.z, _TYPE_MISSION)
