"""HEARTBEAT at 1 Hz of wall time, PX4 style, and at once when the armed state or mode changes.

Why wall time: ground stations declare a link lost after a few seconds without a heartbeat
(MAVSDK 3 s, QGroundControl and MAVProxy similar), and they count those seconds on their own
wall clock. A heartbeat paced in simulation time would arrive too rarely when the simulation runs
slower than real time and flood the link when it runs faster; in wall time the link check means
what it says: the autopilot process is alive.

Why PX4: ``autopilot = MAV_AUTOPILOT_PX4`` makes MAVSDK and QGroundControl use PX4's custom mode
numbering (``custom_mode = main << 16 | sub << 24``), which is the numbering our vehicle speaks,
and PX4's parameter encoding (bytewise integers) and mission conventions (item 0 is a real item),
which are ours too. MAVProxy then shows PX4 mode names.
"""
from __future__ import annotations

from collections import deque
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from autopilot.services.vehicle_api import MainMode, Vehicle
from dobc_sitl_shared.px4_modes import custom_mode

__all__ = ["Heartbeat", "base_mode", "system_status", "HEARTBEAT_PERIOD_S",
           "CHANGES_PER_PERIOD"]

HEARTBEAT_PERIOD_S = 1.0
"""Interval between heartbeats, wall seconds."""
CHANGES_PER_PERIOD = 8
"""Most extra heartbeats (for a change of armed state or mode) in any :data:`HEARTBEAT_PERIOD_S`
of wall time. Every change is sent at once up to that: a mode a failsafe holds for 2 s of
simulation time lasts 40 ms of wall time at 50x real time, and a ground station must still see
it. Beyond it (a fuzzer flipping modes) the change waits for the budget or the 1 Hz grid."""

_F = mavlink
# The standard base_mode flags PX4 reports per main mode, for ground stations that read them
# instead of custom_mode.
_MODE_FLAGS = {
    MainMode.MANUAL: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    MainMode.ACRO: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    MainMode.STABILIZED: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    MainMode.ALTCTL: _F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED,
    MainMode.POSCTL: (_F.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED
                      | _F.MAV_MODE_FLAG_GUIDED_ENABLED),
    MainMode.AUTO: (_F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED
                    | _F.MAV_MODE_FLAG_GUIDED_ENABLED),
    MainMode.OFFBOARD: (_F.MAV_MODE_FLAG_AUTO_ENABLED | _F.MAV_MODE_FLAG_STABILIZE_ENABLED
                        | _F.MAV_MODE_FLAG_GUIDED_ENABLED),
}


def base_mode(vehicle: Vehicle) -> int:
    """HEARTBEAT.base_mode: custom mode enabled, armed flag, and the mode's standard flags."""
    flags = _F.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | _MODE_FLAGS.get(vehicle.main_mode, 0)
    if vehicle.armed:
        flags |= _F.MAV_MODE_FLAG_SAFETY_ARMED
    return flags


def system_status(vehicle: Vehicle) -> int:
    """HEARTBEAT.system_status from what the vehicle can and cannot do now.

    BOOT while disarmed without HIL data (waiting for the simulator), STANDBY disarmed and ready
    to be armed or configured, ACTIVE armed, CRITICAL armed without HIL data (flying blind).
    """
    if vehicle.armed:
        return _F.MAV_STATE_ACTIVE if vehicle.has_hil_data else _F.MAV_STATE_CRITICAL
    return _F.MAV_STATE_STANDBY if vehicle.has_hil_data else _F.MAV_STATE_BOOT


class Heartbeat:
    """Sends HEARTBEAT every :data:`HEARTBEAT_PERIOD_S` of wall time, the first at the first poll.

    Parameters
    ----------
    vehicle : Vehicle
        Source of armed state, mode and health.
    send : callable
        ``send(msg)`` with a pymavlink message object.
    """

    def __init__(self, vehicle: Vehicle, send: Callable[[mavlink.MAVLink_message], None]):
        self._vehicle = vehicle
        self._send = send
        self._next_s = -float("inf")
        self._sent_state = None        # (armed, main mode, sub mode) of the last heartbeat
        self._extra_s = deque(maxlen=CHANGES_PER_PERIOD)   # wall times of the extra heartbeats

    def message(self) -> mavlink.MAVLink_heartbeat_message:
        """The HEARTBEAT describing the vehicle now."""
        v = self._vehicle
        return mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base_mode(v),
            custom_mode(v.main_mode, v.sub_mode), system_status(v), 3)

    def poll(self, now_wall_s: float) -> None:
        """Send a heartbeat if one is due at wall time ``now_wall_s``, s.

        Due: on the 1 Hz grid, and also at once (up to :data:`CHANGES_PER_PERIOD` in a period)
        when the armed state or the mode has changed since the last one, so that a ground
        station sees an arming, a disarming or every mode of a failsafe sequence without waiting
        up to a second for it (at 50x real time a second is 50 s of flight).
        """
        v = self._vehicle
        state = (v.armed, v.main_mode, v.sub_mode)
        if now_wall_s < self._next_s:
            if state == self._sent_state:
                return
            extra = self._extra_s
            if len(extra) == CHANGES_PER_PERIOD and now_wall_s < extra[0] + HEARTBEAT_PERIOD_S:
                return
            extra.append(now_wall_s)
        else:
            # Keep the 1 Hz grid; after a stall longer than a period, restart it, not burst.
            self._next_s += HEARTBEAT_PERIOD_S
            if self._next_s <= now_wall_s:
                self._next_s = now_wall_s + HEARTBEAT_PERIOD_S
        self._send(self.message())
        self._sent_state = state
