"""Discretise a continuous linear design once, then step it with plain Python floats.

Every filter of the control stack (the observers of section 2.2, the command filter of the
position loop) is designed in continuous time, as the paper does, and turned into

    xi[k+1] = Phi xi[k] + Gamma w[k],    z[k] = C xi[k] + D w[k]

once, at the control rate, when it is built or a parameter changes. Each input gets the hold
that describes how it really varies between samples:

- ``"zoh"``: held constant over the step. Exact for the rotor torque fed to the observers (we
  feed its mean over the step, see ``autopilot/control/rotor_model.py``) and for commands the
  controller itself computes once per step.
- ``"foh"``: linear between samples (triangle hold). Right for measured angles and rates of a
  rigid body: they are integrals of the (nearly piecewise-constant) torque, hence nearly
  piecewise linear over 1 ms. A zero-order hold would treat them as half a sample late.

The state transition is exact for both (the matrix exponential of Van Loan's block matrix, as
``scipy.signal.cont2discrete`` computes it and to the last bit: ``tests/test_discrete_lti.py``),
so the discrete poles are exactly ``exp(s dt)`` of the continuous ones and the DC gains are kept.
At 1 ms this matters: the observers' poles reach 250 to 480 rad/s. In closed loop on the plant,
the estimate of a torque step follows the continuous design's step response to within 0.1 % of
the step with these holds, but errs by up to 13 % (CDOBC), 22 % (OEBDOBC) and 23 % (TDDOBC)
with an all-ZOH design, and by up to 16 % and 23 % with Tustin (``tests/test_observers.py``
checks the first figure).

Mixing holds: the first-order hold (``cont2discrete(..., "foh")``) changes the state to
``xi = x - M1 w`` with ``M1`` built from the first-order-hold columns only, so the columns of
zero-order-hold inputs keep their ZOH ``Gamma`` and ``D``; the columns can therefore be taken
from the two discretisations.

Stepping: at these sizes (1 to 3 states, 1 to 3 inputs) numpy's per-call overhead alone exceeds
the arithmetic, and so does a Python loop over the matrix rows. Each system therefore compiles,
once, its two maps ``(x, w) -> Phi x + Gamma w`` and ``(x, w) -> C x + D w`` into straight-line
float code with the coefficients as literals (:func:`_linear_map`): a third of the cost of
``sum(map(mul, row, v))`` per row, with the same products summed in the same order (products
by an exact 0 or 1 left out), so for finite inputs the results are those of the loop up to the
sign of a zero (measured in ``benchmarks/controller_step.py``).
"""
from __future__ import annotations

import math
from operator import mul

import numpy as np
from scipy.linalg import expm

__all__ = ["DiscreteStateSpace", "discretise", "miso_from_tf"]

HOLDS = ("zoh", "foh")


def _linear_map(rows, n: int, m: int):
    """``f(x, w_0, ..., w_{m-1})``: the tuple of dot products ``row . (x, w)``, one per row.

    Generated as straight-line code, e.g. for ``rows = [[0.5, -2.0]]``, ``n = m = 1``::

        def linear_map(x, w0):
            x0, = x
            return (0.5 * x0 + -2.0 * w0, )

    No loop, no intermediate tuple, and a plain call (the state is one argument, so the caller
    needs no ``*x``, which would make the call a slow one). ``repr`` of a finite float reads back
    exactly and each dot product is summed left to right as ``sum`` does, so the results are
    those of the loop it replaces.
    """
    if not all(math.isfinite(c) for row in rows for c in row):
        raise ValueError("a discretised system needs finite coefficients")
    xs, ws = [f"x{i}" for i in range(n)], [f"w{j}" for j in range(m)]
    dots = "".join(_dot(row, xs + ws) + ", " for row in rows)
    unpack = f"    {', '.join(xs)}, = x\n" if n else ""
    namespace = {}
    exec(f"def linear_map(x, {', '.join(ws)}):\n{unpack}    return ({dots})\n",  # noqa: S102
         namespace)   # built from floats only
    return namespace["linear_map"]


def _dot(row, names) -> str:
    """Source of ``row . names``. Exact zeros and ones (selections such as ``C = [1, 0]``, the
    torque column of ``D``) cost nothing: for finite inputs that changes at most the sign of a
    zero result."""
    terms = [v if c == 1.0 else f"{c!r} * {v}" for c, v in zip(row, names) if c != 0.0]
    return " + ".join(terms) or "0.0"


