"""Executing a mission item by item (AUTO.MISSION), in simulation time, ENU.

Items (``autopilot/navigation/mission.py``) are already converted to local ENU metres about home.
What each command does here (``docs/mission_files.md`` has the table):

* NAV_TAKEOFF: climb to the item's altitude over the current position, then, as PX4 does, fly to
  the item's position if it is farther than the acceptance radius.
* NAV_WAYPOINT: fly there at the cruise speed, reached inside the acceptance radius (param2, or
  the default), then hold param1 seconds. NAV_LOITER_TIME: fly there, hold param1 seconds.
  NAV_LOITER_UNLIM: fly there and hold until something else moves the mission on (a new mode,
  MISSION_SET_CURRENT): never reached, as PX4's ``is_mission_item_reached`` never says it is.
* NAV_LAND: fly over the item's position, descend, the land detector ends it.
  NAV_RETURN_TO_LAUNCH: climb, fly home (``listener.home_enu_m``, which DO_SET_HOME moves), land.
* NAV_DELAY: hold where the reference is for param1 seconds.
* DO_CHANGE_SPEED: param2 m/s (-2: back to the default; -1 or 0: unchanged) becomes the cruise
  speed (speed type param1 0 or 1), the climb speed (2) or the descent speed (3).
* DO_JUMP: to item param1, param2 times; then on to the next item. Never current, never
  "reached" (PX4's way); the counts live in the ``jumps`` dict, so a paused and resumed mission
  keeps them, and they are cleared when the mission completes.
* DO_SET_ROI_LOCATION (and DO_SET_ROI mode 3), DO_SET_ROI_NONE (and mode 0), CONDITION_YAW:
  the heading (``heading.py``). CONDITION_YAW holds position until the heading is reached.
* DO_SET_HOME: home to the current measured position (param1 1) or the item's
  (``listener.on_set_home``). DO_LAND_START: nothing when flown through (a marker a return
  jumps to). Both reached at once.
* Camera, gimbal, servo and relay items (``NO_EFFECT_COMMANDS``): skipped with a STATUSTEXT.

``fast_forward`` flies a return's mission landing (``autopilot/navigation/return_mode.py``) as
PX4's ``RtlDirectMissionLand`` does: after a climb to ``climb_alt_m``, position items become plain
way-points (no holds, loiters included), NAV_LAND lands, and every other item is skipped
(neither current nor reached), DO_JUMP included.

Every item but DO_JUMP is reported current, then reached (an instant item in the same step), as
PX4 reports each item it makes current; NAV_LOITER_UNLIM is current and never reached. After the
last item the vehicle holds where it is, unless that item landed it.
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink

from ..land_detector import GROUND_IDLE_ALT_M
from ..parameters import ParamSpec
from .heading import Heading
from .legs import elapsed_s
from .mission import (
    CONDITION_YAW,
    DO_CHANGE_SPEED,
    DO_JUMP,
    DO_LAND_START,
    DO_SET_HOME,
    DO_SET_ROI,
    DO_SET_ROI_LOCATION,
    DO_SET_ROI_NONE,
    NAV_DELAY,
    NAV_LAND,
    NAV_LOITER_TIME,
    NAV_LOITER_UNLIM,
    NAV_RETURN_TO_LAUNCH,
    NAV_TAKEOFF,
    NAV_WAYPOINT,
    NO_EFFECT_COMMANDS,
    command_name,
)
from .navigator import Goto, Hold, Land, Takeoff

__all__ = ["MissionRunner", "MAX_INSTANT_ITEMS", "CRUISE_PARAM", "cruise_spec"]

MAX_INSTANT_ITEMS = 10_000
"""Items without a task (DO_*) one step may run through: a jump loop over nothing but such items
would otherwise spin without end. Past it the mission stops and the vehicle holds."""

_WAYPOINT_LIKE = frozenset({NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LOITER_UNLIM})

CRUISE_PARAM = "MPC_XY_CRUISE"
"""PX4's name for the horizontal speed of way-point legs (``configs/autopilot.yaml``
``navigation.cruise_m_s`` is its default)."""


def cruise_spec(settings: dict) -> ParamSpec:
    """``MPC_XY_CRUISE``: the legs' horizontal speed, m/s; a mission (or a goto) started after a
    change flies at it, a mission under way keeps its own (DO_CHANGE_SPEED changes that)."""
    return ParamSpec(CRUISE_PARAM, float(settings["cruise_m_s"]), 0.1, 10.0, "float",
                     "horizontal speed of way-point legs, m/s, until a DO_CHANGE_SPEED (applies "
                     "to the next mission or goto started)", "PX4")


_FAST_FORWARD_FLOWN = _WAYPOINT_LIKE | {NAV_TAKEOFF, NAV_LAND}
"""What a mission landing flies: the items with a position (PX4's ``item_contains_position``)."""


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
        ``on_current(seq)``, ``on_reached(seq)``, ``on_complete()``, ``on_set_home(pos_enu_m)``,
        and ``home_enu_m`` (where an RTL item returns to, ENU m).
    start_ref : tuple of 3 float
        Where the first leg starts (ENU m).
    notify : callable, optional
        ``notify(severity, text)``: STATUSTEXT for skipped items.
    jumps : dict, optional
        DO_JUMP counts by item (seq -> jumps made), kept by the caller across pauses.
    fast_forward : bool, optional
        Fly a return's mission landing (see the module docstring).
    climb_alt_m : float, optional
        With ``fast_forward``: climb over ``start_ref`` to this altitude first, if it is below.
    """

    def __init__(self, items, first: int, settings: dict, listener, start_ref, notify=None,
                 jumps=None, fast_forward: bool = False, climb_alt_m: float | None = None):
        self.items = list(items)
        self.settings = settings
        self.listener = listener
        self.notify = notify or (lambda severity, text: None)
        self.jumps = {} if jumps is None else jumps
        self.cruise = settings["cruise_m_s"]
        self.climb = settings["climb_m_s"]
        self.descent = settings["land_m_s"]
        self.heading = None       # a Heading once an item set one (heading.py)
        self.seq = first
        self.task = None
        self.hold_until = None
        self.phase = []           # remaining tasks of a multi-phase item (RTL)
        self.finished = False
        self.landing = False
        self.ref = tuple(start_ref)   # the last reference position: where the next leg starts
        self.fast_forward = fast_forward
        self.climb_alt_m = climb_alt_m if fast_forward else None
        for item in self.items[:first]:
            # Started (or resumed) in the middle: the speed and ROI items before it still hold,
            # as PX4 replays them.
            if item.command in (DO_CHANGE_SPEED, DO_SET_ROI_LOCATION, DO_SET_ROI_NONE, DO_SET_ROI):
                self._instant(item, math.nan)

    # The vehicle calls this when its land detector fires during a landing item.
    def on_landed(self) -> None:
        if self.landing and not self.finished:
            self.landing = False
            self.listener.on_reached(self.seq)
            self._finish()

    def _finish(self) -> None:
        self.finished = True
        self.jumps.clear()          # a mission flown again jumps again (PX4 resets its counters)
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
        instant = 0
        while self.seq < len(self.items):
            item = self.items[self.seq]
            cmd = item.command
            instant += 1
            if instant > MAX_INSTANT_ITEMS:
                self.notify(mavlink.MAV_SEVERITY_CRITICAL,
                            f"Mission stopped at item {self.seq}: {MAX_INSTANT_ITEMS} items "
                            "without a position in one step (a DO_JUMP loop?)")
                break
            if cmd == DO_JUMP or (self.fast_forward and cmd not in _FAST_FORWARD_FLOWN):
                self.seq = item.seq + 1 if self.fast_forward else self._jump(item)
                continue
            self.listener.on_current(self.seq)
            task_yaw = self.task.yaw if self.task is not None else yaw
            if cmd == CONDITION_YAW and ref[2] >= GROUND_IDLE_ALT_M:
                self._heading().turn(*_turn_args(item), task_yaw)
                if self.heading.roi is None:
                    self.task = _Turn(ref, yaw, self.heading)
                    return
            elif cmd == CONDITION_YAW:        # on the ground: the heading of what follows
                self._heading().turn(*_turn_args(item), task_yaw)
            if cmd == CONDITION_YAW or self._instant(item, task_yaw, meas):
                self.listener.on_reached(self.seq)
                self.seq += 1
                continue
            pos = _resolve(item.pos_enu_m, ref)
            if self.fast_forward and cmd != NAV_LAND:
                accept = _num(item.param2, s["acceptance_m"]) if cmd == NAV_WAYPOINT \
                    else s["acceptance_m"]
                self.task = Goto(ref, pos, t, self.cruise, yaw, accept)
            elif cmd == NAV_TAKEOFF:
                self.task = Takeoff(ref, pos[2], t, self.climb, yaw)
                if math.hypot(pos[0] - ref[0], pos[1] - ref[1]) > s["acceptance_m"]:
                    self.phase = [pos]    # PX4: after the climb, fly to the take-off position
            elif cmd in _WAYPOINT_LIKE:
                accept = _num(item.param2, s["acceptance_m"]) if cmd == NAV_WAYPOINT \
                    else s["acceptance_m"]
                self.task = Goto(ref, pos, t, self.cruise, yaw, accept)
            elif cmd == NAV_LAND:
                over = (pos[0], pos[1], ref[2])
                self.task = Goto(ref, over, t, self.cruise, yaw, s["acceptance_m"])
                self.phase = ["land"]
            elif cmd == NAV_RETURN_TO_LAUNCH:
                up = (ref[0], ref[1], max(ref[2], s["rtl_alt_m"]))
                self.task = Goto(ref, up, t, self.climb, yaw, s["acceptance_m"])
                self.phase = ["home", "land"]
            elif cmd == NAV_DELAY:
                self.task = _TimedHold(ref, yaw, t, item.param1)
            return
        self.task = Hold(ref, yaw)
        self._finish()

    def _heading(self) -> Heading:
        if self.heading is None:
            self.heading = Heading(self.settings["acceptance_m"])
        return self.heading

    def _instant(self, item, task_yaw: float, meas=None) -> bool:
        """Execute an item that has no task; False for one that has (``meas``: the measured
        state, None when replaying the items before a mission's first)."""
        cmd = item.command
        if cmd == DO_SET_HOME:
            here = item.param1 == 1.0
            self.listener.on_set_home(tuple(meas.pos_m) if here else item.pos_enu_m)
        elif cmd == DO_LAND_START:
            pass                  # a marker: only a return acts on it (return_mode.py)
        elif cmd == DO_CHANGE_SPEED:
            self._change_speed(item)
        elif cmd == DO_SET_ROI_LOCATION or (cmd == DO_SET_ROI and item.param1 == mavlink.MAV_ROI_LOCATION):
            east, north, _ = item.pos_enu_m
            self._heading().set_roi(east, north, task_yaw)
        elif cmd in (DO_SET_ROI_NONE, DO_SET_ROI):
            self._heading().clear_roi(task_yaw)
        elif cmd in NO_EFFECT_COMMANDS:
            self.notify(mavlink.MAV_SEVERITY_INFO,
                        f"Mission item {item.seq}: {command_name(cmd)} skipped "
                        f"({NO_EFFECT_COMMANDS[cmd]})")
        else:
            return False
        return True

    def _change_speed(self, item) -> None:
        kind, speed = int(item.param1), item.param2
        attr, key = {2: ("climb", "climb_m_s"), 3: ("descent", "land_m_s")}.get(
            kind, ("cruise", "cruise_m_s"))
        if speed == -2.0:
            setattr(self, attr, self.settings[key])
        elif speed > 0.0:
            setattr(self, attr, speed)

    def _jump(self, item) -> int:
        """The item after DO_JUMP ``item``: its target while repetitions are left, else the next."""
        made = self.jumps.get(item.seq, 0)
        if made < int(item.param2):
            self.jumps[item.seq] = made + 1
            return int(item.param1)
        return item.seq + 1

    def setpoint(self, t, meas):
        """The reference for this step."""
        if self.task is None and self.climb_alt_m is not None:
            if self.climb_alt_m > self.ref[2]:
                up = (self.ref[0], self.ref[1], self.climb_alt_m)
                self.task = Goto(self.ref, up, t, self.climb, meas.euler_rad[2],
                                 self.settings["acceptance_m"])
                self.phase = ["item"]
            self.climb_alt_m = None
        if self.task is None:
            self._start(t, meas, self.ref)
        if not self.finished and self.task.done(t, meas):
            self._advance(t, meas)
        sp = self.task.setpoint(t, meas)
        if self.heading is not None:
            sp = self.heading.steer(sp, t, meas, not isinstance(self.task, (Takeoff, Land)))
        self.ref = sp.pos_m
        return sp

    def _advance(self, t, meas) -> None:
        item = self.items[self.seq]
        yaw = meas.euler_rad[2]
        end = self.task.leg.end if hasattr(self.task, "leg") else self.task.point
        if self.phase:
            step = self.phase.pop(0)
            if step == "item":        # after a mission landing's climb: its first item
                self._start(t, meas, end)
            elif step == "home":
                east, north, _ = self.listener.home_enu_m
                self.task = Goto(end, (east, north, end[2]), t, self.cruise, yaw,
                                 self.settings["acceptance_m"])
            elif step == "land":
                self.task = Land(end, t, self.descent, yaw)
                self.landing = True
            else:                 # after a take-off's climb: its position, at its altitude
                self.task = Goto(end, (step[0], step[1], end[2]), t, self.cruise, yaw,
                                 self.settings["acceptance_m"])
            return
        if self.hold_until is None:
            if item.command == NAV_LOITER_UNLIM and not self.fast_forward:
                self.hold_until = math.inf          # held until something else moves on
                self.task = Hold(end, yaw)
                return
            self.listener.on_reached(self.seq)
            if item.command == NAV_TAKEOFF:
                end = (self.ref[0], self.ref[1], end[2])
            hold_s = _num(item.param1, 0.0) if item.command in (NAV_WAYPOINT, NAV_LOITER_TIME) \
                and not self.fast_forward else 0.0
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


class _Turn(Hold):
    """CONDITION_YAW: hold the point until the heading reached its new yaw."""

    def __init__(self, point, yaw, heading):
        super().__init__(point, yaw)
        self.heading = heading

    def done(self, t, meas) -> bool:
        return self.heading.reached(meas)


def _turn_args(item):
    """CONDITION_YAW's (ENU angle or turn, relative, ENU direction, rate) from its params.

    MAVLink gives a compass heading (degrees clockwise from North) or a turn magnitude, and
    direction -1 counter-clockwise, 1 clockwise, seen from above; ENU angles turn the other way.
    """
    relative = item.param4 == 1.0
    direction = 0 if math.isnan(item.param3) else -int(item.param3)
    angle = math.radians(item.param1) if relative else math.pi / 2 - math.radians(item.param1)
    rate = math.radians(item.param2) if math.isfinite(item.param2) and item.param2 > 0 else None
    return angle, relative, direction, rate
