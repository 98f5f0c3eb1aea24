"""Output-error-based disturbance observer (OEBDOBC), section 2.2.2, eq. (12), (A1), Table A4.

Structure (Kürkçü, Kasnaoğlu and Efe 2018, adapted per axis): a nominal plant ``1 / (I s^2)``
(eq. 9) driven by the applied torque gives ``y_n``; the same nominal plant driven by the
estimate gives ``y_obs``; the output error (eq. 12)

    epsilon = y - y_n - y_obs

is fed to the PD block K_obs of eq. (A1), ``d_hat = K_p epsilon + K_d epsilon_dot``. Since both
nominal plants are the same linear system, they are one model ``I y_m_ddot = u + d_hat`` with
``y_m = y_n + y_obs``, and the derivative of the error uses the measured Euler rates (eq. 3):
``epsilon_dot = y_dot - y_m_dot``, so nothing is differentiated numerically.

Eliminating the loop gives ``d_hat = K / (I s^2 + K) (I s^2 y - u)`` with ``K = K_d s + K_p``:
the same transfer function as CDOBC's Q(s), and Table A4 holds the same gains as Table A3, so
the two estimates agree up to the realisation (this one reads the angle as well as the rate).
Table A4's z column is zero: the altitude channel of every observer is zero.

Sign convention: ``d_hat`` estimates ``d`` of eq. (2), N m; ``U_corr = U_bs - d_hat``.
"""
from __future__ import annotations

from ..parameters import ParamSpec
from .base import axis_param, axis_specs
from .linear import LinearObserver

__all__ = ["Oebdobc"]

_FIELDS = (
    ("KP", "kp", 1e-4, 100.0, "OEBDOBC K_obs proportional gain of eq. A1, N m/rad"),
    ("KD", "kd", 1e-6, 10.0, "OEBDOBC K_obs derivative gain of eq. A1, N m s/rad"),
)


class Oebdobc(LinearObserver):
    """OEBDOBC (2.2.2): PD on the output error of a nominal model driven by ``u + d_hat``."""

    name = "oebdobc"

    @classmethod
    def param_specs(cls, section: dict) -> list[ParamSpec]:
        """``OEB_<AXIS>_KP`` and ``OEB_<AXIS>_KD`` (Table A4)."""
        return axis_specs(section, cls.name, "OEB", _FIELDS, "Table A4")

    def design(self, params, axis, inertia):
        """States (y_m, y_m_dot); ``d_hat = K_p (y - y_m) + K_d (y_dot - y_m_dot)``."""
        kp = params.get(axis_param("OEB", axis, "KP"))
        kd = params.get(axis_param("OEB", axis, "KD"))
        a = [[0.0, 1.0], [-kp / inertia, -kd / inertia]]
        b = [[0.0, 0.0, 0.0], [kp / inertia, kd / inertia, 1.0 / inertia]]
        return a, b, [[-kp, -kd]], [[kp, kd, 0.0]]
