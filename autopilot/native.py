"""The optional C twin of the autopilot's HIL state decoding and the imu rung's estimate snapshot
(``TWIN``), and what it is given.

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

__all__ = ["PURE_PYTHON_ENV", "TWIN", "geodetic_to_ned_terms", "module", "ned_to_geodetic_terms"]

module = load("autopilot._native")
TWIN = Twin(module, "HIL state decoding", "autopilot/_native.c")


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


def ned_to_geodetic_terms(home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> tuple:
    """The ``geo`` of the twin's ``estimate_snapshot``: every float ``frames.ned_to_geodetic`` and
    ``frames.euler_enu_flu_to_ned_frd`` use for a home (the same 20 as the simulator twin's
    ``simulator.native.ned_to_geodetic_terms``, built the same way).

    Returns
    -------
    tuple of 20 floats
        The home's ECEF origin and rotation terms (7), the WGS-84 terms (a, e^2, e'^2, 1 - e^2,
        b^2, e^4, 2 e^4, e^2 (a^2 - b^2), a^2 / 2), then pi / 2, 2 pi, ``degrees(1.0)`` and pi.
    """
    f = frames
    return (*f._tangent_origin(home_lat_deg, home_lon_deg, home_alt_m),
            f.WGS84_A_M, f._E2, f._EP2, f._ONE_M_E2, f._B2, f._E4, f._TWO_E4, f._E2_A2_M_B2,
            f._HALF_A2, f._HALF_PI, f._TWO_PI, math.degrees(1.0), math.pi)
