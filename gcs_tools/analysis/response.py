"""Response metrics of a flight under disturbance: IAE and ITAE, control effort, peak tilt, a
gust's peak deviation and recovery time, and the landing's last descent (``docs/metrics.md``,
"Response to disturbances").

Each function works on arrays (times in s, counted from the analysis window's start, and values
sampled there), so each can be checked by hand; :func:`gcs_tools.analysis.metrics.flight_metrics`
feeds them the flight's signals. Integrals are trapezoids over the samples' own times, counting
only the intervals whose two ends are finite (a component without a reference contributes
nothing there, as it counts in no RMS).

Examples
--------
>>> import numpy as np
>>> t = np.array([0.0, 1.0, 2.0])
>>> integral_abs(t, np.array([[1.0], [-1.0], [3.0]]))         # (1 + 1)/2 + (1 + 3)/2
[3.0]
>>> integral_abs(t, np.array([[1.0], [-1.0], [3.0]]), time_weighted=True)   # 0.5 + 3.5
[4.0]
"""

from __future__ import annotations

import numpy as np

from gcs_tools.analysis import flight_data as fd

__all__ = ["integral_abs", "control_effort", "peak_tilt_deg", "gust_response", "first_gust_s",
           "gust_end_s", "landing", "GUST_DEFAULTS", "LANDING_HEIGHT_M", "CONTACT_M"]

#: Choices behind the gust metrics (docs/metrics.md says why each value).
GUST_DEFAULTS = {
    "pre_s": 5.0,  # the pre-gust RMS is measured over this long before the gust's start
    "min_pre_s": 1.0,  # and needs at least this much of it inside the window
    "factor": 2.0,  # recovered: back within this many pre-gust RMS
    "hold_s": 1.0,  # and staying there this long
}


LANDING_HEIGHT_M = 0.15
"""The landing's last descent is timed from this height (the land detector's, ``docs/design.md``
"Land detector"): where the ground effect of ``docs/disturbances.md`` acts, and below."""
CONTACT_M = 1e-3
"""A truth sample this close to the ground is on it: the plant holds a vehicle that meets the
ground at z = 0, and the step after the contact may lift it by a fraction of a micrometre (seen:
8e-8 m at +6e-5 m/s, rotors still near hover), which is not a flight."""


def first_gust_s(wind: dict | None) -> float | None:
    """The start of a scenario's first gust (scenario time, s), from its checked ``wind``; None
    without one. The gust metrics measure from it.

    >>> first_gust_s({"gusts": ({"start_s": 20.0}, {"start_s": 12.5})}), first_gust_s(None)
    (12.5, None)
    """
    gusts = (wind or {}).get("gusts") or ()
    return min(g["start_s"] for g in gusts) if gusts else None


def _trapezoid(t_s: np.ndarray, y: np.ndarray) -> list[float | None]:
    """Per column, the trapezoid integral of ``y`` over the intervals whose ends are finite;
    None for a column with no such interval."""
    if y.ndim == 1:
        y = y[:, None]
    dt = np.diff(t_s)[:, None]
    pairs = y[:-1] + y[1:]
    both = np.isfinite(pairs)
    areas = np.where(both, 0.5 * pairs * dt, 0.0).sum(axis=0)
    return [float(a) if both[:, k].any() else None for k, a in enumerate(areas)]


def integral_abs(t_s: np.ndarray, error: np.ndarray, time_weighted: bool = False
                 ) -> list[float | None]:
    """IAE ``int abs(e) dt`` (or ITAE ``int t abs(e) dt``, ``time_weighted``) per column.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times, s from the window's start (ITAE's weight t).
    error : ndarray, shape (n, k)
        The error per component; NaN where it has no reference.

    Returns
    -------
    list of float or None
        Per column, in the error's unit times s (ITAE: times s^2); None for a column with no
        two consecutive finite samples.
    """
    y = np.abs(error)
    if time_weighted:
        y = y * (t_s[:, None] if y.ndim == 2 else t_s)
    return _trapezoid(t_s, y)


