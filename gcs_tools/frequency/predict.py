"""Predicted frequency responses of every controller about hover: ``gcs analyze predict``.

Each observer's closed loop is linearised from the flying code (``linearise.py``: one step of
the real flight controller and plant at 1 ms, differentiated), and these transfers of one
attitude axis are read off that one discrete state space (``lti.py``), up to Nyquist (500 Hz):

==================  =====================================  ===============================
name                input -> output                        unit of the magnitude
==================  =====================================  ===============================
``d_to_angle``      matched disturbance torque d (eq. 2)   rad / (N m)
                    -> the angle (true)
``d_to_dhat``       d -> the observer's estimate d_hat     (N m) / (N m); absent for none
``noise_to_rotor``  noise on the measured angle            (rad/s) / rad
                    -> rotor 1's command Omega_d1 (eq. 7)
``rate_noise_to_``  noise on the measured body rate        (rad/s) / (rad/s)
``rotor``           -> rotor 1's command
``d_to_rotor``      d -> rotor 1's command                 (rad/s) / (N m)
``r_to_angle``      attitude reference (an offboard         rad / rad
                    setpoint: angle only) -> the angle
``r_to_rotor``      attitude reference -> rotor 1's        (rad/s) / rad
                    command (how position noise, turned
                    into attitude references by eqs 24 to
                    26, reaches the rotors)
``r_to_dhat``       attitude reference -> d_hat            (N m) / rad; absent for none
``loop``            the loop broken at the plant input,    1
                    in this axis's torque direction
==================  =====================================  ===============================

Rotor 1 stands for all four: at hover each rotor's command moves by the same amount (with the
sign of eq. 6's column) for a torque about one axis. Magnitudes are in dB of those SI units,
phases in degrees of the output relative to the input, unwrapped upwards from 1 mHz (so the
branch does not depend on the frequencies asked for).

The margins of ``loop`` (``lti.margins``: gain, phase, disk, M_s, crossover) and the bandwidths
(where ``r_to_angle`` and ``d_to_dhat`` fall 3 dB below their steady-state gains, the steady
gain, the gain at the attitude scenario's 0.5 Hz and the peak of ``d_to_angle``, the peaks of the
noise paths) summarise each axis; :func:`margins_table` and :func:`responses_table` print them as
the tables of ``docs/frequency.md``, with ``d_to_rotor`` at 10 Hz (in the band of the
rotor-activity metric) and the peaks of the rotor paths.

Baseline controllers (``controllers=``, ``linearise.LINEARISED``) stand in the same result and
tables, labelled ``<controller>`` alone or ``<controller>+<observer>`` (as ``gcs compare``
labels them); backstepping's rows keep the observer's name.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.optimize import brentq

from dobc_sitl_shared.observers import OBSERVERS

from .linearise import ANGLE_OF, LINEARISED, NOT_LINEARISED, HoverLoop
from .lti import DiscreteSystem, log_grid, loop_from_injection, margins, peak, to_db, to_deg

__all__ = ["AXIS_NAMES", "TRANSFERS", "TRANSFER_UNITS", "SINE_HZ", "closed_loop", "default_grid",
           "predict", "label", "check_controllers", "margins_table", "responses_table", "json_ready", "transfer_system",
           "STEPS", "step_responses", "steps_table"]

AXIS_NAMES = ("roll", "pitch", "yaw")
TRANSFERS = ("d_to_angle", "d_to_dhat", "noise_to_rotor", "rate_noise_to_rotor", "d_to_rotor",
             "r_to_angle", "r_to_rotor", "r_to_dhat", "loop")
TRANSFER_UNITS = {
    "d_to_angle": "rad/(N m)", "d_to_dhat": "(N m)/(N m)", "noise_to_rotor": "(rad/s)/rad",
    "rate_noise_to_rotor": "(rad/s)/(rad/s)", "d_to_rotor": "(rad/s)/(N m)",
    "r_to_angle": "rad/rad", "r_to_rotor": "(rad/s)/rad", "r_to_dhat": "(N m)/rad", "loop": "1",
}
SINE_HZ = 0.5
HF_HZ = 10.0
"""A frequency in the band of the rotor-activity metric (high-passed at 5 Hz, docs/metrics.md):
the table gives ``d_to_rotor`` there."""
"""The attitude scenario's roll-disturbance sine (``configs/scenarios/attitude.yaml``): the
table gives ``d_to_angle`` there, which ``docs/results.md`` measures in flight."""
NYQUIST_HZ = 500.0
ZERO_BELOW_PEAK_DB = 120.0


def default_grid() -> np.ndarray:
    """The default frequencies: 0.01 Hz to Nyquist (500 Hz), 60 per decade, Hz."""
    return log_grid(0.01, NYQUIST_HZ, 60)


@lru_cache(maxsize=None)
def closed_loop(observer: str, controller: str = "backstepping") -> DiscreteSystem:
    """The linearised closed loop about hover at 1 m with the default configs (cached)."""
    return HoverLoop(observer, controller=controller).linearise()


def label(controller: str, observer: str) -> str:
    """A row's name: the observer for backstepping, else ``<controller>[+<observer>]``."""
    if controller == "backstepping":
        return observer
    return controller if observer == "none" else f"{controller}+{observer}"


