"""The optional C twin of the simulator's per-step arithmetic (``TWIN``), and what it is given.

``simulator/_native.c`` transcribes the plant's RK4 step (``plant.py``, ``dynamics.py``; with
aerodynamics ``aerodynamics.py``, its ``rk4_aero_step`` taking :func:`rk4_constants` followed by
``AeroDerivative.aero_constants``) and the measured state's HIL fields (``sensors.py`` with
``dobc_sitl_shared/frames.py``'s conversions) operation for operation, so a flight gives the same
numbers to the bit with it or without it, about ten times faster in those two places. ``pip
install`` builds it where a C compiler is at hand; without one the build is skipped and the Python
reference runs. ``DOBC_PURE_PYTHON=1`` selects the reference even where the twin is built, and a
twin written for another version of its Python (its ``TRANSCRIBES`` block,
``dobc_sitl_shared/twin_digest.py``) is not used (``dobc_sitl_shared/twins.py`` holds the switch for
every twin).

The C computes with exactly the floats the Python computes with, so it is handed them: the
plant's constants (:func:`rk4_constants`) and the geodetic conversion's
(:func:`ned_to_geodetic_terms`), each built by the same expressions, from the same module
constants, as in its Python reference.
"""
from __future__ import annotations

import math

from dobc_sitl_shared import frames
from dobc_sitl_shared.config import VehicleParams
from dobc_sitl_shared.twins import PURE_PYTHON_ENV, Twin, load

__all__ = ["PURE_PYTHON_ENV", "TWIN", "module", "ned_to_geodetic_terms", "rk4_constants"]

module = load("simulator._native")
TWIN = Twin(module, "plant and state frame", "simulator/_native.c")


def rk4_constants(vehicle: VehicleParams) -> tuple:
    """The ``constants`` of the twin's ``rk4_step``, in the order of its ``Consts``.

    Parameters
    ----------
    vehicle : VehicleParams
        Table A1.

    Returns
    -------
    tuple of 15 floats
        ``dynamics.Derivative``'s constants (k_f, the arm l / sqrt(2), kappa, m, the weight m g,
        Ix, Iy, Iz, J, Iy - Iz, Iz - Ix, Ix - Iy, 1 / t_rot: the sub-expressions of eqs 1 to 7,
        evaluated as Derivative evaluates them), then Omega_min and Omega_max (the command clamp
        of ``Plant.step``).
    """
    v = vehicle
    return (v.k_f, v.l / math.sqrt(2.0), v.kappa, v.m, v.m * v.g, v.ix, v.iy, v.iz, v.j,
            v.iy - v.iz, v.iz - v.ix, v.ix - v.iy, 1.0 / v.t_rot, v.omega_min, v.omega_max)


ned_to_geodetic_terms = frames.ned_to_geodetic_terms
"""The ``geo`` of the twin's ``state_fields`` and ``ned_to_geodetic``
(:func:`dobc_sitl_shared.frames.ned_to_geodetic_terms`, shared with the autopilot's twin)."""
