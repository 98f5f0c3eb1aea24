"""The heading a mission flies with once an item set one: a region of interest or a fixed yaw.

Without a heading item the mission runner leaves each task's own yaw alone (every item holds the
heading the vehicle had when it began), and this module is not involved: the paper's flights
never reach it. Once DO_SET_ROI_LOCATION, DO_SET_ROI_NONE or CONDITION_YAW ran, :class:`Heading`
overrides the yaw of every setpoint of the mission:

* a region of interest (ROI): yaw toward it from the measured position, as PX4's
  ``MissionBase::heading_sp_update`` does, except within ``hold_within_m`` of it (the bearing is
  then noise) and in take-off and landing descents (PX4 leaves those alone too), where the
  reference yaw is held;
* otherwise a fixed heading: the one a CONDITION_YAW gave, or, after DO_SET_ROI_NONE, the one
  the path had when the ROI began.

The reference yaw moves toward the wanted one at ``rate_rad_s`` at most, with that rate as its
feed-forward, so a 180 degree turn is a ramp, not a step (PX4 limits mission yaw the same way,
``MPC_YAWRAUTO_MAX``, 45 deg/s by default). Angles are ENU (psi from East toward North), rad,
and kept unwrapped so a turn the long way round (CONDITION_YAW's direction) is possible.
Simulation time only.
"""
from __future__ import annotations

import math

from .legs import elapsed_s
from .navigator import wrap_near

__all__ = ["Heading", "YAW_RATE_RAD_S", "YAW_ACCEPT_RAD"]

YAW_RATE_RAD_S = math.radians(45.0)
"""Default turn rate of the yaw reference (PX4's MPC_YAWRAUTO_MAX default, 45 deg/s)."""
YAW_ACCEPT_RAD = math.radians(12.0)
"""Yaw error within which a heading counts as reached (PX4's MIS_YAW_ERR default, 12 deg)."""


class Heading:
    """Yaw reference of a mission with a heading item (see the module docstring)."""

    def __init__(self, hold_within_m: float):
        self.hold_within_m = hold_within_m
        self.roi = None            # (east, north) m, or None
        self.fixed = None          # ENU yaw, rad (unwrapped), or None: hold the reference
        self.path_yaw = None       # what DO_SET_ROI_NONE returns to
        self.value = None          # the reference yaw, rad (unwrapped); None until the first step
        self.target = None         # where the reference is turning to (unwrapped)
        self.rate = YAW_RATE_RAD_S
        self._t = None

    # -- items ---------------------------------------------------------------------------------
    def set_roi(self, east: float, north: float, task_yaw: float) -> None:
        if self.roi is None:
            self.path_yaw = self.fixed if self.fixed is not None else self._now(task_yaw)
        self.roi = (east, north)

    def clear_roi(self, task_yaw: float) -> None:
        if self.roi is not None:
            self.fixed = self.path_yaw      # None: hold the yaw the ROI left
            self.roi = None
            self.rate = YAW_RATE_RAD_S
        elif self.fixed is None:
            self.fixed = self._now(task_yaw)

    def turn(self, angle_rad: float, relative: bool, direction: int, rate_rad_s: float | None,
             task_yaw: float) -> float:
        """CONDITION_YAW: the new fixed heading (returned), reached from the current one.

        ``angle_rad`` is an ENU yaw (absolute) or a turn magnitude (relative); ``direction``
        +1 counter-clockwise seen from above (ENU positive), -1 clockwise, 0 the shortest way.
        With an ROI in force the heading is only remembered for DO_SET_ROI_NONE.
        """
        base = self.path_yaw if self.roi is not None else self.fixed
        if base is None:
            base = self._now(task_yaw)
        if base is None:
            base = task_yaw
        if relative:
            goal = base + (direction or 1) * angle_rad
        else:
            delta = math.remainder(angle_rad - base, 2.0 * math.pi)
            if direction > 0 and delta < 0:
                delta += 2.0 * math.pi
            elif direction < 0 and delta > 0:
                delta -= 2.0 * math.pi
            goal = base + delta
        if self.roi is not None:
            self.path_yaw = goal
        else:
            self.fixed = goal
            self.rate = rate_rad_s or YAW_RATE_RAD_S
        return goal

    def _now(self, task_yaw: float) -> float | None:
        """The reference yaw now; None when not known yet (an item replayed before the start)."""
        if self.value is not None:
            return self.value
        return None if math.isnan(task_yaw) else task_yaw

    # -- every step ------------------------------------------------------------------------------
    def steer(self, sp, t: float, meas, roi_allowed: bool):
        """``sp`` with its yaw and yaw rate replaced by this heading's reference."""
        if self.value is None:
            self.value = sp.yaw_rad
        want = None
        if self.roi is not None:
            if roi_allowed:
                de, dn = self.roi[0] - meas.pos_m[0], self.roi[1] - meas.pos_m[1]
                if math.hypot(de, dn) > self.hold_within_m:
                    want = math.atan2(dn, de)
            if want is not None:
                self.target = self.value + math.remainder(want - self.value, 2.0 * math.pi)
            else:
                self.target = self.value
            self.rate = YAW_RATE_RAD_S
        elif self.fixed is not None:
            self.target = self.fixed
        else:
            self.target = self.value
        dt = 0.0 if self._t is None else elapsed_s(t, self._t)
        self._t = t
        err = self.target - self.value
        step = self.rate * dt
        if abs(err) <= step:
            self.value = self.target
            rate = 0.0
        else:
            self.value += math.copysign(step, err)
            rate = math.copysign(self.rate, err)
        return sp._replace(yaw_rad=wrap_near(self.value, meas.euler_rad[2]), yaw_rate_rad_s=rate)

    def reached(self, meas) -> bool:
        """The reference at its target and the vehicle's yaw within :data:`YAW_ACCEPT_RAD`."""
        if self.value is None or self.target is None or self.value != self.target:
            return False
        return abs(math.remainder(meas.euler_rad[2] - self.value, 2.0 * math.pi)) <= YAW_ACCEPT_RAD