def control_effort(t_s: np.ndarray, commands: np.ndarray, hover_rad_s: float) -> float | None:
    """``int sum_i (Omega_cmd,i - Omega_hover)^2 dt`` over the samples given, rad^2/s.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
    commands : ndarray, shape (n, 4)
        The rotor commands, rad/s.
    hover_rad_s : float
        The hover speed they deviate from, rad/s.
    """
    squared = ((commands - hover_rad_s) ** 2).sum(axis=1)      # NaN if any rotor is
    return _trapezoid(t_s, squared)[0]


def peak_tilt_deg(euler_rad: np.ndarray) -> float | None:
    """The largest angle between the body's z axis and the vertical, deg: ``acos(cos phi cos
    theta)`` (the third element of eq. 4's R e_z) over the samples; None without one."""
    cosine = np.cos(euler_rad[:, 0]) * np.cos(euler_rad[:, 1])
    cosine = cosine[np.isfinite(cosine)]
    if not cosine.size:
        return None
    return float(np.degrees(np.arccos(np.clip(cosine.min(), -1.0, 1.0))))


def gust_response(t_s: np.ndarray, deviation: np.ndarray, gust_t_s: float,
                  end_s: float | None = None, pre_s: float = GUST_DEFAULTS["pre_s"],
                  min_pre_s: float = GUST_DEFAULTS["min_pre_s"],
                  factor: float = GUST_DEFAULTS["factor"],
                  hold_s: float = GUST_DEFAULTS["hold_s"]) -> tuple[float, float | None, str]:
    """A gust's peak deviation and recovery time.

    The pre-gust RMS is that of ``deviation`` over ``[gust - pre_s, gust)`` (from the window's
    start if that is later). The peak is the largest deviation from the gust's start to
    ``end_s`` (:func:`gust_end_s`: while the reference holds still).
    Recovered is being back within ``factor`` pre-gust RMS and staying there for ``hold_s``: the
    recovery time is from the gust's start to the first sample, at or after the peak, that
    begins such a stretch; 0 when the deviation never left the band.

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Sample times, s.
    deviation : ndarray, shape (n,)
        The deviation (the position error's norm), m; NaN samples are left out.
    gust_t_s : float
        The gust's start on the same clock as ``t_s``.
    end_s : float, optional
        The end of what is measured (default the last sample): the peak is taken up to it and a
        recovery's stretch must end by it.

    Returns
    -------
    peak : float
        m.
    recovery_s : float or None
        None when the deviation is not back within the band for ``hold_s`` by the end.
    why : str
        Why ``recovery_s`` is None ('' otherwise).

    Raises
    ------
    MissingSignalError
        Less than ``min_pre_s`` before the gust, or no sample after it.
    """
    keep = np.isfinite(deviation)
    t_s, deviation = t_s[keep], deviation[keep]
    end_s = float(t_s[-1]) if end_s is None and len(t_s) else end_s
    before = (t_s >= gust_t_s - pre_s) & (t_s < gust_t_s)
    if not before.any() or gust_t_s - t_s[before][0] < min_pre_s:
        have = gust_t_s - t_s[before][0] if before.any() else 0.0
        raise fd.MissingSignalError(
            f"the gust starts {have:.3g} s after the first sample of the window that has a "
            f"reference: the pre-gust RMS needs {min_pre_s:g} s before it"
        )
    after = (t_s >= gust_t_s) & (t_s <= end_s + 1e-9)
    if not after.any():
        raise fd.MissingSignalError(f"no sample after the gust's start ({gust_t_s:g} s)")
    band = factor * float(np.sqrt(np.mean(deviation[before] ** 2)))
    t_after, d_after = t_s[after], deviation[after]
    i_peak = int(np.argmax(d_after))
    peak = float(d_after[i_peak])
    if peak <= band:
        return peak, 0.0, ""
    outside = d_after > band
    # A sample begins a stretch when no sample of [t, t + hold_s] is outside the band.
    ends = np.searchsorted(t_after, t_after + hold_s, side="right")
    count = np.concatenate(([0], np.cumsum(outside)))
    begins = (count[ends] == count[np.arange(len(t_after))]) & (t_after + hold_s <= end_s)
    begins[:i_peak] = False
    first = np.flatnonzero(begins)
    if first.size:
        return peak, float(t_after[first[0]] - gust_t_s), ""
    return peak, None, (f"not back within {factor:g} x the pre-gust RMS ({band:.3g} m) for "
                        f"{hold_s:g} s by the end of the window")


