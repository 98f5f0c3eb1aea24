"""The body axes in the world frame from Z-Y-X Euler angles, for the controllers that work on the
rotation matrix (SE(3), Mellinger) instead of the paper's Euler-angle error dynamics.

R = Rz(psi) Ry(theta) Rx(phi), the rotation of eq. (1)'s thrust direction (its third column);
its columns are the body's x, y and z axes expressed in the world frame.
"""
from __future__ import annotations

from math import cos, sin

__all__ = ["body_axes", "attitude_error"]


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


def attitude_error(d1, d2, d3, c1, c2, c3) -> tuple[float, float, float]:
    """``vee(R_d^T R - R^T R_d)`` from the columns ``d1, d2, d3`` of R_d and ``c1, c2, c3`` of R
    (``(R_d^T R)_ij = d_i . c_j``): Lee et al.'s ``2 e_R``, the firmware Mellinger's ``e_R``
    before its legacy pitch sign. One call instead of six dot products (``docs/performance.md``,
    the baselines' step): the same products summed in the same order.

    Examples
    --------
    >>> axes = body_axes(0.1, -0.2, 0.3)
    >>> attitude_error(*axes, *axes)
    (0.0, 0.0, 0.0)
    """
    return ((d3[0] * c2[0] + d3[1] * c2[1] + d3[2] * c2[2])
            - (d2[0] * c3[0] + d2[1] * c3[1] + d2[2] * c3[2]),
            (d1[0] * c3[0] + d1[1] * c3[1] + d1[2] * c3[2])
            - (d3[0] * c1[0] + d3[1] * c1[1] + d3[2] * c1[2]),
            (d2[0] * c1[0] + d2[1] * c1[1] + d2[2] * c1[2])
            - (d1[0] * c2[0] + d1[1] * c2[1] + d1[2] * c2[2]))
