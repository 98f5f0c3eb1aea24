"""Measurement noise of Table 1: variance, hold time, reproducibility."""
import numpy as np

from simulator.noise import MeasurementNoise


def _samples(seed, n_holds, hold=0.1, dt=0.001):
    noise = MeasurementNoise(seed, 0.001, 0.004, hold)
    steps = int(round(n_holds * hold / dt))
    return np.array([noise.sample(k * dt) for k in range(steps)])


def test_variance_matches_config():
    data = _samples(seed=7, n_holds=4000)[::100]     # one value per hold
    n = len(data)
    var = data.var(axis=0)
    # The sample variance of n normals has relative std sqrt(2/n) (2.2 % here); allow 5 sigma.
    bound = 5 * np.sqrt(2 / n)
    assert np.all(np.abs(var[:3] / 0.001 - 1) < bound)
    assert np.all(np.abs(var[3:] / 0.004 - 1) < bound)
    assert np.all(np.abs(data.mean(axis=0)) < 5 * np.sqrt(np.array([0.001] * 3 + [0.004] * 3) / n))


def test_sample_held_for_hold_time():
    data = _samples(seed=3, n_holds=20)
    changes = np.flatnonzero(np.any(np.diff(data, axis=0) != 0, axis=1)) + 1
    assert list(changes) == list(range(100, 2000, 100))


def test_same_seed_same_noise_other_seed_differs():
    a, b, c = _samples(1, 50), _samples(1, 50), _samples(2, 50)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_disabled_gives_zeros():
    noise = MeasurementNoise(0, 0.001, 0.001, enabled=False)
    assert noise.sample(3.3) == (0.0,) * 6
