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


geodetic_to_ned_terms = frames.geodetic_to_ned_terms
"""The ``terms`` of the twin's ``decode_state``
(:func:`dobc_sitl_shared.frames.geodetic_to_ned_terms`)."""

ned_to_geodetic_terms = frames.ned_to_geodetic_terms
"""The ``geo`` of the twin's ``estimate_snapshot``
(:func:`dobc_sitl_shared.frames.ned_to_geodetic_terms`, the simulator twin's too)."""


def euler_terms() -> tuple:
    """The ``terms`` of the twin's ``ekf_output``: the floats ``frames.quat_to_euler`` uses
    (its gimbal-lock sine, 2 pi, pi)."""
    return (frames._GIMBAL_LOCK_SIN, frames._TWO_PI, math.pi)
