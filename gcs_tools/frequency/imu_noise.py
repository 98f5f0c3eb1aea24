"""The imu rung's rotor noise at hover, predicted from the sensors' noise figures.

On the ``imu`` sensing rung every controller flies on the filtered gyro and on an estimator's
attitude and position (``docs/sensing.md``), so the sensors' noise reaches the rotors through
the sensor filters, the estimator and the closed loop. This module predicts the rotor
commands' high-frequency RMS that ``gcs_tools.analysis.metrics.actuator_hf_rms`` measures in a
hover, from the noise densities of ``configs/vehicle/crazyflie2.yaml``, for each observer.

The loop. :class:`ImuHoverLoop` composes, in one process and in the order the SITL runs them
each 1 ms step, the real parts:

- ``simulator.plant.Plant`` (eqs 1 to 7, RK4 over 1 ms, the command held over the step);
- the simulator's sensor models (``simulator/sensor_frames.py`` ``ImuRung``: the specific force
  from the plant's own derivative, ``simulator/imu.py``'s MPU-9250 gyroscope and accelerometer
  with their on-chip 98 Hz and 41 Hz low-passes, ``simulator/mocap.py``'s 100 Hz motion capture
  with its latency), with their noise, bias and random walk set to zero and the ADC's step made
  negligible, so that the loop is the noiseless one and every noise is an input;
- the autopilot's estimator (``autopilot/estimation``, ``EST_TYPE``: the EKF by default), fed
  as the daemon feeds it (the motion capture's sample before the step's IMU sample, the
  estimator's clock from arming), with its 80 Hz 2-pole gyro and 30 Hz accelerometer
  low-passes (``lpf2p.py``) and its gyro-bias calibration, done at hover on the noiseless
  sensors before the flight starts (the bias found is zero);
- ``autopilot.flight_controller.FlightController`` holding a position setpoint (the position
  loop, eqs 24 to 26, backstepping, eqs 9 to 23, the observer, allocation eq. 6) on the
  estimate and the filtered gyro.

Linear part, taken from that code. The estimator works at 100 Hz (the EKF's prediction, the
motion capture) on 1 kHz samples, so the loop is periodic, not time-invariant: the response
to a noise sample depends on its phase within the period. :func:`impulse_responses` runs the
loop from a settled hover (the EKF's covariance at its periodic steady state, so its gains are
constant to first order) with one noise input perturbed by one sample at each phase of the
period, and differences the rotor commands against the unperturbed run: the columns of the
loop's linearisation, as ``linearise.HoverLoop`` takes its Jacobian by differences of one step.
Nothing here restates a filter or a gain.

The noise inputs (:data:`NOISE_INPUTS`), each white and independent of the others:

- the gyro's white noise before the on-chip filter, standard deviation ``N sqrt(f_s / 2)`` per
  1 ms sample for the one-sided density ``N`` (``simulator/sensor_noise.py``, as the
  simulator draws it);
- the gyro's quantisation after it, as uniform noise of one LSB (``LSB / sqrt(12)``): the
  filtered noise (1.8 mrad/s RMS) spans 1.7 LSBs (1.07 mrad/s), enough to treat the rounding
  error as white and independent of the signal; its share is under 1 % of the variance;
- the accelerometer's white noise before its on-chip filter (its quantisation, 1.4 mm/s^2
  against 66 mm/s^2 of noise per sample, is left out);
- the motion capture's position and attitude noise, one sample per measurement.

Left out, and why: the bias random walks (below 0.1 Hz, far under the 5 Hz high-pass), the
barometer (not used by the EKF by default) and the magnetometer (no estimator reads it).

Variance. The log records the commands every ``interval`` steps (ACTUATOR_OUTPUT_STATUS, every
10 ms by default, sampled at arming plus whole intervals, the estimator's phase), and the metric
high-passes that record with a zero-phase 4th-order Butterworth at 5 Hz. For an impulse at
phase ``r`` of the common period ``P`` (the lcm of the estimator's, the motion capture's and
the log's periods, in steps) let ``b_r[n]`` be the rotor command at the log's ``n``-th sample;
the time-averaged variance of the high-passed record is

    sigma^2 (interval / P) sum_r sum_n (g * b_r)[n]^2
        = sigma^2 (interval / P) sum_r (1 / 2 pi) int |B_r(e^jw)|^2 |H(e^jw)|^4 dw,

``g`` the zero-phase filter (``|H|^2`` forwards and backwards), summed over the inputs and
averaged over the four rotors as the metric averages them. This is ``|T(e^jw)|^2`` integrated
over the noise's spectrum, with the sampling of the log (and so its aliasing of everything up
to 500 Hz into 0 to 50 Hz) inside ``B_r``.

Measurement. :func:`hover_window` picks the part of a flight that the prediction is for: the
longest stretch over which the position reference does not move (the way-point hold of
``configs/scenarios/hover-imu.yaml``), from ``settle_s`` after it starts; there is no
disturbance and no manoeuvre in it, so what passes the 5 Hz high-pass is the sensors' noise.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import types
from functools import lru_cache

import numpy as np
from pymavlink.dialects.v20 import common as mavlink
from scipy import signal as sps

from autopilot.core_types import Setpoint
from autopilot.estimation import config as est_config
from autopilot.estimation import create
from autopilot.flight_controller import FlightController
from autopilot.services.telemetry import DEFAULT_INTERVALS_US
from dobc_sitl_shared import frames
from dobc_sitl_shared.config import load_controller, load_sensors, load_vehicle
from dobc_sitl_shared.observers import OBSERVERS
from gcs_tools.analysis import flight_data as fd
from gcs_tools.analysis.metrics import DEFAULTS, actuator_hf_rms
from simulator.plant import Plant
from simulator.rotors import hover_speed
from simulator.sensor_frames import ImuRung
from simulator.sensor_noise import white_std

__all__ = ["NOISE_INPUTS", "UnsettledLoop", "ImuHoverLoop", "impulse_responses", "rotor_hf_rms",
           "predict_rotor_hf", "hover_window", "flown_rotor_hf", "flown_from_logs", "rotor_hf_table"]

NOISE_INPUTS = ("gyro", "gyro_quantisation", "accel", "mocap_position", "mocap_attitude")
"""Where each noise enters (module docstring): gyro and accelerometer white noise before the
on-chip low-pass, the gyro's quantisation after it, the motion capture's noise on the measured
position (NED, m) and Euler angles (NED/FRD, rad)."""

_LOG_INTERVAL_US = DEFAULT_INTERVALS_US[mavlink.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS]
_QUIET_ADC_BITS = 52     # an LSB of 1e-14 rad/s: rounding far below the perturbations
_STEP_OF_SIGMA = 1e-2    # the perturbation, in standard deviations of its input
# A response that dies out leaves its last quarter little of its energy (below 1 % here: the
# slowest, the motion capture's position through the position loop); one that grows or settles
# into a limit cycle leaves it a quarter or more.
_TAIL_ENERGY = 0.1


class UnsettledLoop(RuntimeError):
    """The loop's response to one noise sample does not die out: its linearisation about hover
    is unstable (or too slow for the record), so no noise level has a finite prediction."""


class _Injected:
    """A sensor whose next sample gets ``pre`` added to its input or ``post`` to its output."""

    def __init__(self, sensor):
        self.sensor = sensor
        self.pre = self.post = None

    def sample(self, x: float, y: float, z: float):
        if self.pre is not None:
            x, y, z = x + self.pre[0], y + self.pre[1], z + self.pre[2]
            self.pre = None
        out = self.sensor.sample(x, y, z)
        if self.post is not None:
            out = (out[0] + self.post[0], out[1] + self.post[1], out[2] + self.post[2])
            self.post = None
        return out


def _quiet(sensors):
    """The sensors with every random term zero and a negligible ADC step."""
    def inertial(p):
        return dataclasses.replace(p, noise_density=0.0, turn_on_bias=(0.0, 0.0, 0.0),
                                   bias_random_walk=0.0, adc_bits=_QUIET_ADC_BITS)
    return dataclasses.replace(sensors, gyro=inertial(sensors.gyro),
                               accel=inertial(sensors.accel),
                               mocap=dataclasses.replace(sensors.mocap, position_std_m=0.0,
                                                         attitude_std_rad=0.0))


class ImuHoverLoop:
    """The imu rung's closed loop at hover, from the real plant, sensors, estimator and
    controller (module docstring), settled and ready to be perturbed.

    Parameters
    ----------
    observer : str
        Registry name (``none``, ``cdobc``, ...).
    estimator : str
        ``ekf`` or ``complementary`` (``EST_TYPE``).
    sensors : SensorParams, optional
        Default ``load_sensors()``; only the filters, rates and latency are used here.
    altitude_m : float
        Hover altitude, m.
    settle_s : float
        Flight time before the loop is ready (the estimator's covariance converges), s.
    dt : float
        The SITL's step, s.

    Attributes
    ----------
    period : int
        Steps in the loop's period: the lcm of the estimator's, the motion capture's and the
        log's periods.
    mocap_every, log_every : int
        The motion capture's and the log's periods, steps.
    """

    def __init__(self, observer: str, estimator: str = "ekf", sensors=None,
                 altitude_m: float = 1.0, settle_s: float = 3.0, dt: float = 0.001,
                 log_interval_s: float = _LOG_INTERVAL_US * 1e-6):
        if estimator not in ("ekf", "complementary"):
            raise ValueError(f"estimator {estimator!r}: the imu rung flies ekf or complementary")
        self.vehicle = vehicle = load_vehicle()
        self.dt = dt
        self.sensors = sensors or load_sensors()
        plant = self.plant = Plant(vehicle, dt)
        w = hover_speed(vehicle)
        plant.reset(pos_enu=(0.0, 0.0, altitude_m), omega=(w,) * 4)
        rung = ImuRung(plant._f, vehicle.g, _quiet(self.sensors), 0, dt, 0.0, 1, 1,
                       compiled=False)
        self._derivative = rung._derivative
        self.est = create(estimator, est_config.load(), vehicle.g)
        self.fc = FlightController(vehicle, load_controller(), observer=observer, dt=dt)
        self.fc.reset((w,) * 4)
        self.setpoint = Setpoint(mode="position", pos_m=(0.0, 0.0, altitude_m), yaw_rad=0.0)
        self.gyro, self.accel, self.mocap = _Injected(rung.gyro), _Injected(rung.accel), rung.mocap
        self.mocap_every = self.mocap.every
        self.log_every = round(log_interval_s / dt)
        est_every = round(self.est.period_s / dt)
        self.period = math.lcm(est_every, self.mocap_every, self.log_every)
        self._calibrate()
        self.k = 0
        self.est.restart_flight()
        self.mocap.restart(np.random.default_rng(0))     # its delay line emptied (no noise)
        self.run(self.period * math.ceil(settle_s / (dt * self.period)))

    def _inertial(self, s):
        view = types.SimpleNamespace(_derivative=self._derivative, _g=self.vehicle.g,
                                     gyro=self.gyro, accel=self.accel, _dt=self.dt)
        return ImuRung._inertial(view, s, self.plant.zero_input)

    def _calibrate(self) -> None:
        """The gyro-bias calibration window, at hover on the noiseless sensors."""
        k, est, s = 0, self.est, self.plant.state
        while not est.calibrated:
            self._sense(k, s, None)
            k += 1

    def _sense(self, k: int, s, mocap_noise) -> None:
        """The step's motion capture (before the IMU, as the batch orders them) and IMU."""
        *_, ax, ay, az, gx, gy, gz = self._inertial(s)
        pos = frames.enu_to_ned(s[0], s[1], s[2])
        euler = frames.euler_enu_flu_to_ned_frd(s[6], s[7], s[8])
        if mocap_noise is not None:
            kind, vec = mocap_noise
            if kind == "mocap_position":
                pos = tuple(a + b for a, b in zip(pos, vec))
            else:
                euler = tuple(a + b for a, b in zip(euler, vec))
        sample = self.mocap.step(k, pos, euler)
        dt = self.dt
        if sample is not None:
            self.est.position(sample[0] * dt, sample[1:4], sample[4])
        self.est.imu(k * dt, (gx, gy, gz), (ax, ay, az))

    def run(self, steps: int, impulse=None) -> np.ndarray:
        """Fly ``steps`` steps; the rotor commands, one row per step (rad/s).

        ``impulse``: ``(input, step, vector)`` adds ``vector`` (FRD for the inertial sensors)
        to one of :data:`NOISE_INPUTS` at the ``step``-th step of this run.
        """
        plant, fc, est, sp = self.plant, self.fc, self.est, self.setpoint
        out = np.empty((steps, 4))
        zero = plant.zero_input
        for j in range(steps):
            mocap_noise = None
            if impulse is not None and impulse[1] == j:
                kind, _, vec = impulse
                if kind == "gyro":
                    self.gyro.pre = vec
                elif kind == "gyro_quantisation":
                    self.gyro.post = vec
                elif kind == "accel":
                    self.accel.pre = vec
                else:
                    mocap_noise = (kind, vec)
            self._sense(self.k, plant.state, mocap_noise)
            u = fc.step(est.state(self.k * self.dt), sp)
            est.finish_step()            # after the answer, as the daemon does
            fc.finish_step()
            plant.step(u, zero)
            out[j] = u
            self.k += 1
        return out

    def copy(self) -> ImuHoverLoop:
        """An independent copy (the plant rebuilt from its state: it does not deep-copy)."""
        plant, derivative = self.plant, self._derivative
        self.plant = self._derivative = None
        twin = copy.deepcopy(self)
        self.plant, self._derivative = plant, derivative
        twin.plant = Plant(self.vehicle, self.dt)
        twin.plant.state = list(plant.state)
        twin._derivative = twin.plant._f
        return twin

    def sigma(self, kind: str) -> float:
        """Standard deviation of one sample of a noise input, in its SI unit."""
        s = self.sensors
        if kind == "gyro":
            return white_std(s.gyro.noise_density, 1.0 / self.dt)
        if kind == "gyro_quantisation":
            return 2.0 * s.gyro.full_scale / 2 ** s.gyro.adc_bits / math.sqrt(12.0)
        if kind == "accel":
            return white_std(s.accel.noise_density, 1.0 / self.dt)
        if kind == "mocap_position":
            return s.mocap.position_std_m
        if kind == "mocap_attitude":
            return s.mocap.attitude_std_rad
        raise ValueError(f"unknown noise input {kind!r}; one of {', '.join(NOISE_INPUTS)}")


def impulse_responses(loop: ImuHoverLoop, kind: str, duration_s: float = 1.5) -> np.ndarray:
    """The rotor commands' response per unit of one noise sample, at every step.

    Returns
    -------
    ndarray, shape (axes 3, phases P, steps, rotors 4)
        For each axis of the input and each phase ``r`` of :attr:`ImuHoverLoop.period` at which
        the sample enters (the motion capture's noise only where it measures: other phases are
        zero), the change of the four commands from the start of the period on, (rad/s) per
        unit. Differences against the unperturbed run, with a step of 1 % of the input's
        standard deviation.
    """
    steps = loop.period * math.ceil(duration_s / (loop.dt * loop.period))
    base = loop.copy().run(steps)
    h = np.zeros((3, loop.period, steps, 4))
    eps = _STEP_OF_SIGMA * loop.sigma(kind)
    mocap = kind.startswith("mocap")
    for axis in range(3):
        for r in range(loop.period):
            if mocap and (loop.k + r) % loop.mocap_every:
                continue
            vec = [0.0, 0.0, 0.0]
            vec[axis] = eps
            h[axis, r] = (loop.copy().run(steps, (kind, r, tuple(vec))) - base) / eps
            _check_settled(h[axis, r], kind, axis, r)
    return h


def _check_settled(response: np.ndarray, kind: str, axis: int, phase: int) -> None:
    energy = np.sum(response ** 2, axis=1)
    tail = energy[-len(energy) // 4:].sum() / max(energy.sum(), 1e-300)
    if tail > _TAIL_ENERGY:
        raise UnsettledLoop(
            f"the rotor commands' response to one {kind} sample (axis {axis}, phase {phase}) "
            f"has not decayed: its last quarter holds {tail:.0%} of its energy. The loop "
            "linearised about hover is unstable on this rung, so its hover is a limit cycle "
            "that no noise prediction describes")


def rotor_hf_rms(h: np.ndarray, sigma: float, log_every: int,
                 cutoff_hz: float = DEFAULTS["hf_cutoff_hz"],
                 order: int = DEFAULTS["hf_filter_order"], dt: float = 0.001,
                 nfft: int = 8192) -> float:
    """The RMS that ``actuator_hf_rms`` measures of the commands driven by white noise of
    standard deviation ``sigma`` per sample through the responses ``h``
    (:func:`impulse_responses`), rad/s: the module docstring's sum."""
    period = h.shape[1]
    fs = 1.0 / (dt * log_every)
    sos = sps.butter(order, cutoff_hz, btype="highpass", fs=fs, output="sos")
    # At the rfft's bins (an integer worN would space them fs / 2 / (nfft / 2 + 1) apart)
    _, resp = sps.sosfreqz(sos, worN=np.fft.rfftfreq(nfft, 1.0 / fs), fs=fs)
    weight = np.abs(resp) ** 4                      # forwards and backwards: |H|^2, squared
    total = 0.0
    for r in range(period):
        b = h[:, r, ::log_every]                    # at the log's samples: (axes, n, rotors)
        spectrum = np.abs(np.fft.rfft(b, n=nfft, axis=1)) ** 2 * weight[None, :, None]
        # Parseval for a real sequence from its one-sided FFT
        energy = (spectrum[:, 0] + 2.0 * spectrum[:, 1:-1].sum(axis=1) + spectrum[:, -1]) / nfft
        total += energy.sum(axis=0).mean()          # the three axes; the mean over the rotors
    return math.sqrt(sigma ** 2 * total * log_every / period)


@lru_cache(maxsize=None)
def predict_rotor_hf(observer: str, estimator: str = "ekf",
                     inputs: tuple = NOISE_INPUTS) -> dict:
    """Predicted rotor high-frequency RMS at hover on the imu rung, rad/s.

    Returns
    -------
    dict
        ``{"total": float, "inputs": {input: float}, "unsettled": None}``: the RMS from all of
        ``inputs`` (their variances add: independent) and from each alone; or, when the loop's
        response does not die out (:class:`UnsettledLoop`), ``{"total": None, "inputs": {},
        "unsettled": why}``.
    """
    loop = ImuHoverLoop(observer, estimator)
    try:
        parts = {kind: rotor_hf_rms(impulse_responses(loop, kind), loop.sigma(kind),
                                    loop.log_every) for kind in inputs}
    except UnsettledLoop as exc:
        return {"total": None, "inputs": {}, "unsettled": str(exc)}
    return {"total": math.sqrt(sum(v * v for v in parts.values())), "inputs": parts,
            "unsettled": None}


def hover_window(tables, settle_s: float = 1.0) -> tuple[float, float]:
    """The longest stretch of a flight with a constant position reference, from ``settle_s``
    after it starts to its end: simulation times, s."""
    ref = fd.position_reference(tables)
    still = np.all(np.abs(np.diff(ref.values, axis=0)) < 1e-9, axis=1)
    best, start = (0, 0), None
    for i, flag in enumerate(np.append(still, False)):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    if best[1] == best[0]:
        raise fd.MissingSignalError("no stretch of constant position reference to measure")
    t0, t1 = ref.t_s[best[0]] + settle_s, ref.t_s[best[1]]
    if t1 <= t0:
        raise fd.MissingSignalError(f"the hover lasts {ref.t_s[best[1]] - ref.t_s[best[0]]:.3g} s,"
                                    f" not more than the {settle_s:g} s it settles for")
    return float(t0), float(t1)


def flown_rotor_hf(tables, settle_s: float = 1.0) -> tuple[float, tuple[float, float]]:
    """``actuator_hf_rms`` over a flight's :func:`hover_window`: (rad/s, the window)."""
    window = hover_window(tables, settle_s)
    return actuator_hf_rms(tables, window)[0], window


def flown_from_logs(paths) -> dict:
    """:func:`flown_rotor_hf` of ``gcs fly --log`` files, keyed by the observer each log's
    autopilot reports: ``{observer: (rad/s, window)}``.

    Raises
    ------
    ValueError
        A log of another controller than backstepping, a log flown on the paper rung (no
        estimate in it: the prediction is of the imu rung), or two logs of one observer.
    """
    from gcs_tools.analysis.estimation import NO_ESTIMATE, estimate
    from gcs_tools.analysis.flight_data import MESSAGES, MissingSignalError
    from gcs_tools.logreader import read_log
    out = {}
    for path in paths:
        log = read_log(str(path), names=(*MESSAGES, "ODOMETRY"))   # ODOMETRY: the rung
        autopilot = log.metadata.get("autopilot", {})
        observer = autopilot.get("observer", log.metadata.get("flight", {}).get("observer"))
        controller = autopilot.get("controller", "backstepping")
        if controller != "backstepping":
            raise ValueError(f"{path}: flown with {controller}; the imu rung's prediction is "
                             "backstepping's")
        if observer in out:
            raise ValueError(f"{path}: a second log of {observer}")
        tables = log.merged_tables()
        try:
            estimate(tables)
        except MissingSignalError:
            raise ValueError(f"{path}: {NO_ESTIMATE}; the prediction is of the imu rung: fly "
                             "configs/scenarios/hover-imu.yaml (sensing: imu)") from None
        out[observer] = flown_rotor_hf(tables)
    return out


def rotor_hf_table(predicted: dict, flown: dict | None = None) -> str:
    """Markdown: per observer the predicted total, each input's share and, when ``flown``
    gives one, the flight's figure and the ratio."""
    head = ["observer", "predicted [rad/s]"] + [f"{k} alone" for k in NOISE_INPUTS]
    if flown:
        head += ["flown [rad/s]", "predicted / flown"]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for obs in [o for o in OBSERVERS if o in predicted]:
        p = predicted[obs]
        total = "unstable" if p["total"] is None else f"{p['total']:.3g}"
        cells = [obs, total] + [
            f"{p['inputs'][k]:.3g}" if k in p["inputs"] else "–" for k in NOISE_INPUTS]
        if flown:
            f = flown.get(obs)
            ratio = "–" if f is None or p["total"] is None else f"{p['total'] / f:.3f}"
            cells += ["–" if f is None else f"{f:.3g}", ratio]
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows)
