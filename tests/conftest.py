"""Hypothesis profiles for the property tests (``tests/test_properties.py``).

- ``suite`` (loaded here, so on every run, CI or not): derandomised, so every run and every
  machine tries the same examples and a failure is the code's, not the draw's; no example
  database, so what an earlier run found on this machine changes nothing; no deadline, because
  the machine is shared and an example's time says nothing about its correctness.
- ``search`` (``python -m pytest tests/test_properties.py --hypothesis-profile=search``):
  fresh random examples, 5000 per test, to look for new counter-examples outside the suite.
  Each one found becomes an explicit ``@example`` of its test (``docs/design.md``, "Property
  tests"). No database either: nothing is written into the working tree, and a failure is
  reproduced from the example it prints.

Also the two fixtures most test modules share: ``vehicle`` (Table A1's parameters,
``configs/vehicle/crazyflie2.yaml``) and ``config`` (the controllers' gains, ``configs/controllers``),
each loaded once per module.

Hypothesis's pytest plugin loads the profile named by ``--hypothesis-profile`` after this file
has registered it, so the option overrides the default loaded here.
"""
import pytest
from hypothesis import HealthCheck, settings

from dobc_sitl_shared.config import load_controller, load_vehicle

settings.register_profile("suite", max_examples=100, derandomize=True, database=None,
                          deadline=None, print_blob=True)
settings.register_profile("search", max_examples=5000, derandomize=False, database=None,
                          deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("suite")


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def config():
    return load_controller()
