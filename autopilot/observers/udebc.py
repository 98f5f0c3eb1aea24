"""Uncertainty and disturbance estimator based control (UDEBC), section 2.2.5, eq. (19), Table A7.

Unlike the other observers the UDE is a whole attitude law: it *replaces* eqs (21) to (23)
rather than correcting them. Per axis, with ``e = r_d - y`` and the sliding variable
``e_s = lambda e + e_dot``:

    U = I ((K + 1/T) e_s + (K/T) int(e_s) + lambda e_dot + r_d_ddot)           (19)

Erratum: eq. (19) prints ``lambda e_s_dot``, which would need the angular acceleration. The
derivation it simplifies (Sanz et al. 2016a; Zhong and Rees 2004) asks for ``e_dot``: with
``y_ddot = U / I + f`` and the UDE ``f_hat = G_f(s) (y_ddot - U / I)``, ``G_f = 1/(T s + 1)``,
the law ``U / I = r_d_ddot + lambda e_dot + K e_s - f_hat`` solves to eq. (19) with
``lambda e_dot``. It makes ``e_s`` decay at rate K and then ``e`` at rate lambda.

As an observer. Eq. (19) is ``U = U_0 - d_hat`` with the nominal law
``U_0 = I (r_d_ddot + lambda e_dot + K e_s)`` (:meth:`Udebc.nominal_torque`) and

    d_hat = -I (e_s + K int(e_s)) / T,

which tends to the matched torque ``d`` in steady state (there ``e_s = 0`` and ``U = -d``), so it
is reported as the estimate like the other observers' ``d_hat`` (N m).

Delay margin. The UDE's estimate loop is not fed by the applied torque: eq. (19) assumes the
torque it computes is applied at once. With T = 1 ms the loop gain is about
``1 / (T T_rot s^2)`` above the rotor corner (20 rad/s), crossing over near 140 rad/s with a
phase margin of about 8 degrees: a delay margin of about 1 ms. The plant's zero-order hold of
the command already uses half of it, so no further delay may exist anywhere in the chain (the
SITL's lockstep applies the answer to step k from k to k+1). This is why the paper sees the UDE
pass disturbance and noise to the actuators.

Anti-windup. The integral is frozen (conditional integration) while the law's output is beyond
the torque box ``[tau_min, tau_max]`` of Table A1 and ``e_s`` would push it further out: that box
is where the allocation clips torques. The integral starts from zero on arming (:meth:`reset`).
The integral uses the backward rectangle (this step's ``e_s`` included), which adds no delay.
"""
from __future__ import annotations

from ..parameters import ParamSpec
from .base import AXES, AttitudeSignals, Observer, axis_param, axis_specs

__all__ = ["Udebc"]

_FIELDS = (
    ("K", "k", 0.01, 100.0, "UDEBC error-dynamics gain K of eq. 19, 1/s"),
    ("T", "t_s", 1e-4, 1.0, "UDEBC estimator filter constant T of eq. 19, s"),
    ("LAM", "lambda", 0.01, 100.0, "UDEBC sliding-variable slope lambda of eq. 19, 1/s"),
)


class Udebc(Observer):
    """UDEBC (2.2.5): the attitude law of eq. (19), viewed as ``U_0 - d_hat``."""

    name = "udebc"

    def __init__(self, vehicle, params, dt):
        super().__init__(vehicle, params, dt)
        self._axes = tuple(
            (inertia,) + tuple(params.get(axis_param("UDE", axis, s)) for s in ("K", "T", "LAM"))
            for axis, inertia in zip(AXES, (vehicle.ix, vehicle.iy, vehicle.iz)))
        self._step = (dt, vehicle.tau_min, vehicle.tau_max)
        self.reset()

    @classmethod
    def param_specs(cls, section: dict) -> list[ParamSpec]:
        """``UDE_<AXIS>_K``, ``UDE_<AXIS>_T`` and ``UDE_<AXIS>_LAM`` (Table A7)."""
        return axis_specs(section, cls.name, "UDE", _FIELDS, "Table A7")

    def reset(self) -> None:
        """Zero the integrals of e_s (on arming)."""
        self._integral = [0.0, 0.0, 0.0]

    def nominal_torque(self, sig: AttitudeSignals, u_bs) -> tuple[float, float, float]:
        """``U_0 = I (r_d_ddot + lambda e_dot + K e_s)``, N m (backstepping's ``u_bs`` unused)."""
        a_phi, a_the, a_psi = self._axes
        e, e_dot, rdd = sig.e, sig.e_dot, sig.rd_ddot
        return (_nominal(a_phi, e[0], e_dot[0], rdd[0]), _nominal(a_the, e[1], e_dot[1], rdd[1]),
                _nominal(a_psi, e[2], e_dot[2], rdd[2]))

    def start_from(self, sig: AttitudeSignals, estimate) -> tuple[float, float, float]:
        """Set the integrals so that ``d_hat`` equals ``estimate`` now."""
        for i, ((inertia, k, t, lam), e, ed, d) in enumerate(
                zip(self._axes, sig.e, sig.e_dot, estimate)):
            self._integral[i] = -(t * d / inertia + lam * e + ed) / k
        return tuple(estimate)

    def update(self, sig: AttitudeSignals) -> tuple[float, float, float]:
        """Integrate ``e_s`` one step (unless winding up) and return ``d_hat`` (N m)."""
        a_phi, a_the, a_psi = self._axes
        step, z = self._step, self._integral
        e, e_dot, rdd = sig.e, sig.e_dot, sig.rd_ddot
        d_phi, z[0] = _estimate(a_phi, step, e[0], e_dot[0], rdd[0], z[0])
        d_the, z[1] = _estimate(a_the, step, e[1], e_dot[1], rdd[1], z[1])
        d_psi, z[2] = _estimate(a_psi, step, e[2], e_dot[2], rdd[2], z[2])
        return d_phi, d_the, d_psi


def _nominal(axis, e: float, e_dot: float, rd_ddot: float) -> float:
    """``U_0`` of one axis, N m; ``axis`` is ``(I, K, T, lambda)``."""
    inertia, k, _, lam = axis
    return inertia * (rd_ddot + lam * e_dot + k * (lam * e + e_dot))


def _estimate(axis, step, e, e_dot, rd_ddot, z) -> tuple[float, float]:
    """``(d_hat, integral)`` of one axis after a step; ``axis`` is ``(I, K, T, lambda)`` and
    ``step`` is ``(dt, tau_min, tau_max)``. The integral ``z`` of ``e_s`` moves by ``dt e_s``
    unless the law's output is beyond the torque box and ``e_s`` would push it further out."""
    inertia, k, t, lam = axis
    dt, lo, hi = step
    e_s = lam * e + e_dot
    gain = inertia / t
    z_new = z + dt * e_s
    d_hat = -gain * (e_s + k * z_new)
    u = inertia * (rd_ddot + lam * e_dot + k * e_s) - d_hat
    if (u > hi and e_s > 0.0) or (u < lo and e_s < 0.0):
        return -gain * (e_s + k * z), z
    return d_hat, z_new