def check_controllers(controllers, observers) -> None:
    """Refuse, with the reason, a controller this module cannot linearise, or one that takes
    no observer listed beside an observer (``ValueError``)."""
    from autopilot.control.registry import IMPLEMENTED
    for name in controllers:
        if name not in LINEARISED:
            why = NOT_LINEARISED.get(name)
            raise ValueError(f"controller {name} {why}" if why else
                             f"unknown controller {name!r}; one of {', '.join(LINEARISED)}")
        refusal = getattr(IMPLEMENTED.get(name), "observer_refusal", "")
        flown = [o for o in observers if o != "none"]
        if refusal and flown:
            raise ValueError(f"controller {name} takes no observer ({flown[0]}): {refusal}")


def transfer_system(system: DiscreteSystem, transfer: str, axis: str) -> DiscreteSystem:
    """The SISO channel of ``transfer`` for ``axis`` (not ``loop``: see :func:`_loop`)."""
    angle = ANGLE_OF[axis]
    pairs = {"d_to_angle": (angle, f"d_{angle}"), "d_to_dhat": (f"dhat_{angle}", f"d_{angle}"),
             "noise_to_rotor": ("u1", f"n_{angle}"), "d_to_rotor": ("u1", f"d_{angle}"),
             "rate_noise_to_rotor": ("u1", f"n_{'pqr'[AXIS_NAMES.index(axis)]}"),
             "r_to_angle": (angle, f"r_{angle}"), "r_to_rotor": ("u1", f"r_{angle}"),
             "r_to_dhat": (f"dhat_{angle}", f"r_{angle}")}
    output, input_ = pairs[transfer]
    return system.channel(output, input_)


def _loop(system: DiscreteSystem, axis: str):
    angle = ANGLE_OF[axis]
    return loop_from_injection(system.channel(f"v_{angle}", f"w_{angle}"))


def _nyquist(system: DiscreteSystem) -> float:
    """Half the system's sampling rate, Hz: 500 at 1 ms; 250 for Mellinger's 2 ms period."""
    return round(0.5 / system.dt, 6)


def _curve(freqs: np.ndarray, response, lagging: bool = False,
           nyquist_hz: float = NYQUIST_HZ) -> dict:
    """Magnitude and phase of ``response`` (a function of f) at ``freqs``.

    The phase is unwrapped along a dense grid from 1 mHz up, then read at ``freqs``: the same
    branch whatever frequencies are asked for (at 0 Hz, the principal value). ``lagging``
    (the loop transfer) puts the branch in (-360, 0] at 1 mHz, so the phase margin is read
    against -180 degrees as usual."""
    positive = freqs[freqs > 0.0]
    dense = np.union1d(log_grid(1e-3, nyquist_hz, 100), positive)
    unwrapped = to_deg(response(dense))
    if lagging:
        unwrapped = unwrapped - 360.0 * np.ceil(unwrapped[0] / 360.0)
    phase = dict(zip(dense.tolist(), unwrapped.tolist()))
    h = response(freqs)
    out_phase = [phase[f] if f > 0.0 else float(np.degrees(np.angle(v)))
                 for f, v in zip(freqs.tolist(), h)]
    return {"freq_hz": freqs.tolist(), "mag_db": to_db(h).tolist(), "phase_deg": out_phase}


