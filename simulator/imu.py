"""The Crazyflie 2.0's inertial sensors (MPU-9250 gyroscope and accelerometer), one sample a step.

Each axis, at every 1 ms step, in the order the part works:

1. the true quantity (body rates in rad/s, or the specific force in m/s^2, body FRD),
2. plus the bias (a turn-on bias drawn once per seed, uniformly within the datasheet's
   tolerance, plus a random walk) and white noise of the configured one-sided density
   (``simulator/sensor_noise.py`` says how it is discretised),
3. through the on-chip digital low-pass (:class:`LowPass2`),
4. saturated at the full scale and quantised to the 16-bit ADC's step.

The noise enters before the low-pass, as the MEMS noise does, so the output's density is the
configured one below the corner and falls off above it. Parameters: ``configs/vehicle/
crazyflie2.yaml`` (``sensors.gyro``, ``sensors.accel``) through
``dobc_sitl_shared.config.load_sensors``.
"""
from __future__ import annotations

import math

from dobc_sitl_shared.config import InertialSensorParams

from .sensor_noise import Normals, walk_std, white_std

__all__ = ["LowPass2", "InertialSensor"]


class LowPass2:
    """Two-pole Butterworth low-pass, discretised with the bilinear transform prewarped at its
    corner, so the discrete filter is -3 dB exactly at ``cutoff_hz`` at the sample rate (at 98 Hz
    of a 1 kHz rate a matched-pole or forward-Euler filter would miss its corner by a few percent).

    The datasheet gives the on-chip filter's bandwidth, not its order; two poles is our choice.

    Parameters
    ----------
    cutoff_hz, rate_hz : float
        Corner (-3 dB) and sample rate, Hz; the corner must be below half the rate.

    Examples
    --------
    >>> round(LowPass2(98.0, 1000.0).gain(98.0) ** 2, 12)
    0.5
    """

    def __init__(self, cutoff_hz: float, rate_hz: float):
        if not 0.0 < cutoff_hz < 0.5 * rate_hz:
            raise ValueError(f"low-pass corner {cutoff_hz} Hz must be between 0 and half the "
                             f"{rate_hz} Hz sample rate")
        k = math.tan(math.pi * cutoff_hz / rate_hz)
        norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
        self.b0 = k * k * norm
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (k * k - 1.0) * norm
        self.a2 = (1.0 - math.sqrt(2.0) * k + k * k) * norm
        self.rate_hz = rate_hz

    def gain(self, f_hz: float) -> float:
        """|H(e^{j 2 pi f / f_s})| of the discrete filter."""
        z1 = complex(math.cos(2.0 * math.pi * f_hz / self.rate_hz),
                     -math.sin(2.0 * math.pi * f_hz / self.rate_hz))   # z^-1
        z2 = z1 * z1
        return abs((self.b0 + self.b1 * z1 + self.b2 * z2) / (1.0 + self.a1 * z1 + self.a2 * z2))

    def steady_state(self, u: float) -> list[float]:
        """The transposed direct form II's two states holding a constant input ``u`` (DC gain 1)."""
        z2 = (self.b2 - self.a2) * u
        return [(self.b1 - self.a1) * u + z2, z2]


class InertialSensor:
    """A three-axis gyroscope or accelerometer: ``sample(x, y, z)`` once per step.

    Parameters
    ----------
    params : InertialSensorParams
        SI units (rad/s or m/s^2).
    rng : numpy.random.Generator
        This sensor's own stream (``sensor_noise.stream``): the turn-on bias is its first three
        draws, then each step takes six (three of white noise, three of random walk).
    dt : float
        The sample period, s (the plant's step).

    Attributes
    ----------
    turn_on_bias : tuple of 3 floats
        The bias drawn at start-up, FRD, SI.
    bias : list of 3 floats
        The bias now (turn-on bias plus the random walk so far).
    lsb : float
        The quantisation step.
    """

    def __init__(self, params: InertialSensorParams, rng, dt: float):
        self.turn_on_bias = tuple(float(rng.uniform(-b, b)) if b > 0.0 else 0.0
                                  for b in params.turn_on_bias)
        self.bias = list(self.turn_on_bias)
        self._normals = Normals(rng, 6)
        self._white = white_std(params.noise_density, 1.0 / dt)
        self._walk = walk_std(params.bias_random_walk, dt)
        self.lowpass = LowPass2(params.lowpass_hz, 1.0 / dt)
        self.lsb = 2.0 * params.full_scale / 2 ** params.adc_bits
        self._code_min = -(2 ** (params.adc_bits - 1))
        self._code_max = 2 ** (params.adc_bits - 1) - 1
        self._states = None          # the low-pass's, per axis; set on the first sample

    def twin_terms(self) -> tuple:
        """The floats :meth:`sample` computes with, in the order of the C twin's ``Inertial``
        (``simulator/_native.c`` ``inertial_fields``): the white noise's and the random walk's
        standard deviations, the low-pass's b0, b1, b2, a1, a2, the quantisation step and the
        lowest and highest ADC codes."""
        f = self.lowpass
        return (self._white, self._walk, f.b0, f.b1, f.b2, f.a1, f.a2, self.lsb,
                float(self._code_min), float(self._code_max))

    def twin_inputs(self):
        """What the C twin's step needs of this sensor besides the true input, or None before
        the first sample after a (re)start (which primes the low-pass in Python): the bias list
        and the low-pass's three ``[z1, z2]`` lists, both updated in place as :meth:`sample`
        updates them, and this step's row of six standard normals (drawn now, as :meth:`sample`
        draws it)."""
        if self._states is None:
            return None
        return self.bias, self._states, self._normals.next()

    def restart(self, rng) -> None:
        """Noise from ``rng`` from now on, the bias back at its turn-on value, the low-pass
        restarted on its next (noiseless) input."""
        self.bias = list(self.turn_on_bias)
        self._normals = Normals(rng, 6)
        self._states = None

    def sample(self, x: float, y: float, z: float) -> tuple[float, float, float]:
        """The reading of the true ``(x, y, z)`` (FRD, SI) at this step."""
        w = self._normals.next()
        b, white = self.bias, self._white
        inputs = (x + b[0] + white * w[0], y + b[1] + white * w[1], z + b[2] + white * w[2])
        if self._states is None:     # powered up at rest on its first input: no start transient
            self._states = [self.lowpass.steady_state(u - white * n)
                            for u, n in zip(inputs, w)]
        f, lsb, lo, hi = self.lowpass, self.lsb, self._code_min, self._code_max
        out = []
        for u, state in zip(inputs, self._states):
            y_k = f.b0 * u + state[0]
            state[0] = f.b1 * u - f.a1 * y_k + state[1]
            state[1] = f.b2 * u - f.a2 * y_k
            code = round(y_k / lsb)
            out.append((lo if code < lo else hi if code > hi else code) * lsb)
        walk = self._walk
        b[0] += walk * w[3]
        b[1] += walk * w[4]
        b[2] += walk * w[5]
        return out[0], out[1], out[2]
