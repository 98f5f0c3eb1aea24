"""The C twin of the plant's RK4 step (simulator/_rk4.c) against the Python reference, to the bit.

The simulator uses the C step when it is built (``pip install`` compiles it); on a machine with no
C compiler it runs the Python reference. These tests fail if the C step is missing, unless
DOBC_PURE_PYTHON=1 says that is meant: a silent fallback would make the SITL slower unnoticed.
"""
import math
import os
import random

import pytest

from autopilot.config import load_vehicle
from simulator import plant as plant_module
from simulator.plant import Plant
from simulator.rotors import hover_speed

if plant_module._rk4 is None:
    if os.environ.get(plant_module.PURE_PYTHON_ENV, "") not in ("", "0"):
        pytest.skip("DOBC_PURE_PYTHON is set: the C plant is not built here", allow_module_level=True)
    pytest.fail("simulator/_rk4.c is not built: `pip install -e .` with a C compiler at hand "
                "builds it (or set DOBC_PURE_PYTHON=1 to run the Python plant knowingly)",
                pytrace=False)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def same_bits(a, b) -> bool:
    """Equal floats with equal signs (0.0 and -0.0 differ), NaN equal to NaN."""
    return len(a) == len(b) and all(
        (x == y or (math.isnan(x) and math.isnan(y))) and math.copysign(1, x) == math.copysign(1, y)
        for x, y in zip(a, b))


def test_random_steps_give_the_reference_state_to_the_bit(vehicle):
    """Single steps from random states, far outside hover: large angles and rates, commands
    beyond both rotor limits, disturbances of every sign."""
    rng = random.Random(11)
    ref, fast = Plant(vehicle, compiled=False), Plant(vehicle, compiled=True)
    top = vehicle.omega_max
    for _ in range(3000):
        state = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-1, 30),
                 *(rng.uniform(-10, 10) for _ in range(3)),
                 rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi),
                 *(rng.uniform(-30, 30) for _ in range(3)),
                 *(rng.uniform(0, top) for _ in range(4))]
        cmd = tuple(rng.uniform(-0.2 * top, 1.2 * top) for _ in range(4))
        dist = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.05))
        for plant in (ref, fast):
            plant.state = list(state)
            plant.step(cmd, dist)
        assert same_bits(ref.state, fast.state), (state, cmd, dist)
        assert ref.touchdown_speed_m_s == fast.touchdown_speed_m_s


def test_a_long_flight_with_touchdowns_stays_identical(vehicle):
    """20 000 chained steps (errors would compound): hops off the ground and back, the ground
    contact branch included, with the simulator's prepare() before each step as in the SITL."""
    rng = random.Random(3)
    ref, fast = Plant(vehicle, compiled=False), Plant(vehicle, compiled=True)
    h = hover_speed(vehicle)
    for plant in (ref, fast):
        plant.reset(pos_enu=(0.0, 0.0, 0.05), omega=(h,) * 4)
    contacts = 0
    for k in range(20_000):
        cmd = tuple(h * rng.uniform(0.6, 1.3) for _ in range(4))
        dist = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.01))
        for plant in (ref, fast):
            plant.prepare(dist)
            plant.step(cmd, dist)
        assert same_bits(ref.state, fast.state), k
        contacts += fast.state[2] == 0.0
    assert contacts > 10
    assert ref.t == fast.t and ref.touchdown_speed_m_s == fast.touchdown_speed_m_s


def test_bad_input_is_refused_with_a_clear_error(vehicle):
    fast = Plant(vehicle, compiled=True)
    before = list(fast.state)
    with pytest.raises(ValueError, match="omega_cmd: expected 4"):
        fast.step((1.0, 2.0, 3.0))
    with pytest.raises(TypeError):
        fast.step(("a", 2.0, 3.0, 4.0))
    assert fast.state == before and fast.t == 0.0


def test_the_environment_switch_selects_the_reference(vehicle, monkeypatch):
    monkeypatch.setenv(plant_module.PURE_PYTHON_ENV, "1")
    assert not Plant(vehicle).compiled
    monkeypatch.setenv(plant_module.PURE_PYTHON_ENV, "0")
    assert Plant(vehicle).compiled