REFERENCE_MOVED_M = 0.01
"""The reference has moved (a new leg, the landing) once it is this far from where it was at
the gust's start: the gust's response is measured up to there (:func:`gust_end_s`)."""


def gust_end_s(t_s: np.ndarray, reference: np.ndarray, gust_t_s: float, end_s: float,
               moved_m: float = REFERENCE_MOVED_M, still_s: float = 1.0) -> float:
    """Where a gust's response ends: the last sample before the position reference leaves,
    by more than ``moved_m``, where it was at the gust's start (the vehicle holds a way-point
    and the next leg, or the landing, would count as the gust's); ``end_s`` if it never leaves
    it, or if the reference was not still over the ``still_s`` before the gust (a moving
    reference, the spiral's: the gust is measured to the end). Components without a reference
    (NaN) are left out.

    >>> t = np.arange(0.0, 10.0, 0.5)
    >>> ref = np.zeros((20, 3)); ref[14:, 0] = 5.0           # the next leg at 7 s
    >>> gust_end_s(t, ref, 2.0, 9.5), gust_end_s(t, np.zeros((20, 3)), 2.0, 9.5)
    (6.5, 9.5)
    >>> gust_end_s(t, np.outer(t, [0.2, 0.0, 0.0]), 2.0, 9.5)     # moving: to the end
    9.5
    """
    start = int(np.searchsorted(t_s, gust_t_s))
    if start >= len(t_s):
        return end_s

    def away_from(i0: int, rows: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            d = np.abs(rows - reference[i0])
        return np.where(np.isfinite(d), d, 0.0).max(axis=1) > moved_m

    before = int(np.searchsorted(t_s, gust_t_s - still_s))
    if away_from(start, reference[before:start + 1]).any():
        return end_s          # moving into the gust: measured to the end
    moved = np.flatnonzero(away_from(start, reference[start:]))
    if not moved.size:
        return end_s
    return min(end_s, float(t_s[start + moved[0] - 1]))


def landing(t_s: np.ndarray, z_up_m: np.ndarray, vz_up_m_s: np.ndarray,
            height_m: float = LANDING_HEIGHT_M) -> tuple[float, float, float]:
    """The landing's last descent from the true height and vertical speed (ENU, the ground at 0).

    The descent starts at the last sample at or above ``height_m`` that a touchdown follows (z
    within :data:`CONTACT_M` of 0: the plant's ground holds it there) and ends at that
    touchdown. Returns ``(final descent time s, touchdown speed m/s, rebound m)``: the descent's duration, the sink rate
    ``-vz`` of the last sample before the touchdown, and the greatest height of the samples
    after it (0, or the contact's fraction of a micrometre, for a vehicle that stays down; a
    bounce or a float lifts it).

    Raises :class:`gcs_tools.analysis.flight_data.MissingSignalError` (its text the reason) for
    a flight that never came down from ``height_m``.

    >>> t = np.arange(6) * 0.1
    >>> landing(t, np.array([0.3, 0.15, 0.08, 0.02, 0.0, 0.0]),
    ...         np.array([-1.0, -1.0, -0.6, -0.4, 0.0, 0.0]))
    (0.3, 0.4, 0.0)
    """
    z = np.asarray(z_up_m, dtype=float)
    ok = np.isfinite(z) & np.isfinite(vz_up_m_s)
    t_s, z, vz = np.asarray(t_s, float)[ok], z[ok], np.asarray(vz_up_m_s, float)[ok]
    high = np.flatnonzero(z >= height_m)
    if not high.size:
        raise fd.MissingSignalError(f"the vehicle never rose to {height_m:g} m")
    down = np.flatnonzero((z <= CONTACT_M) & (np.arange(z.size) > high[-1]))
    if not down.size:
        raise fd.MissingSignalError(f"no touchdown after the last time at {height_m:g} m")
    start, touch = high[-1], down[0]
    after = z[touch + 1:]
    # The duration in whole nanoseconds first (log times are whole nanoseconds), so the same
    # flight armed at another simulation time gives it to the bit (docs/design.md, "Metrics do
    # not depend on the arming instant either").
    duration_s = (round(t_s[touch] * 1e9) - round(t_s[start] * 1e9)) / 1e9
    return (duration_s, float(-vz[touch - 1]),
            float(after.max()) if after.size else 0.0)
