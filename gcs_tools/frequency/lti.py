"""Discrete-time linear systems for frequency analysis: state space, frequency response, margins.

The loops this project analyses are sampled (1 ms) and have the delay of one sample in them, so
everything here is discrete-time throughout: a system is ``x[k+1] = A x[k] + B w[k]``,
``z[k] = C x[k] + D w[k]`` with a sample time ``dt``, and its frequency response at ``f`` Hz is

    H(f) = C (e^{j 2 pi f dt} I - A)^{-1} B + D,

evaluated exactly (one linear solve per frequency), up to the Nyquist frequency ``1 / (2 dt)``.
Nothing here knows about quadrotors; ``linearise.py`` builds the systems, ``predict.py`` reads
them.

Margins of a SISO loop transfer ``L`` (negative feedback, ``S = 1 / (1 + L)``):

- gain margin: at each phase crossover (``L`` real and negative) the factor ``1 / |L|`` by which
  the gain may rise (``|L| < 1`` there) or fall (``|L| > 1``, a conditionally stable loop) before
  the closed loop reaches the stability boundary; :func:`margins` reports the smallest rise
  (``gain_db``) and the smallest fall (``gain_low_db``, negative), in dB;
- phase margin: at each gain crossover (``|L| = 1``) the angle from ``L`` to -180 degrees; the
  smallest one is reported, with its frequency (``crossover_hz``);
- the disk margin (balanced, skew 0; Seiler, Packard and Gahinet, "An introduction to disk
  margins", IEEE Control Systems 2020): ``alpha = 1 / max |S - 1/2|``. The loop stays stable for
  every simultaneous gain and phase change ``f`` in the disk of diameter
  ``[(1 - alpha/2) / (1 + alpha/2), (1 + alpha/2) / (1 - alpha/2)]``: a gain margin of that range
  and a phase margin of ``2 atan(alpha / 2)`` together, which one crossing at a time can miss;
- ``M_s = max |S|``, the peak sensitivity: ``1 / M_s`` is the smallest distance of the Nyquist
  curve from -1.

Peaks are found on a dense logarithmic grid and refined by a bounded scalar search, crossings by
root finding between the grid points that bracket them (:func:`margins`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

__all__ = ["DiscreteSystem", "from_discrete_state_space", "log_grid", "Margins", "margins",
           "to_db", "to_deg", "loop_from_injection", "peak"]


@dataclass(frozen=True)
class DiscreteSystem:
    """A discrete-time linear system ``(A, B, C, D)`` with sample time ``dt``.

    Parameters
    ----------
    a, b, c, d : ndarray
        Shapes (n, n), (n, m), (p, n), (p, m).
    dt : float
        Sample time, s.
    inputs, outputs : tuple of str, optional
        Names of the columns of ``B`` and rows of ``C``, for :meth:`channel`.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    dt: float
    inputs: tuple = ()
    outputs: tuple = ()

    def __post_init__(self):
        n, m, p = self.a.shape[0], self.b.shape[1], self.c.shape[0]
        if self.a.shape != (n, n) or self.b.shape != (n, m) or self.c.shape != (p, n) \
                or self.d.shape != (p, m):
            raise ValueError(f"inconsistent shapes A {self.a.shape}, B {self.b.shape}, "
                             f"C {self.c.shape}, D {self.d.shape}")
        if self.inputs and len(self.inputs) != m or self.outputs and len(self.outputs) != p:
            raise ValueError("need one name per input and per output")

    @property
    def spectral_radius(self) -> float:
        """Largest ``|eigenvalue|`` of ``A``: below 1 for an asymptotically stable system."""
        return float(max(abs(np.linalg.eigvals(self.a)))) if self.a.size else 0.0

    @property
    def nyquist_hz(self) -> float:
        """``1 / (2 dt)``, Hz."""
        return 0.5 / self.dt

    def channel(self, output: str, input_: str) -> "DiscreteSystem":
        """The SISO system from the input named ``input_`` to the output named ``output``."""
        i, j = self.outputs.index(output), self.inputs.index(input_)
        return DiscreteSystem(self.a, self.b[:, [j]], self.c[[i], :], self.d[[i]][:, [j]],
                              self.dt, (input_,), (output,))

    def freqresp(self, freqs_hz) -> np.ndarray:
        """``H(f)`` at each frequency, shape (len(freqs), p, m); SISO: squeeze it.

        Parameters
        ----------
        freqs_hz : array_like
            Frequencies in [0, Nyquist], Hz.
        """
        freqs = np.atleast_1d(np.asarray(freqs_hz, float))
        z = np.exp(2j * math.pi * freqs * self.dt)
        # One batched LU solve of (z I - A) X = B for every frequency. Not a Schur or
        # Hessenberg form: their rotations mix the loop's decoupled blocks (the axes, the
        # altitude), and the rounding of one block then leaks into the tiny responses of another.
        pencil = z[:, None, None] * np.eye(self.a.shape[0]) - self.a
        rhs = np.broadcast_to(self.b.astype(complex), (len(freqs),) + self.b.shape)
        return self.c @ np.linalg.solve(pencil, rhs) + self.d

    def siso(self, freqs_hz) -> np.ndarray:
        """Frequency response of a single-input single-output system, shape (len(freqs),)."""
        if self.b.shape[1] != 1 or self.c.shape[0] != 1:
            raise ValueError("not a SISO system; take a channel() first")
        return self.freqresp(freqs_hz)[:, 0, 0]

    def step_response(self, samples: int) -> np.ndarray:
        """Response of a SISO system to a unit step applied from sample 0 (held), from the state
        at rest: ``y[k]`` for ``k = 0 .. samples - 1`` (``y[0] = D``), at ``k dt`` s.

        >>> DiscreteSystem(np.array([[0.5]]), np.array([[1.0]]), np.array([[1.0]]),
        ...                np.array([[0.0]]), 1.0).step_response(3).tolist()
        [0.0, 1.0, 1.5]
        """
        if self.b.shape[1] != 1 or self.c.shape[0] != 1:
            raise ValueError("not a SISO system; take a channel() first")
        x = np.zeros(self.a.shape[0])
        b, c, d = self.b[:, 0], self.c[0], float(self.d[0, 0])
        y = np.empty(samples)
        for k in range(samples):
            y[k] = c @ x + d
            x = self.a @ x + b
        return y

    def dcgain(self) -> np.ndarray:
        """``C (I - A)^{-1} B + D``, the steady-state gain (needs no eigenvalue at 1)."""
        return self.freqresp([0.0])[0].real


