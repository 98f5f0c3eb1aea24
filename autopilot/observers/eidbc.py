"""Equivalent-input-disturbance observer (EIDBC), 2.2.3, eqs (13) to (15), (A2) to (A4), Table A5.

Per axis, the nominal plant in controllable canonical form (eqs A2 to A4):

    A_n = [[0, 0], [1, 0]],  B_n = [1, 0]^T,  C_n = [0, 1/I]

(the printed 60344, 60040 and 34174 are 1/I_x, 1/I_y and 1/I_z of Table A1, so they are derived
from the vehicle, not stored): ``x_1 = I y_dot`` (angular momentum), ``x_2 = I y``. The state
observer of eq. (13),

    x_hat_dot = A_n x_hat + B_n u + L (y - C_n x_hat),

is driven by the torque the rotors apply (rotor model). The equivalent input disturbance is the
part of the correction ``L (y - y_hat)`` that enters through B_n: eq. (14)'s
``B^+ = (B_n^T B_n)^-1 B_n^T`` applied to ``L`` gives ``B^+ L = L_1``, so

    d_hat = L_1 (y - C_n x_hat),   d_tilde = F(s) d_hat,   F(s) = T_e / (s + T_e)   (eq. 15)

with T_e = 100 rad/s (Appendix 5) and ``d_tilde`` the estimate used. In She et al. (2008) the
observer is driven by the nominal control ``u_f`` and ``u_f - u`` is added to the estimate; here
the observer is driven by the applied torque itself, so that term is zero by construction.

With Table A5 the observer's characteristic polynomial ``s^2 + L_2/I s + L_1/I`` is
``s^2 + 350 s + 30000`` on every axis (poles -150 and -200 rad/s: the Ackermann design, which
also confirms the ordering of L). Table A5's gains are per axis because 1/I differs.

Sign convention: ``d_tilde`` estimates ``d`` of eq. (2), N m; ``U_corr = U_bs - d_tilde``.
"""
from __future__ import annotations

from ..parameters import ParamSpec, spec_from_config
from .base import axis_param, axis_specs
from .linear import LinearObserver

__all__ = ["Eidbc"]

_FIELDS = (
    ("L1", "l1", 1e-4, 100.0, "EIDBC observer gain L_1 of eq. 13"),
    ("L2", "l2", 1e-6, 10.0, "EIDBC observer gain L_2 of eq. 13"),
)


class Eidbc(LinearObserver):
    """EIDBC (2.2.3): state observer of eq. (13), ``B^+ L`` of eq. (14), filter F of eq. (15)."""

    name = "eidbc"

    @classmethod
    def param_specs(cls, section: dict) -> list[ParamSpec]:
        """``EID_<AXIS>_L1``, ``EID_<AXIS>_L2`` (Table A5) and ``EID_TE`` (eq. 15)."""
        path = section.get("__file__", "<controller config>")
        return axis_specs(section, cls.name, "EID", _FIELDS, "Table A5") + [
            spec_from_config(section, "te_rad_s", path, "observers.eidbc", name="EID_TE",
                             min=1.0, max=2000.0, source="Appendix 5",
                             description="EIDBC low-pass F(s) cut-off T_e of eq. 15, rad/s")]

    def design(self, params, axis, inertia):
        """States (x_hat_1, x_hat_2, d_tilde); output d_tilde."""
        l1 = params.get(axis_param("EID", axis, "L1"))
        l2 = params.get(axis_param("EID", axis, "L2"))
        te = params.get("EID_TE")
        c = 1.0 / inertia
        # x_hat' = (A_n - L C_n) x_hat + B_n u + L y
        # d_tilde' = T_e (L_1 (y - c x_hat_2) - d_tilde)
        a = [[0.0, -l1 * c, 0.0],
             [1.0, -l2 * c, 0.0],
             [0.0, -te * l1 * c, -te]]
        b = [[l1, 0.0, 1.0],
             [l2, 0.0, 0.0],
             [te * l1, 0.0, 0.0]]
        return a, b, [[0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]]
