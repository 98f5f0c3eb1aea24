"""The geofence: a cylinder about home, PX4's ``GF_MAX_HOR_DIST`` and ``GF_MAX_VER_DIST``.

Pure geometry on the local frame (ENU about home, metres): no sockets, no clock. The commander
asks it about a mission item at upload, an offboard setpoint on arrival and the vehicle itself
each step while a fence is set; a limit of 0 is off (PX4's semantics), and with both off there
is no fence at all (:meth:`Geofence.of` gives None), so the paper's flights pay nothing for it.

Examples
--------
>>> fence = Geofence.of(max_hor_m=10.0, max_ver_m=5.0)
>>> fence.outside((6.0, 8.0, 5.0))
''
>>> fence.outside((6.0, 8.1, 1.0))
'10.1 m from home (GF_MAX_HOR_DIST 10 m)'
>>> fence.outside((0.0, 0.0, 5.5))
'5.5 m above home (GF_MAX_VER_DIST 5 m)'
>>> Geofence.of(0.0, 0.0) is None
True
"""
from __future__ import annotations

import math

__all__ = ["Geofence", "REARM_MARGIN"]

REARM_MARGIN = 0.1
"""After a breach, the vehicle is back inside once within 90 % of each limit."""


class Geofence:
    """Maximum horizontal distance from home and maximum height above it, m (0: that limit off).

    NaN coordinates (a mission item's "current position", an ignored setpoint axis) are not
    judged: the vehicle's own position then is, once it flies there.
    """

    def __init__(self, max_hor_m: float, max_ver_m: float):
        self.max_hor_m = max_hor_m
        self.max_ver_m = max_ver_m
        self._hor_sq = max_hor_m * max_hor_m if max_hor_m > 0.0 else math.inf
        self._ver = max_ver_m if max_ver_m > 0.0 else math.inf
        # Back inside means inside by REARM_MARGIN of each limit: a vehicle on the edge in
        # noise does not take the action over and over.
        k = 1.0 - REARM_MARGIN
        self._rearm_hor_sq, self._rearm_ver = self._hor_sq * k * k, self._ver * k

    @classmethod
    def of(cls, max_hor_m: float, max_ver_m: float) -> Geofence | None:
        """The fence of these limits, or None when both are 0 (no fence)."""
        if max_hor_m <= 0.0 and max_ver_m <= 0.0:
            return None
        return cls(max_hor_m, max_ver_m)

    def outside(self, pos_enu_m) -> str:
        """Why ``pos_enu_m`` (ENU about home, m) is outside the fence; '' if it is inside."""
        x, y, z = pos_enu_m
        limit = self.limit(pos_enu_m)
        if not limit:
            return ""
        if limit.startswith("GF_MAX_HOR"):
            return f"{math.hypot(x, y):.1f} m from home ({limit})"
        return f"{z:.1f} m above home ({limit})"

    def limit(self, pos_enu_m) -> str:
        """The limit ``pos_enu_m`` is beyond, as ``GF_MAX_HOR_DIST 10 m``; '' if none."""
        x, y, z = pos_enu_m
        if x * x + y * y > self._hor_sq:          # False for NaN
            return f"GF_MAX_HOR_DIST {self.max_hor_m:g} m"
        if z > self._ver:
            return f"GF_MAX_VER_DIST {self.max_ver_m:g} m"
        return ""

    def breached(self, pos_enu_m) -> bool:
        """Is the vehicle at ``pos_enu_m`` outside? (the per-step test: no text built)."""
        x, y, z = pos_enu_m
        return x * x + y * y > self._hor_sq or z > self._ver

    def well_inside(self, pos_enu_m) -> bool:
        """Is ``pos_enu_m`` inside by :data:`REARM_MARGIN` (a breach's action may be taken again)?"""
        x, y, z = pos_enu_m
        return x * x + y * y <= self._rearm_hor_sq and z <= self._rearm_ver
