"""Executing a mission item by item (AUTO.MISSION), in simulation time, ENU.

Items (``autopilot/navigation/mission.py``) are already converted to local ENU metres about home.
Supported: NAV_TAKEOFF (climb to the item's altitude over the current position), NAV_WAYPOINT
(fly there at the cruise speed, reached inside the acceptance radius param2 or the default, then
hold param1 seconds), NAV_LOITER_TIME (fly there, hold param1 seconds), NAV_LAND (fly over the
item's position, descend, the land detector ends it), NAV_RETURN_TO_LAUNCH (climb, fly home,
land), DO_CHANGE_SPEED (param2 m/s becomes the cruise speed). After the last item the vehicle
holds where it is, unless that item landed it.
"""
from __future__ import annotations

import math

from .legs import elapsed_s
from .mission import DO_CHANGE_SPEED, NAV_LAND, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH, NAV_TAKEOFF, NAV_WAYPOINT
from .navigator import Goto, Hold, Land, Takeoff

__all__ = ["MissionRunner"]


def _num(value: float, default: float) -> float:
    """An item parameter, or ``default`` where it is unset (NaN) or not positive."""
    return value if math.isfinite(value) and value > 0 else default


def _resolve(pos, ref):
    """Item position with unset (NaN) components taken from the current reference."""
    return tuple(r if math.isnan(p) else p for p, r in zip(pos, ref))


class MissionRunner:
    """Fly ``items`` from ``first``; report progress through ``listener``.

    Parameters
    ----------
    items : sequence of MissionItem
    first : int
        Sequence number to start at.
    settings : dict
        Navigation settings (``cruise_m_s``, ``climb_m_s``, ``land_m_s``, ``acceptance_m``,
        ``rtl_alt_m``), from ``configs/autopilot.yaml``.
    listener : object
        ``on_current(seq)``, ``on_reached(seq)``, ``on_complete()``.
    """

    def __init__(self, items, first: int, settings: dict, listener, start_ref):
        self.items = list(items)
        self.settings = settings
        self.listener = listener
        self.cruise = settings["cruise_m_s"]
        self.seq = first
        self.task = None
        self.hold_until = None
        self.phase = []           # remaining tasks of a multi-phase item (RTL)
        self.finished = False
        self.landing = False
        self.ref = tuple(start_ref)   # the last reference position: where the next leg starts

    # The vehicle calls this when its land detector fires during a landing item.
    def on_landed(self) -> None:
        if self.landing and not self.finished:
            self.landing = False
            self.listener.on_reached(self.seq)
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        self.listener.on_complete()

    def set_current(self, seq: int, t, meas) -> None:
        """Jump to item ``seq`` (MISSION_SET_CURRENT while flying)."""
        self.seq = seq
        self.task = None
        self.finished = False
        self._start(t, meas, self.ref)

    def _start(self, t, meas, ref) -> None:
        """Begin the current item from reference position ``ref`` (ENU m)."""
        s = self.settings
        yaw = meas.euler_rad[2]
        self.hold_until, self.phase, self.landing = None, [], False
        while self.seq < len(self.items):
            item = self.items[self.seq]
            self.listener.on_current(self.seq)
            cmd = item.command
            if cmd == DO_CHANGE_SPEED:
                self.cruise = _num(item.param2, self.cruise)
                self.listener.on_reached(self.seq)
                self.seq += 1
                continue
            pos = _resolve(item.pos_enu_m, ref)
            if cmd == NAV_TAKEOFF:
                self.task = Takeoff(ref, pos[2], t, s["climb_m_s"], yaw)
            elif cmd in (NAV_WAYPOINT, NAV_LOITER_TIME):
                accept = _num(item.param2, s["acceptance_m"]) if cmd == NAV_WAYPOINT \
                    else s["acceptance_m"]
                self.task = Goto(ref, pos, t, self.cruise, yaw, accept)
            elif cmd == NAV_LAND:
                over = (pos[0], pos[1], ref[2])
                self.task = Goto(ref, over, t, self.cruise, yaw, s["acceptance_m"])
                self.phase = ["land"]
            elif cmd == NAV_RETURN_TO_LAUNCH:
                up = (ref[0], ref[1], max(ref[2], s["rtl_alt_m"]))
                self.task = Goto(ref, up, t, s["climb_m_s"], yaw, s["acceptance_m"])
                self.phase = ["home", "land"]
            return
        self.task = Hold(ref, yaw)
        self._finish()

    def setpoint(self, t, meas):
        """The reference for this step."""
        if self.task is None:
            self._start(t, meas, self.ref)
        if not self.finished and self.task.done(t, meas):
            self._advance(t, meas)
        sp = self.task.setpoint(t, meas)
        self.ref = sp.pos_m
        return sp

    def _advance(self, t, meas) -> None:
        item = self.items[self.seq]
        yaw = meas.euler_rad[2]
        end = self.task.leg.end if hasattr(self.task, "leg") else self.task.point
        if self.phase:
            step = self.phase.pop(0)
            if step == "home":
                self.task = Goto(end, (0.0, 0.0, end[2]), t, self.cruise, yaw,
                                 self.settings["acceptance_m"])
            else:
                self.task = Land(end, t, self.settings["land_m_s"], yaw)
                self.landing = True
            return
        if self.hold_until is None:
            self.listener.on_reached(self.seq)
            if item.command == NAV_TAKEOFF:
                end = (self.ref[0], self.ref[1], end[2])
            hold_s = _num(item.param1, 0.0) if item.command in (NAV_WAYPOINT, NAV_LOITER_TIME) \
                else 0.0
            if hold_s > 0:
                self.hold_until = t + hold_s
                self.task = _TimedHold(end, yaw, t, hold_s)
                return
        self.seq += 1
        self._start(t, meas, end)


class _TimedHold(Hold):
    def __init__(self, point, yaw, t0, hold_s):
        super().__init__(point, yaw)
        self.t0, self.hold_s = t0, hold_s

    def done(self, t, meas) -> bool:
        return elapsed_s(t, self.t0) >= self.hold_s
