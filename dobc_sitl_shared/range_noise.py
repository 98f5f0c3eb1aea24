"""The noise of the Flow deck's time-of-flight ranger (VL53L1x), as the Crazyflie firmware models
it: the simulator draws from it (``simulator/flow_deck.py``) and the autopilot's EKF weighs the
range with it (``autopilot/estimation/ekf.py``).

The firmware's ToF driver (zranger2) gives each range a standard deviation that grows
exponentially with the range, through two points ``(point_a, std_a)`` and ``(point_b, std_b)``
(``configs/vehicle/crazyflie2.yaml``, ``sensors.tof``; ``configs/estimation.yaml``, ``ekf.tof_*``):

    std(d) = std_a (1 + exp(k (d - point_a))),    k = ln(std_b / std_a) / (point_b - point_a)
"""
from __future__ import annotations

import math

__all__ = ["tof_std_m"]


def tof_std_m(range_m: float, std_a_m: float, point_a_m: float, std_b_m: float,
              point_b_m: float) -> float:
    """The range's standard deviation at ``range_m``, m (0 when ``std_a_m`` is 0).

    >>> round(tof_std_m(1.0, 0.0025, 2.5, 0.2, 4.0), 8)
    0.00253125
    """
    if std_a_m == 0.0:
        return 0.0
    k = math.log(std_b_m / std_a_m) / (point_b_m - point_a_m)
    return std_a_m * (1.0 + math.exp(k * (range_m - point_a_m)))
