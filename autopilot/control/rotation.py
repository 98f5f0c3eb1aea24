"""The body axes in the world frame from Z-Y-X Euler angles, for the controllers that work on the
rotation matrix (SE(3), Mellinger) instead of the paper's Euler-angle error dynamics.

R = Rz(psi) Ry(theta) Rx(phi), the rotation of eq. (1)'s thrust direction (its third column);
its columns are the body's x, y and z axes expressed in the world frame.
"""
from __future__ import annotations

from math import cos, sin

__all__ = ["body_axes", "dot"]


def body_axes(phi: float, theta: float, psi: float) -> tuple[tuple, tuple, tuple]:
    """The columns (c1, c2, c3) of R = Rz Ry Rx: the body axes in the world frame.

    Examples
    --------
    >>> c1, c2, c3 = body_axes(0.0, 0.0, 0.0)
    >>> c1, c2, c3
    ((1.0, 0.0, -0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    """
    sphi, cphi, sth, cth, spsi, cpsi = sin(phi), cos(phi), sin(theta), cos(theta), sin(psi), \
        cos(psi)
    return ((cpsi * cth, spsi * cth, -sth),
            (cpsi * sth * sphi - spsi * cphi, spsi * sth * sphi + cpsi * cphi, cth * sphi),
            (cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi, cth * cphi))


def dot(a, b) -> float:
    """The dot product of two 3-vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