def from_discrete_state_space(system, dt: float) -> DiscreteSystem:
    """The matrices of an ``autopilot.discrete_lti.DiscreteStateSpace`` (what an observer flies).

    That class keeps its maps compiled into float code, not as matrices; both maps are linear,
    so evaluating them on unit vectors gives ``Phi``, ``Gamma``, ``C`` and ``D`` exactly.

    Parameters
    ----------
    system : autopilot.discrete_lti.DiscreteStateSpace
    dt : float
        Its sample time, s.
    """
    n = len(system.x)
    m = system.next_state.__code__.co_argcount - 1
    zero_x, zero_w = (0.0,) * n, [0.0] * m

    def unit(size, j):
        return tuple(1.0 if i == j else 0.0 for i in range(size))

    a = np.array([system.next_state(unit(n, j), *zero_w) for j in range(n)]).T.reshape(n, n)
    b = np.array([system.next_state(zero_x, *unit(m, j)) for j in range(m)]).T.reshape(n, m)
    p = len(system.outputs(zero_x, *zero_w))
    c = np.array([system.outputs(unit(n, j), *zero_w) for j in range(n)]).T.reshape(p, n)
    d = np.array([system.outputs(zero_x, *unit(m, j)) for j in range(m)]).T.reshape(p, m)
    return DiscreteSystem(a, b, c, d, dt)


