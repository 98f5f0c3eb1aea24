"""Time-domain disturbance observer (TDDOBC), section 2.2.4, eqs (16) to (18), (A5)-(A7), Table A6.

Per axis (Yang, Chen and Li 2010), for the plant ``x_dot = A_n x + B_n (u + d)``:

    d_hat   = v + L x                                             (16)
    v_dot   = -L B_n (v + L x) - L (A_n x + B_n u)                (17)

so that ``d_hat_dot = L B_n (d - d_hat)``: a first-order estimate with bandwidth ``L B_n``.

State ordering. Eq. (18) writes ``x = [y, y_dot]^T``, but the matrices of (A5) to (A7),
``A_n = [[0, 0], [1, 0]]``, ``B_n = [1/I, 0]^T``, ``C_n = [0, 1]``, say ``x_1' = u / I`` and
``x_2' = x_1`` with ``y = x_2``: they only describe ``x = [y_dot, y]^T``. We keep the matrices
(they are what the gains were designed with) and use ``x = [y_dot, y]^T``; then
``L = [0.008, 0.003]`` (Table A6) gives ``L B_n = 0.008 / I``: 483 rad/s for roll and pitch,
273 rad/s for yaw. (1/I is derived from Table A1; the printed 60344, 60040, 34174 agree.)

``y_dot`` is the Euler rate of eq. (3) from the measured body rates and ``u`` the torque the
rotors apply (rotor model), the paper's ``U_corr`` of eq. (17).

Sign convention: ``d_hat`` estimates ``d`` of eq. (2), N m; ``U_corr = U_bs - d_hat``.
"""
from __future__ import annotations

from ..parameters import ParamSpec
from .base import axis_param, axis_specs
from .linear import LinearObserver

__all__ = ["Tddobc"]

_FIELDS = (
    ("L1", "l1", 1e-6, 1.0, "TDDOBC gain on y_dot, L_1 of eq. 16, N m s/rad"),
    ("L2", "l2", 0.0, 1.0, "TDDOBC gain on y, L_2 of eq. 16, N m/rad"),
)


class Tddobc(LinearObserver):
    """TDDOBC (2.2.4) with the state ``x = [y_dot, y]`` that (A5) to (A7) describe."""

    name = "tddobc"

    @classmethod
    def param_specs(cls, section: dict) -> list[ParamSpec]:
        """``TD_<AXIS>_L1`` and ``TD_<AXIS>_L2`` (Table A6)."""
        return axis_specs(section, cls.name, "TD", _FIELDS, "Table A6")

    def design(self, params, axis, inertia):
        """State v of eq. (17); output d_hat of eq. (16)."""
        l1 = params.get(axis_param("TD", axis, "L1"))
        l2 = params.get(axis_param("TD", axis, "L2"))
        lb = l1 / inertia                       # L B_n
        # v' = -lb (v + l1 y_dot + l2 y) - l2 y_dot - lb u   (L A_n x = l2 y_dot)
        b = [[-lb * l2, -(lb * l1 + l2), -lb]]  # inputs y, y_dot, u
        return [[-lb]], b, [[1.0]], [[l2, l1, 0.0]]
