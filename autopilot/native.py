"""The optional C twin of the autopilot's HIL state decoding, the imu rung's estimate snapshot and
the EKF's output (``TWIN``), and what it is given.

``autopilot/_native.c`` transcribes ``services/hil.py``'s ``decode_state`` (with the conversions of
``dobc_sitl_shared/frames.py`` it calls) operation for operation, so the controller sees the same numbers to
the bit with it or without it (``dobc_sitl_shared/twins.py`` loads it and holds the switch; a twin written
for another version of its Python is not used). The C computes with exactly the floats the Python
computes with: :func:`geodetic_to_ned_terms` hands it them.
"""
from __future__ import annotations

import math

from dobc_sitl_shared import frames
from dobc_sitl_shared.twins import PURE_PYTHON_ENV, Twin, load

__all__ = ["PURE_PYTHON_ENV", "TWIN", "euler_terms", "geodetic_to_ned_terms", "module",
           "ned_to_geodetic_terms"]

module = load("autopilot._native")
TWIN = Twin(module, "HIL state decoding, estimate snapshot and EKF output", "autopilot/_native.c")


def geodetic_to_ned_terms(home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> tuple:
    """The ``terms`` of the twin's ``decode_state``: every float ``frames.geodetic_to_ned``,
    ``frames.quat_to_euler`` and the attitude maps use for a home.

    Parameters
    ----------
    home_lat_deg, home_lon_deg : float
        Latitude and longitude of the origin, degrees.
    home_alt_m : float
        Altitude of the origin, m.

    Returns
    -------
    tuple of 15 floats
        The home's ECEF origin and rotation terms (7), a, e^2, 1 - e^2, ``radians(1.0)``, pi / 2,
        2 pi, pi and the gimbal-lock sine of ``quat_to_euler``.
    """
    f = frames
    return (*f._tangent_origin(home_lat_deg, home_lon_deg, home_alt_m), f.WGS84_A_M, f._E2,
            f._ONE_M_E2, math.radians(1.0), f._HALF_PI, f._TWO_PI, math.pi, f._GIMBAL_LOCK_SIN)


ned_to_geodetic_terms = frames.ned_to_geodetic_terms
"""The ``geo`` of the twin's ``estimate_snapshot``
(:func:`dobc_sitl_shared.frames.ned_to_geodetic_terms`, the simulator twin's too)."""


def euler_terms() -> tuple:
    """The ``terms`` of the twin's ``ekf_output``: the floats ``frames.quat_to_euler`` uses
    (its gimbal-lock sine, 2 pi, pi)."""
    return (frames._GIMBAL_LOCK_SIN, frames._TWO_PI, math.pi)
