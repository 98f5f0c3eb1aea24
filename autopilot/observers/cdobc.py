"""Conventional disturbance observer (CDOBC), section 2.2.1, eqs (9) to (11), Table A3.

The nominal plant of each attitude axis is ``1 / (I s^2)`` (eq. 9). The observer inverts it
(eq. 10, ``epsilon = I s^2 y``), subtracts the applied torque, and low-pass filters the
difference with Q(s):

    d_hat = Q(s) (I s^2 y - u),    Q(s) = (K_d s + K_p) / (I s^2 + K_d s + K_p)

Eq. (11) is garbled as printed; the design steps it follows (a PD controller ``K_d s + K_p``
closed around ``1 / (I s^2)``, the closed loop taken as Q) give the Q above: unit DC gain, and
with Table A3 (K_p = 0.2, K_d = 0.005) and I_x a natural frequency near 110 rad/s and damping
near 1.4 (poles at -48 and -254 rad/s).

Properness: ``Q(s) I s^2`` is improper on the angle, but the Euler rates of the measured body
rates (eq. 3) are available, so the observer is realised on ``y_dot``:

    d_hat = [I s Q(s)] y_dot - Q(s) u

where ``I s Q(s)`` is biproper (feed-through K_d) and ``Q(s)`` strictly proper: every filter is
proper and no signal is differentiated numerically.

Sign convention: ``d_hat`` estimates the matched torque ``d`` of eq. (2), N m; the controller
applies ``U_corr = U_bs - d_hat``. ``u`` is the torque the rotors apply (rotor model), not the
command: see ``autopilot/control/rotor_model.py`` for why that matters with these gains.
"""
from __future__ import annotations

from ..discrete_lti import miso_from_tf
from ..parameters import ParamSpec, spec_from_config
from .linear import LinearObserver

__all__ = ["Cdobc"]


class Cdobc(LinearObserver):
    """CDOBC (2.2.1): ``d_hat = Q(s) (I s^2 y - u)`` with the PD-derived Q of eq. (11)."""

    name = "cdobc"

    @classmethod
    def param_specs(cls, section: dict) -> list[ParamSpec]:
        """``CDOB_KP`` and ``CDOB_KD`` (Table A3, shared by the three axes)."""
        path = section.get("__file__", "<controller config>")
        where = "observers.cdobc"
        return [
            spec_from_config(section, "kp", path, where, name="CDOB_KP", min=1e-4, max=100.0,
                             source="Table A3",
                             description="CDOBC Q(s) design: PD proportional gain K_p, N m/rad"),
            spec_from_config(section, "kd", path, where, name="CDOB_KD", min=1e-6, max=10.0,
                             source="Table A3",
                             description="CDOBC Q(s) design: PD derivative gain K_d, N m s/rad"),
        ]

    def design(self, params, axis, inertia):
        """Inputs (y, y_dot, u): ``d_hat = I s Q y_dot - Q u`` over ``I s^2 + K_d s + K_p``."""
        kp, kd = params.get("CDOB_KP"), params.get("CDOB_KD")
        den = [inertia, kd, kp]
        return miso_from_tf([[0.0], [inertia * kd, inertia * kp, 0.0], [-kd, -kp]], den)
