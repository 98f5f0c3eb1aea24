"""Random streams and white-noise discretisation for the imu rung's sensor models.

Streams. Each sensor draws from its own numpy generator (PCG64), seeded from the run's seed and a
fixed key of that sensor (:data:`STREAM_KEYS`) through ``SeedSequence([seed, key])``. The paper
rung's noise (``simulator/noise.py``, ``PCG64(seed)``) is another stream that the imu rung never
touches, so switching rungs changes no other draw, and one sensor's draws do not depend on
another's rate or configuration.

Discretisation. Datasheets give a noise density N (unit/sqrt(Hz)) one-sided: the RMS noise in a
bandwidth B is N sqrt(B) (the MPU-9250's 0.01 deg/s/sqrt(Hz) and 0.1 deg/s RMS at 92 Hz agree so).
White noise sampled at f_s with standard deviation sigma has the one-sided power spectral
density 2 sigma^2 / f_s from 0 to f_s / 2, so the density N needs sigma = N sqrt(f_s / 2)
(:func:`white_std`). The other common rule, sigma = N sqrt(f_s) (Gazebo's IMU plugin, Kalibr),
reads N as a two-sided density and gives sqrt(2) more noise than the datasheet's RMS figure.
A bias random walk of B (unit/s/sqrt(Hz)) grows by a standard deviation of B sqrt(T) in T
seconds; a Wiener process's increment over one step dt is exactly normal with standard deviation
B sqrt(dt) (:func:`walk_std`).

Schedule. A sensor slower than the step samples on the steps that are multiples of its period
(:func:`steps_per_sample`), counted from the simulation's start, so every run of a seed samples
the same instants.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["STREAM_KEYS", "stream", "white_std", "walk_std", "steps_per_sample", "Normals"]

STREAM_KEYS = {"gyro": 2201, "accel": 2202, "barometer": 2203, "magnetometer": 2204,
               "mocap": 2205, "flow": 2206, "tof": 2207}
"""Each sensor's key in ``SeedSequence([seed, key])`` (22: the issue that brought them)."""


FLIGHT_KEY = 2200
"""The third element of a flight's streams, ``SeedSequence([seed, key, FLIGHT_KEY])``: the
sensors restart their noise at arming (``ImuRung.restart_for_flight``)."""


def stream(seed: int, sensor: str, flight: bool = False) -> np.random.Generator:
    """The generator of ``sensor`` (a key of :data:`STREAM_KEYS`) for the run's ``seed``, from
    power-up or (``flight``) from arming.

    >>> a, b = stream(3, "gyro").standard_normal(2), stream(3, "gyro").standard_normal(2)
    >>> bool((a == b).all()), bool((a != stream(3, "accel").standard_normal(2)).all())
    (True, True)
    """
    key = [seed, STREAM_KEYS[sensor]] + ([FLIGHT_KEY] if flight else [])
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(key)))


def white_std(density: float, rate_hz: float) -> float:
    """Standard deviation of the samples, at ``rate_hz``, of white noise whose one-sided power
    spectral density is ``density ** 2``.

    >>> white_std(0.01, 1000.0) == 0.01 * math.sqrt(500.0)
    True
    """
    return density * math.sqrt(0.5 * rate_hz)


def walk_std(random_walk: float, dt: float) -> float:
    """Standard deviation of a random walk's increment over ``dt`` seconds."""
    return random_walk * math.sqrt(dt)


def steps_per_sample(rate_hz: float, dt: float, what: str) -> int:
    """The whole number of steps of ``dt`` in one period of ``rate_hz``, or ValueError."""
    steps = 1.0 / (rate_hz * dt)
    if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
        raise ValueError(f"{what} at {rate_hz:g} Hz is not a whole number of {dt * 1000:g} ms "
                         f"steps")
    return round(steps)


class Normals:
    """Standard normal draws, ``width`` a row, handed out one row at a time.

    Drawn from ``rng`` in blocks of ``block`` rows: one numpy call per block rather than one
    per step, with the same numbers in the same order whatever is asked in between. The block is
    kept as one flat list of floats (row after row), not a list of rows: a thousand lists living
    for a thousand steps set off the garbage collector's collections, floats do not.
    """

    def __init__(self, rng: np.random.Generator, width: int, block: int = 1000):
        self._rng, self._shape = rng, (block, width)
        self._width = width
        self._flat: list = []
        self._i = 0                  # the next row's first float in _flat

    def next(self) -> list[float]:
        """The next row of ``width`` standard normal floats."""
        i = self._i
        if i == len(self._flat):
            self._flat = self._rng.standard_normal(self._shape).ravel().tolist()
            i = 0
        j = i + self._width
        self._i = j
        return self._flat[i:j]