class DiscreteStateSpace:
    """A discrete linear system stepped with plain floats.

    Build it with :func:`discretise`. The state is ``x`` (a sequence of floats); inputs ``w`` are
    sequences of floats in the order of the continuous design's ``B`` columns.

    Parameters
    ----------
    phi, gamma, c, d : array_like
        Discrete matrices, shapes (n, n), (n, m), (p, n), (p, m).

    Attributes
    ----------
    next_state, outputs : callable
        ``next_state(x, *w)`` is ``Phi x + Gamma w`` and ``outputs(x, *w)`` is ``C x + D w``,
        as tuples: what :meth:`advance` and :meth:`output` use, for hot loops that pass the
        inputs one by one.
    """

    __slots__ = ("x", "next_state", "outputs", "_out", "_settle", "spectral_radius")

    def __init__(self, phi, gamma, c, d):
        phi, gamma = np.atleast_2d(phi), np.atleast_2d(gamma)
        c, d = np.atleast_2d(c), np.atleast_2d(d)
        n, m = phi.shape[0], gamma.shape[1]
        # Each row multiplies the concatenation (x, w): one dot product per state or output.
        self.next_state = _linear_map(np.hstack([phi, gamma]).tolist(), n, m)
        self._out = tuple(tuple(map(float, row)) for row in np.hstack([c, d]))
        self.outputs = _linear_map(self._out, n, m)
        self.spectral_radius = float(max(abs(np.linalg.eigvals(phi)))) if n else 0.0
        # Steady states (see settle()): (I - Phi)^-1 Gamma and (I - Phi)^-1.
        if self.spectral_radius < 1.0:
            inverse = np.linalg.inv(np.eye(n) - phi)
            self._settle = tuple(tuple(tuple(map(float, row)) for row in m)
                                 for m in (inverse @ gamma, inverse))
        else:
            self._settle = None
        self.x = (0.0,) * n

    def output(self, w) -> tuple[float, ...]:
        """Outputs ``C x + D w`` at the current state for inputs ``w``."""
        return self.outputs(self.x, *w)

    def advance(self, w) -> None:
        """Move the state one step with inputs ``w`` held as designed."""
        self.x = self.next_state(self.x, *w)

    def settle(self, w, drift=None, target: float | None = None) -> None:
        """Put the state where steady inputs would leave it.

        Parameters
        ----------
        w : sequence of floats
            The inputs now.
        drift : sequence of floats, optional
            Change of each input per step (a ramp, such as an angle at a constant rate); the
            state is put on the trajectory the system follows for ``w + k drift``, at ``k = 0``.
            Constant inputs (the equilibrium) if omitted.
        target : float, optional
            Then move the state by the smallest step (along the first output row of ``C``) that
            makes the first output equal ``target`` for the inputs ``w``.

        Raises
        ------
        ValueError
            If the system is not asymptotically stable (it has no unique steady state).
        """
        if self._settle is None:
            raise ValueError("an unstable or marginally stable system has no equilibrium")
        gain, inverse = self._settle
        x = [sum(map(mul, row, w)) for row in gain]
        if drift is not None:
            # x_k = a + b k with (I - Phi) b = Gamma drift and (I - Phi) a = Gamma w - b.
            b = [sum(map(mul, row, drift)) for row in gain]
            x = [xi - sum(map(mul, row, b)) for xi, row in zip(x, inverse)]
        self.x = tuple(x)
        if target is not None:
            row = self._out[0][:len(x)]
            norm = sum(map(mul, row, row))
            if norm > 0.0:
                gap = (target - self.output(w)[0]) / norm
                self.x = tuple(xi + gap * ci for xi, ci in zip(x, row))