def _bandwidth(siso: DiscreteSystem, f_max: float | None = None) -> float:
    """Lowest frequency where ``|H|`` falls 3 dB below ``|H(0)|``, Hz (nan: never)."""
    f_max = _nyquist(siso) if f_max is None else f_max
    dc = abs(siso.siso([0.0])[0])
    grid = log_grid(1e-3, f_max, 50)
    excess = np.abs(siso.siso(grid)) - dc / math.sqrt(2.0)
    below = np.nonzero(excess < 0.0)[0]
    if len(below) == 0:
        return math.nan
    k = below[0]
    if k == 0:
        return float(grid[0])
    return float(brentq(lambda f: abs(siso.siso([f])[0]) - dc / math.sqrt(2.0),
                        grid[k - 1], grid[k], xtol=1e-10))


def _peak(siso: DiscreteSystem) -> tuple[float, float]:
    """Frequency (Hz) and height (dB) of the largest ``|H|`` from 1 mHz to Nyquist."""
    grid = log_grid(1e-3, _nyquist(siso), 100)
    f, top = peak(lambda f: abs(siso.siso([f])[0]), grid, np.abs(siso.siso(grid)))
    return f, float(to_db(top))


STEPS = ("r_to_angle", "d_to_angle")
"""The step responses :func:`step_responses` gives: a unit attitude-reference step (rad/rad)
and a unit disturbance-torque step (rad per N m), each held from t = 0."""


def step_responses(system: DiscreteSystem, axis: str, seconds: float) -> dict:
    """The closed loop's responses to steps, by iterating its linear state space.

    Parameters
    ----------
    system : DiscreteSystem
        A closed loop of :func:`closed_loop`.
    axis : {"roll", "pitch", "yaw"}
    seconds : float
        Length, s; the samples are the system's (1 ms, or a lifted loop's period).

    Returns
    -------
    dict
        ``t_s`` and one list per name of :data:`STEPS` (the angle, rad, per unit step, at the
        start of each sample), with ``<name>_summary``: ``peak``, ``peak_s``, ``final`` (the
        last sample) and ``settling_s`` (after which it stays within 2 % of its peak of the
        final value and the final value, for a response that settles to a non-zero value).
    """
    n = int(round(seconds / system.dt)) + 1
    out = {"t_s": (np.arange(n) * system.dt).tolist()}
    for name in STEPS:
        y = transfer_system(system, name, axis).step_response(n)
        k = int(np.argmax(np.abs(y)))
        final = float(y[-1])
        band = 0.02 * max(abs(final), 1e-300)
        outside = np.nonzero(np.abs(y - final) > band)[0]
        settling = float((outside[-1] + 1) * system.dt) if len(outside) else 0.0
        out[name] = y.tolist()
        out[f"{name}_summary"] = {"peak": float(y[k]), "peak_s": k * system.dt, "final": final,
                                  "settling_s": settling}
    return out


