"""The response metrics (gcs_tools/analysis/response.py, issue 23) against hand-computed values:
on arrays, and through flight_metrics on synthetic logs (real messages through the recorder,
tests/flight_synth.py) whose truth is the reference plus known offsets."""

import math

import numpy as np
import pytest
from flight_synth import HOVER_RAD_S, NO_LANDING, Flight, write_flight

from gcs_tools import strict_json
from gcs_tools.analysis import response
from gcs_tools.analysis.estimation import NO_ESTIMATE
from gcs_tools.analysis.metrics import flight_metrics

GUST_S = 3.0            # scenario time of the synthetic gust (the flight is armed at 0)
BUMP_M, BASE_M = 0.3, 0.01


def _metrics(tmp_path, gust_start_s=None, **flight):
    tables = write_flight(tmp_path / "f.mcap", Flight(**flight))
    return flight_metrics(tables, scenario="synthetic", observer="cdobc", seed=0, completed=True,
                          gust_start_s=gust_start_s, hover_rad_s=HOVER_RAD_S)


def _truth_times(metrics):
    """The truth's sample times inside the window, counted from its start (as the metrics)."""
    start, end = metrics["window_s"]
    t = np.arange(0.0, 6.0, 0.02)
    return t[(t >= start) & (t <= end)] - start


def test_landing_by_hand_on_arrays():
    """A descent at 0.5 m/s from 0.3 m, a bounce to 4 mm after the touchdown, and down again:
    timed from the last sample at 0.15 m, the speed the last one before the contact's."""
    t = np.arange(0.0, 1.2, 0.02)
    z = np.maximum(0.3 - 0.5 * t, 0.0)
    vz = np.where(z > 0.0, -0.5, 0.0)
    z[(t > 0.7) & (t < 0.8)] = 0.004                  # the bounce (z at 0 again after it)
    descent_s, speed, rebound = response.landing(t, z, vz)
    assert descent_s == pytest.approx(0.3, abs=1e-12)   # 0.15 m at t 0.30 s to 0 m at 0.60 s
    assert speed == 0.5 and rebound == 0.004
    # A second climb through 0.15 m and landing: the metrics are the last landing's.
    z2 = np.concatenate([z, np.maximum(0.2 - 0.25 * t[:50], 0.0)])
    vz2 = np.concatenate([vz, np.where(z2[60:] > 0.0, -0.25, 0.0)])
    t2 = np.concatenate([t, 1.2 + t[:50]])
    assert response.landing(t2, z2, vz2) == (pytest.approx(0.6, abs=1e-9), 0.25, 0.0)  # 0.15 / 0.25
    # The step after a contact may leave the vehicle a fraction of a micrometre up, rising
    # at 6e-5 m/s (the rotors near hover): that sample is the touchdown, not the one after it.
    z3, vz3 = z.copy(), vz.copy()
    z3[30], vz3[30] = 8e-8, 5.8e-5            # t = 0.60 s
    assert response.landing(t, z3, vz3)[:2] == (pytest.approx(0.3, abs=1e-12), 0.5)
    with pytest.raises(Exception, match="no touchdown after the last time at 0.15 m"):
        response.landing(t, z + 1.0, vz)
    with pytest.raises(Exception, match="never rose to 0.15 m"):
        response.landing(t, z * 0.1, vz)


def test_integrals_on_arrays_skip_the_intervals_next_to_a_gap():
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    e = np.array([[1.0, np.nan], [-1.0, np.nan], [2.0, np.nan], [np.nan, np.nan], [4.0, np.nan]])
    # IAE: (1 + 1)/2 0.5 + (1 + 2)/2 0.5, the intervals beside the NaN left out; ITAE likewise
    # with t |e|: (0 + 0.5)/2 0.5 + (0.5 + 2)/2 0.5.
    assert response.integral_abs(t, e) == [1.25, None]
    assert response.integral_abs(t, e, time_weighted=True) == [0.75, None]
    assert response.control_effort(t[:3], np.full((3, 4), 10.0) + [[0], [1], [2]], 10.0) == \
        pytest.approx(4 * ((0 + 1) / 2 * 0.5 + (1 + 4) / 2 * 0.5))
    # Tilt acos(cos 3 cos 4) = 4.9985 deg, then 5 deg: the peak is the second.
    assert response.peak_tilt_deg(np.radians([[3.0, 4.0, 0.0], [0.0, -5.0, 1.0]])) == \
        pytest.approx(5.0, rel=1e-12)
    assert response.peak_tilt_deg(np.radians([[3.0, 4.0, 0.0]])) == pytest.approx(
        math.degrees(math.acos(math.cos(math.radians(3)) * math.cos(math.radians(4)))))