def discretise(a, b, c, d, dt: float, holds) -> DiscreteStateSpace:
    """Discretise a continuous state-space design with one hold per input.

    Parameters
    ----------
    a, b, c, d : array_like
        Continuous matrices, shapes (n, n), (n, m), (p, n), (p, m).
    dt : float
        Sample time, s.
    holds : sequence of {"zoh", "foh"}
        How each of the ``m`` inputs varies between samples (see the module docstring).

    Returns
    -------
    DiscreteStateSpace

    Examples
    --------
    A first-order lag 1/(s + 1) sampled at 0.1 s: after one step of a unit input it has reached
    1 - e^-0.1, its pole is e^-0.1, and its equilibrium is its DC gain:

    >>> lag = discretise([[-1.0]], [[1.0]], [[1.0]], [[0.0]], 0.1, ["zoh"])
    >>> lag.advance([1.0]); round(lag.output([1.0])[0], 6), round(lag.spectral_radius, 6)
    (0.095163, 0.904837)
    >>> lag.settle([1.0]); round(lag.output([1.0])[0], 12)
    1.0
    """
    a, b = np.atleast_2d(np.asarray(a, float)), np.atleast_2d(np.asarray(b, float))
    c, d = np.atleast_2d(np.asarray(c, float)), np.atleast_2d(np.asarray(d, float))
    holds = list(holds)
    if len(holds) != b.shape[1] or any(h not in HOLDS for h in holds):
        raise ValueError(f"need one hold from {HOLDS} per input, got {holds}")
    results = {h: _hold(a, b, c, d, dt, h) for h in set(holds)}
    phi, _, cd, _ = results[holds[0]]
    gamma = np.column_stack([results[h][1][:, j] for j, h in enumerate(holds)])
    dd = np.column_stack([results[h][3][:, j] for j, h in enumerate(holds)])
    return DiscreteStateSpace(phi, gamma, cd, dd)


def miso_from_tf(numerators, denominator):
    """State space of ``z = sum_j N_j(s) / den(s) w_j``: several inputs, one output.

    Parameters
    ----------
    numerators : sequence of array_like
        One polynomial per input, highest power first, degree at most that of ``denominator``.
    denominator : array_like
        The common denominator, highest power first.

    Returns
    -------
    a, b, c, d : ndarray
        A minimal realisation (observable canonical form): the dual of the controllable form
        that ``scipy.signal.tf2ss`` gives for the transposed, single-input system.
    """
    width = len(denominator)
    num = np.array([np.pad(np.asarray(n, float), (width - len(n), 0)) for n in numerators])
    a, b, c, d = _controllable_form(num, np.asarray(denominator, float))
    return a.T, c.T, b.T, d.T


def _hold(a, b, c, d, dt: float, hold: str):
    """``(Phi, Gamma, C, D)`` of ``(a, b, c, d)`` sampled at ``dt`` with every input on ``hold``.

    Van Loan's block exponential: for the zero-order hold ``expm(dt [[A, B], [0, 0]])`` holds Phi
    and Gamma in its top rows; for the first-order (triangle) hold ``expm([[A dt, B dt, 0],
    [0, 0, I], [0, 0, 0]])`` holds Phi = E11 and the ramp's E13, with Gamma = E12 - E13 + E11 E13
    and D + C E13 in the shifted state's coordinates. These are the operations, in this order,
    of ``scipy.signal.cont2discrete`` (whose import alone took 0.45 s of the autopilot's start-up).
    """
    n, m = a.shape[0], b.shape[1]
    if hold == "zoh":
        top = np.hstack((a, b))
        ms = expm(dt * np.vstack((top, np.zeros((m, n + m)))))
        return ms[:n, :n], ms[:n, n:], c, d
    em = np.zeros((n + 2 * m, n + 2 * m))
    em[:n, :n + m] = np.hstack((a, b)) * dt
    em[n:n + m, n + m:] = np.eye(m)
    ms = expm(em)
    e11, e12, e13 = ms[:n, :n], ms[:n, n:n + m], ms[:n, n + m:]
    return e11, e12 - e13 + e11 @ e13, c, d + c @ e13


def _controllable_form(num, den):
    """``(A, B, C, D)`` of the controllable canonical form of ``num[i](s) / den(s)``, one output
    per row of ``num`` (already as wide as ``den``), ``den`` normalised to a leading 1 first:
    the realisation ``scipy.signal.tf2ss`` gives, to the last bit."""
    num, den = num / den[0], den / den[0]
    k = len(den)
    d = num[:, :1].copy()
    if k == 1:
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((num.shape[0], 1)), d
    a = np.vstack((-den[1:][None, :], np.eye(k - 2, k - 1)))
    b = np.eye(k - 1, 1)
    c = num[:, 1:] - np.outer(num[:, 0], den[1:])
    return a, b, c, d