def _axis(system: DiscreteSystem, observer: str, axis: str, freqs: np.ndarray,
          step_s: float | None = None) -> dict:
    out = {}
    if step_s is not None:
        out["steps"] = step_responses(system, axis, step_s)
    nyq = _nyquist(system)
    for name in TRANSFERS:
        if name == "loop":
            loop, _ = _loop(system, axis)
            out[name] = _curve(freqs, loop, lagging=True, nyquist_hz=nyq)
        elif name in ("d_to_dhat", "r_to_dhat") and observer == "none":
            out[name] = None        # backstepping alone estimates nothing
        else:
            out[name] = _curve(freqs, transfer_system(system, name, axis).siso, nyquist_hz=nyq)
    loop, sens = _loop(system, axis)
    out["margins"] = margins(loop, sens, nyq).as_dict()
    d_angle = transfer_system(system, "d_to_angle", axis)
    peak_hz, peak_db = _peak(d_angle)
    noise_hz, noise_db = _peak(transfer_system(system, "noise_to_rotor", axis))
    rate_hz, rate_db = _peak(transfer_system(system, "rate_noise_to_rotor", axis))
    ref_hz, ref_db = _peak(transfer_system(system, "r_to_rotor", axis))
    d_rotor = transfer_system(system, "d_to_rotor", axis)
    rotor_hz, rotor_db = _peak(d_rotor)
    dc = float(to_db(d_angle.siso([0.0])[0]))
    out["bandwidths"] = {
        "r_to_angle_hz": _bandwidth(transfer_system(system, "r_to_angle", axis)),
        "d_to_dhat_hz": (math.nan if observer == "none"
                         else _bandwidth(transfer_system(system, "d_to_dhat", axis))),
        # Integral action makes the steady gain zero; what the linearisation leaves of it (120 dB
        # and more below the peak) is rounding, reported as the zero it is.
        "d_to_angle_dc_db": dc if dc > peak_db - ZERO_BELOW_PEAK_DB else -math.inf,
        "d_to_angle_sine_db": float(to_db(d_angle.siso([SINE_HZ])[0])),
        "d_to_angle_peak_db": peak_db, "d_to_angle_peak_hz": peak_hz,
        "noise_to_rotor_peak_db": noise_db, "noise_to_rotor_peak_hz": noise_hz,
        "rate_noise_to_rotor_peak_db": rate_db, "rate_noise_to_rotor_peak_hz": rate_hz,
        "r_to_rotor_peak_db": ref_db, "r_to_rotor_peak_hz": ref_hz,
        "d_to_rotor_peak_db": rotor_db, "d_to_rotor_peak_hz": rotor_hz,
        "d_to_rotor_hf_db": float(to_db(d_rotor.siso([HF_HZ])[0])),
        "r_to_dhat_1hz_db": (math.nan if observer == "none" else float(to_db(
            transfer_system(system, "r_to_dhat", axis).siso([1.0])[0]))),
    }
    out["spectral_radius"] = system.spectral_radius
    return out


def predict(observers=OBSERVERS, axes=AXIS_NAMES, freqs_hz=None,
            controllers=("backstepping",), step_s: float | None = None) -> dict:
    """Predicted responses, margins and bandwidths: ``{observer: {axis: {...}}}``.

    Parameters
    ----------
    observers : sequence of str
        Registry names.
    axes : sequence of {"roll", "pitch", "yaw"}
    freqs_hz : array_like, optional
        Frequencies to evaluate at (Hz, within [0, 500]); default :func:`default_grid`. The
        margins and bandwidths are searched on their own dense grids whatever this is.
    controllers : sequence of str
        ``CTRL_TYPE`` names from ``linearise.LINEARISED``, each with every observer; the keys
        are then :func:`label`'s (the observer's name alone for backstepping).
    step_s : float, optional
        Also give each axis's step responses over this many seconds (``steps``:
        :func:`step_responses`).

    Returns
    -------
    dict
        Per observer and axis: each of :data:`TRANSFERS` as ``{"freq_hz", "mag_db",
        "phase_deg"}`` (``d_to_dhat`` is None for ``none``), ``margins`` (``lti.Margins``
        fields), ``bandwidths`` and the closed loop's ``spectral_radius``.
    """
    freqs = default_grid() if freqs_hz is None else np.asarray(freqs_hz, float)
    if np.any(freqs < 0.0) or np.any(freqs > NYQUIST_HZ):
        raise ValueError(f"frequencies must lie in [0, {NYQUIST_HZ:g}] Hz (Nyquist at 1 ms)")
    check_controllers(controllers, observers)
    result = {}
    for ctrl in controllers:
        for obs in observers:
            system = closed_loop(obs, ctrl)
            nyq = _nyquist(system)
            if freqs_hz is None:
                mine = freqs[freqs <= nyq]      # a lifted loop's Nyquist: 250 Hz at 2 ms
            elif np.any(freqs > nyq):
                raise ValueError(f"{ctrl}'s closed loop is sampled every {system.dt * 1e3:g} ms:"
                                 f" frequencies must lie in [0, {nyq:g}] Hz")
            else:
                mine = freqs
            result[label(ctrl, obs)] = {axis: _axis(system, obs, axis, mine, step_s)
                                        for axis in axes}
    return result


