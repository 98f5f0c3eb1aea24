"""Measurement noise of Table 1: Gaussian noise on position and velocity, held for 0.1 s.

The paper gives variances (sigma_p = sigma_v = 0.001, read as m^2 and m^2/s^2), so the standard
deviation is their square root (0.032 m, 0.032 m/s). Each axis gets an independent sample at every
multiple of the hold time; between them the sample is held. Samples come from a numpy PCG64
generator seeded by the run's seed, drawn in time order, so a run is reproducible from its seed.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["MeasurementNoise"]


class MeasurementNoise:
    """Held Gaussian noise on (x, y, z, vx, vy, vz).

    Parameters
    ----------
    seed : int
        Seed of the generator.
    var_pos_m2, var_vel_m2_s2 : float
        Variances of position (m^2) and velocity ((m/s)^2) noise.
    hold_s : float
        Noise step: each sample is held this long (Table 1: 0.1 s).
    enabled : bool
        False gives zeros (and draws nothing).
    """

    def __init__(self, seed: int, var_pos_m2: float, var_vel_m2_s2: float, hold_s: float = 0.1,
                 enabled: bool = True):
        self.enabled = enabled and (var_pos_m2 > 0.0 or var_vel_m2_s2 > 0.0)
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._std = np.array([math.sqrt(var_pos_m2)] * 3 + [math.sqrt(var_vel_m2_s2)] * 3)
        self.hold_s = hold_s
        self._index = -1
        self._sample = (0.0,) * 6

    def sample(self, t: float) -> tuple[float, ...]:
        """Noise (dx, dy, dz m, dvx, dvy, dvz m/s) at time ``t`` (s); ``t`` must not go back."""
        if not self.enabled:
            return self._sample
        # A small epsilon keeps t = k * hold_s in sample k despite float rounding of t.
        index = int(math.floor(t / self.hold_s + 1e-9))
        while self._index < index:
            self._sample = tuple((self._rng.standard_normal(6) * self._std).tolist())
            self._index += 1
        return self._sample