def log_grid(f_min: float, f_max: float, per_decade: int = 100) -> np.ndarray:
    """Logarithmically spaced frequencies from ``f_min`` to ``f_max`` (both included), Hz."""
    count = max(2, int(round(per_decade * math.log10(f_max / f_min))) + 1)
    return np.geomspace(f_min, f_max, count)


def to_db(h) -> np.ndarray:
    """``20 log10 |h|``, dB (``-inf`` for exact zeros)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(h))


def to_deg(h) -> np.ndarray:
    """Phase of ``h`` in degrees, unwrapped along the array and starting in (-180, 180]."""
    return np.degrees(np.unwrap(np.angle(h)))


def loop_from_injection(t_injection: DiscreteSystem) -> tuple:
    """Loop transfer from a closed-loop injection test: ``(L, S)`` as functions of f (Hz).

    An injection ``w`` added to the plant input, with ``u`` the controller's output at that
    point, gives the closed-loop transfer ``T = u / w``. With the loop cut there (negative
    feedback, ``u = -L (u + w)``): ``T = -L / (1 + L)``, so ``L = -T / (1 + T)`` and the
    sensitivity at the plant input is ``S = 1 / (1 + L) = 1 + T``.

    Parameters
    ----------
    t_injection : DiscreteSystem
        SISO closed-loop system from ``w`` to ``u``.
    """
    memo = {}

    def injection(f):
        f = np.atleast_1d(np.asarray(f, float))
        key = f.tobytes()
        if key not in memo:          # loop and sensitivity are asked for the same grids
            memo.clear()
            memo[key] = t_injection.siso(f)
        return memo[key]

    def loop(f):
        t = injection(f)
        return -t / (1.0 + t)

    def sensitivity(f):
        return 1.0 + injection(f)
    return loop, sensitivity


@dataclass(frozen=True)
class Margins:
    """Stability margins of a SISO loop (see the module docstring).

    Attributes
    ----------
    gain_db : float
        Smallest gain increase to instability, dB (``inf``: none up to Nyquist).
    gain_low_db : float
        Smallest gain decrease to instability, dB, negative (``-inf``: none).
    phase_deg : float
        Smallest phase margin, degrees (``inf``: no gain crossover).
    crossover_hz : float
        Gain-crossover frequency of that phase margin, Hz (``nan``: none).
    phase_crossover_hz : float
        Phase-crossover frequency of ``gain_db``, Hz (``nan``: none).
    disk : float
        Balanced disk margin ``alpha``.
    disk_gain_db : float
        Upper end of the disk's gain range, ``20 log10((1 + alpha/2) / (1 - alpha/2))``, dB
        (``inf`` for ``alpha >= 2``).
    disk_phase_deg : float
        The disk's phase margin, ``2 atan(alpha / 2)``, degrees.
    ms : float
        Peak of ``|S|``.
    ms_hz : float
        Frequency of that peak, Hz.
    delay_margin_s : float
        Smallest pure delay that destabilises the loop, s: over every gain crossover ``f_i`` with
        phase margin ``PM_i``, the least ``(PM_i mod 360) / (360 f_i)`` (a delay ``tau`` lags the
        loop by ``360 f tau`` degrees and leaves its gain alone). ``inf``: no gain crossover.
    """

    gain_db: float
    gain_low_db: float
    phase_deg: float
    crossover_hz: float
    phase_crossover_hz: float
    disk: float
    disk_gain_db: float
    disk_phase_deg: float
    ms: float
    ms_hz: float
    delay_margin_s: float = math.inf

    def as_dict(self) -> dict:
        """Plain floats (``inf``/``nan`` kept; ``predict.py`` turns them into JSON)."""
        return {k: float(v) for k, v in self.__dict__.items()}


def _roots(fun, grid: np.ndarray, values: np.ndarray) -> list[float]:
    """Zeros of ``fun`` between grid points where ``values`` changes sign, refined."""
    out = []
    for k in np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]:
        a, b = grid[k], grid[k + 1]
        if fun(a) * fun(b) < 0.0:    # rounding can undo a sign change of nearly-zero values
            out.append(brentq(fun, a, b, xtol=1e-12, rtol=1e-12))
    out.extend(grid[values == 0.0].tolist())
    return out


def peak(fun, grid: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Maximum of ``fun`` (a scalar function of f): the largest of ``values`` (``fun`` on
    ``grid``), refined between its grid neighbours by a bounded search. Returns ``(f, max)``."""
    k = int(np.argmax(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best_f, best = grid[k], values[k]
    if hi > lo:
        res = minimize_scalar(lambda f: -fun(f), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-9 * hi})
        if -res.fun > best:
            best_f, best = res.x, -res.fun
    return float(best_f), float(best)


def margins(loop, sensitivity=None, nyquist_hz: float = 500.0, f_min: float = 1e-3,
            per_decade: int = 200) -> Margins:
    """Gain, phase and disk margins and ``M_s`` of a SISO loop, from ``f_min`` to Nyquist.

    Parameters
    ----------
    loop : callable
        ``L(f)`` for an array of frequencies (Hz), complex.
    sensitivity : callable, optional
        ``S(f)``; default ``1 / (1 + L(f))``. Pass the closed loop's own ``S`` where it is
        known more accurately than from ``L`` (near ``L = -1``).
    nyquist_hz : float
        Highest frequency, Hz (the loop is periodic beyond it).
    f_min : float
        Lowest frequency of the search grid, Hz.
    per_decade : int
        Density of the search grid.

    Returns
    -------
    Margins
    """
    if sensitivity is None:
        def sensitivity(f):
            return 1.0 / (1.0 + loop(f))
    grid = np.concatenate([log_grid(f_min, nyquist_hz * 0.999, per_decade),
                           [nyquist_hz]])
    values = loop(grid)

    def scalar(fun):
        return lambda f: fun(np.array([f]))[0]

    mag = scalar(lambda f: np.abs(loop(f)) - 1.0)
    crossings = _roots(mag, grid, np.abs(values) - 1.0)
    phase, cross_hz, delay_s = math.inf, math.nan, math.inf
    for f in crossings:
        pm = math.degrees(np.angle(-loop(np.array([f]))[0]))
        if abs(pm) < abs(phase):
            phase, cross_hz = pm, f
        if f > 0.0:
            delay_s = min(delay_s, (pm % 360.0) / (360.0 * f))
    imag = scalar(lambda f: loop(f).imag)
    phase_cross = [f for f in _roots(imag, grid, values.imag)
                   if loop(np.array([f]))[0].real < 0.0]
    if values[-1].real < 0.0 and abs(values[-1].imag) < 1e-9 * abs(values[-1]):
        phase_cross.append(nyquist_hz)     # L is real at Nyquist
    gain, gain_low, pc_hz = math.inf, -math.inf, math.nan
    for f in phase_cross:
        g = -20.0 * math.log10(abs(loop(np.array([f]))[0]))
        if g > 0.0 and g < gain:
            gain, pc_hz = g, f
        elif g <= 0.0 and g > gain_low:
            gain_low = g
    s_grid = sensitivity(grid)
    ms_hz, ms = peak(scalar(lambda f: np.abs(sensitivity(f))), grid, np.abs(s_grid))
    _, worst = peak(scalar(lambda f: np.abs(sensitivity(f) - 0.5)), grid, np.abs(s_grid - 0.5))
    alpha = 1.0 / worst
    disk_gain = (20.0 * math.log10((1.0 + alpha / 2.0) / (1.0 - alpha / 2.0))
                 if alpha < 2.0 else math.inf)
    return Margins(gain_db=gain, gain_low_db=gain_low, phase_deg=phase, crossover_hz=cross_hz,
                   phase_crossover_hz=pc_hz, disk=alpha, disk_gain_db=disk_gain,
                   disk_phase_deg=math.degrees(2.0 * math.atan(alpha / 2.0)), ms=ms, ms_hz=ms_hz,
                   delay_margin_s=delay_s)
