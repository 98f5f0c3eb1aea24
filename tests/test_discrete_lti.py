"""The discretisation of autopilot/discrete_lti.py is scipy.signal's, to the last bit.

The autopilot computes Van Loan's block exponentials itself instead of importing scipy.signal
(0.45 s of every start-up). The flights must not move by a bit: every observer's design, the
force observer's and random systems of the same sizes are discretised both ways and compared
with ``==``, not a tolerance.
"""
import numpy as np
import pytest
from scipy.signal import cont2discrete, tf2ss

from autopilot import discrete_lti
from autopilot.flight_controller import FlightController
from autopilot.observers import force_observer
from autopilot.observers.linear import HOLDS, LinearObserver
from autopilot.observers.registry import REGISTRY
from dobc_sitl_shared.config import load_controller

DT = 0.001


def _same(ours, theirs):
    assert len(ours) == len(theirs)
    for x, y in zip(ours, theirs):
        assert np.asarray(x).shape == np.asarray(y).shape
        assert np.array_equal(x, y), (x, y)


def _designs(vehicle):
    params = FlightController(vehicle, load_controller()).params
    for name, cls in REGISTRY.items():
        if issubclass(cls, LinearObserver):
            observer = cls(vehicle, params, DT)
            for axis, inertia in (("phi", vehicle.ix), ("theta", vehicle.iy), ("psi", vehicle.iz)):
                yield name, observer.design(params, axis, inertia), HOLDS
    yield "force", force_observer.design(4.0, 4.0, vehicle.m), force_observer.HOLDS


def test_every_design_discretises_as_scipy_does(vehicle):
    seen = 0
    for name, system, holds in _designs(vehicle):
        a, b, c, d = (np.atleast_2d(np.asarray(x, float)) for x in system)   # as discretise() does
        for hold in set(holds):
            _same(discrete_lti._hold(a, b, c, d, DT, hold),
                  cont2discrete((a, b, c, d), DT, method=hold)[:4])
            seen += 1
    assert seen >= 4 * 3 * 2 + 1


def test_random_systems_of_these_sizes_discretise_as_scipy_does():
    rng = np.random.default_rng(7)
    for _ in range(200):
        n, m, p = rng.integers(1, 4, size=3)
        a = rng.normal(0.0, 300.0, (n, n))
        b, c, d = rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m))
        for hold in ("zoh", "foh"):
            _same(discrete_lti._hold(a, b, c, d, DT, hold),
                  cont2discrete((a, b, c, d), DT, method=hold)[:4])


@pytest.mark.parametrize("nums, den", [
    ([[1.0, 2.0], [3.0, 0.0, 5.0]], [1.0, 3.0, 7.0]),
    ([[0.028 * 60.0, 0.028 * 900.0, 0.0], [-60.0, -900.0]], [0.028, 60.0, 900.0]),
    ([[0.0], [1.6e-5 * 40.0, 1.6e-5 * 700.0, 0.0], [-40.0, -700.0]], [1.6e-5, 40.0, 700.0]),
    ([[2.0, 1.0, 0.5, 0.25]], [3.0, 1.0, 4.0, 1.0]),
])
def test_the_realisation_is_scipys_tf2ss(nums, den):
    width = len(den)
    num = np.array([np.pad(np.asarray(n, float), (width - len(n), 0)) for n in nums])
    a, b, c, d = tf2ss(num, den)
    _same(discrete_lti.miso_from_tf(nums, den), (a.T, c.T, b.T, d.T))