def json_ready(value):
    """``value`` with every non-finite float replaced by None (strict JSON has no inf/NaN)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fmt(value: float, digits: int) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if math.isinf(value):
        return "∞" if value > 0 else "-∞"
    return f"{value:.{digits}f}"


MARGINS_HEADER = ("| observer | axis | GM [dB] | GM down [dB] | PM [deg] | crossover [Hz] | "
                  "disk α | disk GM / PM [dB / deg] | M_s | M_s at [Hz] | delay margin [steps of 1 ms] |\n"
                  "|---|---|---|---|---|---|---|---|---|---|---|")
RESPONSES_HEADER = ("| observer | axis | r→angle BW [Hz] | d→d̂ BW [Hz] | d→angle DC [dB] | "
                    "d→angle at 0.5 Hz [dB] | d→angle peak [dB] (at Hz) | "
                    "d→rotor at 10 Hz [dB] | d→rotor peak [dB] (at Hz) | "
                    "r→rotor peak [dB] (at Hz) | angle noise→rotor peak [dB] (at Hz) | "
                    "rate noise→rotor peak [dB] (at Hz) | r→d̂ at 1 Hz [dB] |\n"
                    "|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def margins_table(result: dict) -> str:
    """The margins of :func:`predict`'s result as a Markdown table (dB, degrees, Hz)."""
    rows = [MARGINS_HEADER]
    for obs, axes in result.items():
        for axis, data in axes.items():
            m = data["margins"]
            rows.append(
                f"| {obs} | {axis} | {_fmt(m['gain_db'], 1)} | {_fmt(m['gain_low_db'], 1)} | "
                f"{_fmt(m['phase_deg'], 1)} | {_fmt(m['crossover_hz'], 2)} | "
                f"{_fmt(m['disk'], 3)} | {_fmt(m['disk_gain_db'], 2)} / "
                f"{_fmt(m['disk_phase_deg'], 1)} | {_fmt(m['ms'], 2)} | {_fmt(m['ms_hz'], 1)} | "
                f"{_fmt(m['delay_margin_s'] * 2.0 * NYQUIST_HZ, 1)} |")
    return "\n".join(rows)


STEPS_HEADER = ("| observer | axis | r→angle peak (at s) | r→angle final | r→angle 2 % settling [s] "
                "| d→angle peak [rad/(N m)] (at s) | d→angle final [rad/(N m)] |\n"
                "|---|---|---|---|---|---|---|")


def steps_table(result: dict) -> str:
    """The step responses' summaries of :func:`predict`'s result (``step_s`` given)."""
    rows = [STEPS_HEADER]
    for obs, axes in result.items():
        for axis, data in axes.items():
            r, d = data["steps"]["r_to_angle_summary"], data["steps"]["d_to_angle_summary"]
            rows.append(f"| {obs} | {axis} | {r['peak']:.4f} ({r['peak_s']:.3f}) | "
                        f"{r['final']:.4f} | {r['settling_s']:.3f} | {d['peak']:.4g} "
                        f"({d['peak_s']:.3f}) | {d['final']:.4g} |")
    return "\n".join(rows)


def responses_table(result: dict) -> str:
    """The bandwidths and response levels of :func:`predict`'s result as a Markdown table."""
    rows = [RESPONSES_HEADER]
    for obs, axes in result.items():
        for axis, data in axes.items():
            b = data["bandwidths"]
            rows.append(
                f"| {obs} | {axis} | {_fmt(b['r_to_angle_hz'], 2)} | "
                f"{_fmt(b['d_to_dhat_hz'], 1)} | "
                f"{_fmt(b['d_to_angle_dc_db'], 1)} | {_fmt(b['d_to_angle_sine_db'], 1)} | "
                f"{_fmt(b['d_to_angle_peak_db'], 1)} ({_fmt(b['d_to_angle_peak_hz'], 2)}) | "
                f"{_fmt(b['d_to_rotor_hf_db'], 1)} | "
                f"{_fmt(b['d_to_rotor_peak_db'], 1)} ({_fmt(b['d_to_rotor_peak_hz'], 1)}) | "
                f"{_fmt(b['r_to_rotor_peak_db'], 1)} ({_fmt(b['r_to_rotor_peak_hz'], 1)}) | "
                f"{_fmt(b['noise_to_rotor_peak_db'], 1)} "
                f"({_fmt(b['noise_to_rotor_peak_hz'], 1)}) | "
                f"{_fmt(b['rate_noise_to_rotor_peak_db'], 1)} "
                f"({_fmt(b['rate_noise_to_rotor_peak_hz'], 1)}) | "
                f"{_fmt(b['r_to_dhat_1hz_db'], 1)} |")
    return "\n".join(rows)