def test_iae_itae_effort_and_tilt_of_constant_offsets(tmp_path):
    m = _metrics(tmp_path, position_offset_enu_m=(0.1, -0.05, 0.0),
                 attitude_offset_rad=(math.radians(2.0), 0.0, math.radians(-1.0)),
                 rotor_sine=(0.0, 30.0))
    t = _truth_times(m)
    span, weighted = t[-1] - t[0], (t[-1] ** 2 - t[0] ** 2) / 2
    iae, itae = m["iae_position_m_s"], m["itae_position_m_s2"]
    for axis, offset in (("x", 0.1), ("y", 0.05), ("norm", math.hypot(0.1, 0.05))):
        assert iae[axis] == pytest.approx(offset * span, rel=1e-4)
        assert itae[axis] == pytest.approx(offset * weighted, rel=1e-4)
    assert iae["z"] == pytest.approx(0.0, abs=1e-4)
    assert m["iae_attitude_deg_s"]["roll"] == pytest.approx(2.0 * span, rel=1e-4)
    assert m["iae_attitude_deg_s"]["yaw"] == pytest.approx(1.0 * span, rel=1e-4)
    assert m["itae_attitude_deg_s2"]["roll"] == pytest.approx(2.0 * weighted, rel=1e-4)
    # Four rotors at hover + 200 sin(pi t): 4 * 200^2 int sin^2(pi t) dt over the commands'
    # samples in the window (200 Hz, on the log's clock).
    start, end = m["window_s"]
    tc = np.arange(0.0, 6.0, 0.005)
    tc = tc[(tc >= start) & (tc <= end)]

    def primitive(x):
        return x / 2 - math.sin(2 * math.pi * x) / (4 * math.pi)
    assert m["control_effort_rad2_s"] == pytest.approx(
        4 * 200.0 ** 2 * (primitive(tc[-1]) - primitive(tc[0])), rel=1e-4)
    # Peak tilt of the truth: roll 0.2 sin(0.7 t) + 2 deg, pitch -0.15 cos(0.4 t).
    fine = np.linspace(start, end, 200001)
    tilt = np.arccos(np.cos(0.2 * np.sin(0.7 * fine) + math.radians(2.0))
                     * np.cos(0.15 * np.cos(0.4 * fine)))
    assert m["peak_tilt_deg"] == pytest.approx(math.degrees(tilt.max()), abs=0.02)
    assert m["missing"] == {"estimation_error": NO_ESTIMATE, **NO_LANDING,   # paper rung, no landing
                            **{key: "the scenario has no gust (wind.gusts)"
                               for key in ("gust_peak_deviation_m", "gust_recovery_time_s")}}
    assert m["gust_peak_deviation_m"] is None and m["gust_recovery_time_s"] is None
    strict_json.dumps(m)


def _bump(t):
    """0.01 m East all along, and a 0.3 m sin^2 bump over the 2 s after the gust."""
    u = t - GUST_S
    return (BASE_M + (BUMP_M * math.sin(math.pi * u / 2) ** 2 if 0.0 <= u <= 2.0 else 0.0),
            0.0, 0.0)


def test_gust_peak_and_recovery_by_hand(tmp_path):
    m = _metrics(tmp_path, gust_start_s=GUST_S, position_offset_fn=_bump)
    # The pre-gust RMS is 0.01 m, the band 0.02: the bump is back within it when 0.3 sin^2(pi u
    # / 2) <= 0.01, u = 2 - 2 asin(sqrt(1/30)) / pi = 1.8831 s; the first truth sample after it
    # is at 4.90 s on the log's clock, 1.90 s after the gust.
    assert m["gust_peak_deviation_m"] == pytest.approx(BASE_M + BUMP_M, rel=1e-4)
    u = 2.0 - 2.0 * math.asin(math.sqrt(BASE_M / BUMP_M)) / math.pi
    assert u == pytest.approx(1.8831, abs=1e-4)
    assert m["gust_recovery_time_s"] == pytest.approx(1.90, abs=1e-9)
    assert m["missing"] == {"estimation_error": NO_ESTIMATE, **NO_LANDING}


def test_a_gust_not_recovered_from_or_too_early_is_null_with_its_reason(tmp_path):
    stays = _metrics(tmp_path, gust_start_s=GUST_S,
                     position_offset_fn=lambda t: (BASE_M + (0.2 if t >= GUST_S else 0.0), 0, 0))
    assert stays["gust_peak_deviation_m"] == pytest.approx(0.21, rel=1e-4)
    assert stays["gust_recovery_time_s"] is None
    assert stays["missing"] == {"gust_recovery_time_s": "not back within 2 x the pre-gust RMS "
                                "(0.02 m) for 1 s by the end of the window",
                                "estimation_error": NO_ESTIMATE, **NO_LANDING}
    early = _metrics(tmp_path, gust_start_s=0.5, position_offset_fn=_bump)
    assert early["gust_peak_deviation_m"] is None and early["gust_recovery_time_s"] is None
    why = early["missing"]["gust_peak_deviation_m"]
    assert why.startswith("the gust starts 0.48 s after the first sample") and "1 s" in why
    assert early["missing"]["gust_recovery_time_s"] == why


def test_a_gust_is_measured_while_its_way_point_is_held_not_over_the_next_leg():
    """A 0.1 m bump after a gust at 3 s on a held way-point, then the next leg at 8 s whose
    0.5 m of tracking error is no gust's: the peak and recovery are the bump's. On a moving
    reference (no hold) the response is measured to the end, as before."""
    t = np.arange(0.0, 12.0, 0.02)
    reference = np.zeros((len(t), 3))
    reference[t >= 8.0, 0] = 5.0                     # the next leg
    bump = np.where((t >= 3.0) & (t <= 5.0), 0.1 * np.sin(np.pi * (t - 3.0) / 2.0) ** 2, 0.0)
    deviation = 0.01 + bump + np.where(t >= 8.0, 0.5, 0.0)
    end = response.gust_end_s(t, reference, 3.0, float(t[-1]))
    assert end == pytest.approx(7.98, abs=1e-9)      # the last sample before the leg
    peak, recovery_s, why = response.gust_response(t, deviation, 3.0, end)
    assert peak == pytest.approx(0.11, abs=1e-6) and why == ""
    # back within 2 x 0.01 m once 0.1 sin^2 <= 0.01: u = 2 - 2 asin(sqrt(0.1)) / pi = 1.795 s
    assert recovery_s == pytest.approx(1.80, abs=0.021)
    # Over the whole record (what the metric did before) the peak is the next leg's.
    assert response.gust_response(t, deviation, 3.0, float(t[-1]))[0] == pytest.approx(0.51)
    moving = np.outer(t, [0.3, 0.0, 0.0])
    assert response.gust_end_s(t, moving, 3.0, float(t[-1])) == float(t[-1])
