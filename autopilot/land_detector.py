"""The land detector: the vehicle's ``MAV_LANDED_STATE`` from its state and its setpoint.

PX4's land detector in small, on the simulation clock. On the ground, a setpoint at least
``GROUND_IDLE_ALT_M`` up starts a take-off; above ``AIRBORNE_ALT_M`` the vehicle is in the air;
a landing task makes it "landing"; landing, low (below 0.15 m) and still (|v_z| below
0.25 m/s) for ``land_detect_s`` of simulation time, it has landed.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink

from .navigation.legs import elapsed_s

__all__ = ["LandDetector", "ON_GROUND", "IN_AIR", "TAKEOFF", "LANDING", "GROUND_IDLE_ALT_M",
           "AIRBORNE_ALT_M"]

ON_GROUND = mavlink.MAV_LANDED_STATE_ON_GROUND
IN_AIR = mavlink.MAV_LANDED_STATE_IN_AIR
TAKEOFF = mavlink.MAV_LANDED_STATE_TAKEOFF
LANDING = mavlink.MAV_LANDED_STATE_LANDING
GROUND_IDLE_ALT_M = 0.1      # a reference below this over a landed vehicle means "stay down"
AIRBORNE_ALT_M = 0.3         # above this the vehicle counts as in the air
TOUCHDOWN_ALT_M = 0.15       # landing: this low ...
TOUCHDOWN_SPEED_M_S = 0.25   # ... and this still, vertically, for land_detect_s


class LandDetector:
    """The landed state of one vehicle.

    Parameters
    ----------
    land_detect_s : float
        How long the vehicle must stay low and still to count as landed, s of simulation time.

    Examples
    --------
    >>> from autopilot.core_types import MeasuredState, Setpoint
    >>> ld = LandDetector(0.5)
    >>> ld.update(0.0, MeasuredState(0.0), Setpoint(pos_m=(0.0, 0.0, 1.0)), landing=False)
    False
    >>> ld.state == TAKEOFF
    True
    """

    def __init__(self, land_detect_s: float):
        self.land_detect_s = land_detect_s
        self.reset()

    def reset(self, in_air: bool = False) -> None:
        """On the ground (or in the air, for a vehicle armed aloft), nothing pending."""
        self.state = IN_AIR if in_air else ON_GROUND
        self._low_since = None

    @property
    def on_ground(self) -> bool:
        return self.state == ON_GROUND

    def update(self, t: float, meas, sp, landing: bool) -> bool:
        """One step: the state ``meas`` at time ``t`` (s) flying the setpoint ``sp``; ``landing``
        says the task in force is a landing. True in the step the vehicle touches down."""
        z = meas.pos_m[2]
        if self.state == ON_GROUND:
            if sp.pos_m[2] >= GROUND_IDLE_ALT_M:
                self.state = TAKEOFF
        elif self.state == TAKEOFF and z > AIRBORNE_ALT_M:
            self.state = IN_AIR
        elif self.state in (IN_AIR, TAKEOFF) and landing:
            self.state = LANDING
        if self.state != LANDING:
            return False
        if z < TOUCHDOWN_ALT_M and abs(meas.vel_m_s[2]) < TOUCHDOWN_SPEED_M_S:
            if self._low_since is None:
                self._low_since = t
            elif elapsed_s(t, self._low_since) > self.land_detect_s:
                self.reset()
                return True
        else:
            self._low_since = None
        return False
