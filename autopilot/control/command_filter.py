"""Filtered differentiation of a computed reference: a second-order command filter.

The backstepping laws (eqs 21, 22) need ``r_d``, ``r_d_dot`` and ``r_d_ddot``. When phi_d and
theta_d come from the position loop (eq. 24) they have no analytic derivatives, and
differencing a signal built from noisy position and velocity (Table 1) amplifies the noise by
1/dt per derivative. Instead the raw command ``u`` drives

    r_ddot = wn^2 (u - r) - 2 zeta wn r_dot

and the filter's own ``r``, ``r_dot``, ``r_ddot`` are used together as the reference, so they are
consistent with each other (the attitude tracks ``r`` exactly, and ``r`` follows ``u`` with the
filter's lag, about ``2 zeta / wn``). Defaults (``configs/controllers/position.yaml``): wn = 20
rad/s, zeta = 1: a 0.1 s lag, several times faster than the K_v = 3 1/s velocity loop, while
the noise reaching ``r_d_ddot`` is limited to wn^2 times the command's.

The filter is discretised once (zero-order hold: ``u`` is computed once per step and constant in
between). A step forms the outputs from the state and the new command; the state transition over
the step needs only those two, so it is the part of the next step computed ahead
(``autopilot/ahead.py``).
"""
from __future__ import annotations

from ..ahead import Ahead
from ..discrete_lti import discretise

__all__ = ["CommandFilter"]


class CommandFilter(Ahead):
    """A critically damped (by default) second-order reference filter.

    Parameters
    ----------
    wn : float
        Natural frequency, rad/s.
    zeta : float
        Damping ratio.
    dt : float
        Step, s.
    """

    def __init__(self, wn: float, zeta: float, dt: float):
        w2, damp = wn * wn, 2.0 * zeta * wn
        a = [[0.0, 1.0], [-w2, -damp]]
        c = [[1.0, 0.0], [0.0, 1.0], [-w2, -damp]]
        self._ss = discretise(a, [[0.0], [w2]], c, [[0.0], [0.0], [w2]], dt, ["zoh"])
        self._u = None        # the last step's command, while its state transition is owed

    def step(self, u: float) -> tuple[float, float, float]:
        """Feed the raw command ``u``; return ``(r, r_dot, r_ddot)`` at this step.

        The state transition over the last step is done first (:meth:`part`, prepared or not).
        """
        ss = self._ss
        x = ss.x
        if self._u is not None:
            x = ss.x = self.take()
        self._u = u
        # DiscreteStateSpace.output, without building the input tuple.
        return ss.outputs(x, u)

    def part(self, key=None):
        """The state after the last step's transition, or ``None`` if none is owed (``key`` is
        unused: the transition needs only the state and the last command)."""
        u = self._u
        if u is None:
            return None
        ss = self._ss
        return ss.next_state(ss.x, u)

    @property
    def state(self) -> tuple[float, float]:
        """``(r, r_dot)`` now."""
        if self._u is not None:
            self._ss.x = self.take()
            self._u = None
        r, r_dot = self._ss.x
        return r, r_dot

    def hold(self, r: float, r_dot: float) -> None:
        """Set the state to a reference given elsewhere, so a later :meth:`step` continues it."""
        self._u = None
        self.drop()
        self._ss.x = (r, r_dot)
