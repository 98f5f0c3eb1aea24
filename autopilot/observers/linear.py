"""Observers that are one linear filter per axis: d_hat from (y, y_dot, u_applied).

CDOBC, OEBDOBC, EIDBC and TDDOBC differ only in their continuous design; this class does the
rest once for all of them: discretise each axis at the control rate (measured ``y`` and
``y_dot`` with a first-order hold, the applied torque with a zero-order hold; see
``discrete.py``), step it with floats, start it bumplessly, and refuse unstable designs.

Timing. The torque input is the mean torque over a step, known only once the rotor model has
advanced, i.e. at the next step. So at step k the state is first advanced over [k-1, k] with the
measurement of k-1 and the torque of [k-1, k], then the output is formed with the measurement of
k. Every design must therefore be strictly proper in the torque (no direct feed-through of u).
The transition over [k-1, k] is the part of the update at k known before it
(``autopilot/ahead.py``): the flight controller prepares it after its answer to step k-1, with
the torque the rotor model gives for [k-1, k].

All four designs estimate ``d = I y_ddot - u`` (the nominal plant 1/(I s^2) of eq. 9), so with
the body turning steadily (``y`` a ramp, ``y_dot`` constant) each settles on ``d_hat = -u``
whatever ``y`` is; ``tests/test_observers.py`` checks it. :meth:`LinearObserver.start_from`
relies on it.
"""
from __future__ import annotations

from ..discrete_lti import discretise
from ..parameters import ParamError
from .base import AXES, ZERO3, AttitudeSignals, Observer

__all__ = ["LinearObserver", "INPUTS", "HOLDS"]

# Input order of every design's B and D columns, and how each input varies within a step.
INPUTS = ("y", "y_dot", "u_applied")
HOLDS = ("foh", "foh", "zoh")


class LinearObserver(Observer):
    """Base of the observers realised as one discretised linear system per axis.

    Subclasses implement :meth:`design`.
    """

    def __init__(self, vehicle, params, dt):
        super().__init__(vehicle, params, dt)
        systems = []
        for axis, inertia in zip(AXES, (vehicle.ix, vehicle.iy, vehicle.iz)):
            a, b, c, d = self.design(params, axis, inertia)
            if d[0][INPUTS.index("u_applied")] != 0.0:
                raise ValueError(f"{self.name}: the design must not feed the torque through")
            system = discretise(a, b, c, d, dt, HOLDS)
            if not system.spectral_radius < 1.0:
                raise ParamError(f"{self.name}: these gains make the {axis} observer unstable "
                                 f"(discrete spectral radius {system.spectral_radius:.4f})")
            systems.append(system)
        self._systems = tuple(systems)
        self._prev = None         # (y, y_dot) of the last update

    def design(self, params, axis: str, inertia: float):
        """Continuous design ``(A, B, C, D)`` of one axis, inputs ordered as :data:`INPUTS`.

        Parameters
        ----------
        params : ParameterTable
            Current parameter values.
        axis : {"phi", "theta", "psi"}
        inertia : float
            I_x, I_y or I_z, kg m^2.
        """
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the state; the next :meth:`update` starts from a zero estimate."""
        self._prev = None
        self.drop()

    def start_from(self, sig: AttitudeSignals, estimate) -> tuple[float, float, float]:
        """Steady state of each axis for the current motion and ``u = -estimate``.

        That is the state the observer would be in had it watched the body turn at the current
        rate (``y`` a ramp of slope ``y_dot``) under ``d = estimate`` for a long time; it is
        then nudged so the estimate now is exactly ``estimate``.
        """
        dt = self.dt
        for system, y, y_dot, d in zip(self._systems, sig.y, sig.y_dot, estimate):
            system.settle((y, y_dot, -d), drift=(y_dot * dt, 0.0, 0.0), target=d)
        self._prev = (sig.y, sig.y_dot)
        self.drop()
        return tuple(estimate)

    def part(self, u_applied):
        """The three axes' states after the transition over the step just ended, or ``None``
        before the first update.

        The transition over [k-1, k] needs only the measurement of k-1 and the torque of
        [k-1, k] (see the module's Timing); :meth:`update` then forms the output at k.
        """
        prev = self._prev
        if prev is None:
            return None
        (y_phi, y_the, y_psi), (yd_phi, yd_the, yd_psi) = prev
        u_phi, u_the, u_psi = u_applied
        s_phi, s_the, s_psi = self._systems
        return (s_phi.next_state(s_phi.x, y_phi, yd_phi, u_phi),
                s_the.next_state(s_the.x, y_the, yd_the, u_the),
                s_psi.next_state(s_psi.x, y_psi, yd_psi, u_psi))

    def update(self, sig: AttitudeSignals) -> tuple[float, float, float]:
        """Advance over the last step and return ``d_hat`` (N m) for (phi, theta, psi)."""
        if self._prev is None:
            return self.start_from(sig, ZERO3)
        x_phi, x_the, x_psi = self.take(sig.u_applied)
        s_phi, s_the, s_psi = self._systems
        s_phi.x, s_the.x, s_psi.x = x_phi, x_the, x_psi
        y, y_dot = self._prev = (sig.y, sig.y_dot)
        # DiscreteStateSpace.output, without building the input tuples.
        return (s_phi.outputs(x_phi, y[0], y_dot[0], 0.0)[0],
                s_the.outputs(x_the, y[1], y_dot[1], 0.0)[0],
                s_psi.outputs(x_psi, y[2], y_dot[2], 0.0)[0])
