"""Reference signals of the paper's missions, with analytic derivatives for feed-forward.

Times are reference time in seconds (0 when the reference starts, 0.5 s after arming: see
``gcs_tools.fly.REFERENCE_LEAD_S``); positions ENU metres.
"""
from __future__ import annotations

import math

__all__ = ["spiral"]

_W = 2.0 * math.pi / 20.0   # eqs (27), (28): period 20 s


def spiral(t: float) -> tuple[tuple[float, float, float], tuple[float, float, float],
                              tuple[float, float, float]]:
    """Eqs (27) to (29): position (m), velocity (m/s) and acceleration (m/s^2), ENU, at ``t`` s.

    The radius a(t) grows as (t - 20)/2 from 20 s to 80 s and shrinks as (140 - t)/2 after; the
    altitude rises as 10 tanh(t/5), holds 10 m, then descends as (140 - t)/6 to reach 0 at 140 s.
    Past 140 s the reference stays at the end point.
    """
    t = min(max(t, 0.0), 140.0)
    if t < 20.0:
        a, da = 0.0, 0.0
        th = math.tanh(t / 5.0)
        z, vz, az = 10.0 * th, 2.0 * (1.0 - th * th), -0.8 * th * (1.0 - th * th)
    elif t < 80.0:
        a, da = (t - 20.0) / 2.0, 0.5
        z, vz, az = 10.0, 0.0, 0.0
    else:
        a, da = (140.0 - t) / 2.0, -0.5
        z, vz, az = (140.0 - t) / 6.0, -1.0 / 6.0, 0.0
    s, c = math.sin(_W * t), math.cos(_W * t)
    # x = a sin(wt), y = a cos(wt); a is piecewise linear so its second derivative is zero.
    x, y = a * s, a * c
    vx = da * s + a * _W * c
    vy = da * c - a * _W * s
    ax = 2.0 * da * _W * c - a * _W * _W * s
    ay = -2.0 * da * _W * s - a * _W * _W * c
    return (x, y, z), (vx, vy, vz), (ax, ay, az)
