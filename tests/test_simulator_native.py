"""The C twin of the simulator's per-step arithmetic (simulator/_native.c) against the Python
reference, to the bit: the plant's RK4 step and the measured state's HIL fields.

The simulator uses the C twin when it is built (``pip install`` compiles it); on a machine with no
C compiler it runs the Python reference. These tests fail if the twin is missing, unless
DOBC_PURE_PYTHON=1 says that is meant: a silent fallback would make the SITL slower unnoticed.
"""
import math
import os
import random

import pytest
from plant_inputs import hopping_inputs

from dobc_sitl_shared import frames
from simulator import native
from simulator.plant import Plant
from simulator.rotors import hover_speed
from simulator.sensors import state_fields

if native.module is None:
    if os.environ.get(native.PURE_PYTHON_ENV, "") not in ("", "0"):
        pytest.skip("DOBC_PURE_PYTHON is set: the C plant is not built here", allow_module_level=True)
    pytest.fail("simulator/_native.c is not built: `pip install -e .` with a C compiler at hand "
                "builds it (or set DOBC_PURE_PYTHON=1 to run the Python plant knowingly)",
                pytrace=False)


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
    ref, fast = Plant(vehicle, compiled=False), Plant(vehicle, compiled=True)
    h = hover_speed(vehicle)
    for plant in (ref, fast):
        plant.reset(pos_enu=(0.0, 0.0, 0.05), omega=(h,) * 4)
    contacts = 0
    for k, (cmd, dist) in enumerate(hopping_inputs(h, 3, 20_000)):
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
    monkeypatch.setenv(native.PURE_PYTHON_ENV, "1")
    assert not Plant(vehicle).compiled
    monkeypatch.setenv(native.PURE_PYTHON_ENV, "0")
    assert Plant(vehicle).compiled


def same_fields(a, b) -> bool:
    """Two field tuples alike: ints equal (and ints), floats with the same bits."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if type(x) is not type(y):
            return False
        if isinstance(x, float) and not same_bits((x,), (y,)):
            return False
        if x != y and not isinstance(x, float):
            return False
    return True


HOMES = [(47.397742, 8.545594, 488.0), (-33.8688, 151.2093, 3.0), (0.0, 0.0, 0.0),
         (64.1466, -21.9426, 40.0), (-54.8, -68.3, 10.0), (89.9, 179.9, -20.0)]


@pytest.mark.parametrize("home", HOMES)
def test_state_fields_are_the_reference_fields_to_the_bit(vehicle, home):
    """Random states about each home: every attitude (yaw across the +-pi seam), positions up to
    a few km, speeds past the 16-bit clamps and the ground-speed ceiling, on the ground and off,
    with noise and without."""
    rng = random.Random(hash(home) & 0xFFFF)
    fast = native.module.state_fields
    geo = native.ned_to_geodetic_terms(*home)
    m, g = vehicle.m, vehicle.g
    for i in range(2000):
        span = (1.0, 100.0, 3000.0)[i % 3]
        vspan = (1.0, 50.0, 500.0)[i % 3]
        s = [rng.uniform(-span, span), rng.uniform(-span, span),
             0.0 if i % 7 == 0 else rng.uniform(-1.0, span),
             *(rng.uniform(-vspan, vspan) for _ in range(3)),
             rng.uniform(-math.pi, math.pi), rng.uniform(-1.5, 1.5),
             rng.choice((math.pi, -math.pi, math.pi / 2, rng.uniform(-4.0, 4.0))),
             *(rng.uniform(-30, 30) for _ in range(3)), *(rng.uniform(0, 2500) for _ in range(4))]
        noise = (0.0,) * 6 if i % 2 else tuple(rng.gauss(0, 0.05) for _ in range(6))
        thrust = rng.choice((0.0, 0.1 * m * g, m * g, 2.0 * m * g))
        want = state_fields(i * 1000, s, noise, thrust, m, g, home)
        got = fast(i * 1000, s, noise, thrust, m, g, geo)
        assert same_fields(want, got), (home, s, noise, thrust)


def test_state_fields_refuse_what_the_reference_refuses(vehicle):
    """A NaN in the state is an error in both (round() of NaN), never a silent garbage frame."""
    home = HOMES[0]
    geo = native.ned_to_geodetic_terms(*home)
    s = [0.0] * 16
    s[0] = math.nan
    with pytest.raises(ValueError):
        state_fields(0, s, (0.0,) * 6, 0.0, vehicle.m, vehicle.g, home)
    with pytest.raises(ValueError):
        native.module.state_fields(0, s, (0.0,) * 6, 0.0, vehicle.m, vehicle.g, geo)
    with pytest.raises(ValueError, match="geo: expected 20"):
        native.module.state_fields(0, [0.0] * 16, (0.0,) * 6, 0.0, vehicle.m, vehicle.g, geo[:7])


@pytest.mark.parametrize("home", HOMES)
def test_the_geodetic_conversion_is_the_reference_to_the_bit(home):
    """ned_to_geodetic's floats themselves (state_fields quantises them, which would hide a last
    bit): offsets from centimetres to hundreds of kilometres, in every direction."""
    rng = random.Random(int(abs(home[0]) * 1000))
    geo = native.ned_to_geodetic_terms(*home)
    twin = native.module.ned_to_geodetic
    for i in range(20_000):
        span = 10.0 ** rng.uniform(-2, 5.5)
        ned = (rng.uniform(-span, span), rng.uniform(-span, span), rng.uniform(-span, span / 10))
        assert same_bits(frames.ned_to_geodetic(*ned, *home), twin(*ned, geo)), (home, ned)


def _outcome(fn, *args):
    """What a call gives: its result, or its exception's type and message."""
    try:
        return "ok", fn(*args)
    except Exception as exc:   # noqa: BLE001 - the comparison is the point
        return type(exc).__name__, str(exc)


def test_what_the_reference_refuses_the_twins_refuse_alike(vehicle):
    """Infinite angles (math.sin raises), infinite thrust, a zero weight, a speed past the
    ground-speed field's ceiling: the same result or the same exception from both."""
    home = HOMES[0]
    geo = native.ned_to_geodetic_terms(*home)
    base = [1.0, 2.0, 3.0, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03, 1500.0, 1500.0,
            1500.0, 1500.0]
    cases = []
    for i, value in ((6, math.inf), (7, -math.inf), (8, math.inf), (3, 1e17), (4, math.nan)):
        s = list(base)
        s[i] = value
        cases.append((s, 0.3, vehicle.m))
    cases += [(base, math.inf, vehicle.m), (base, 0.3, 0.0), (base, -math.inf, vehicle.m)]
    for s, thrust, mass in cases:
        want = _outcome(state_fields, 0, s, (0.0,) * 6, thrust, mass, vehicle.g, home)
        got = _outcome(native.module.state_fields, 0, s, (0.0,) * 6, thrust, mass, vehicle.g, geo)
        assert want[0] == got[0] and (want[0] != "ok" or same_fields(want[1], got[1])), \
            (s, thrust, mass, want, got)
    assert _outcome(state_fields, 0, cases[3][0], (0.0,) * 6, 0.3, vehicle.m, vehicle.g,
                    home)[1][14] == 65535
    ref, fast = Plant(vehicle, compiled=False), Plant(vehicle, compiled=True)
    for i, value in ((6, math.inf), (7, -math.inf), (8, math.inf), (11, 1e306)):
        for plant in (ref, fast):
            plant.state = list(base)
            plant.state[i] = value
        want = _outcome(ref.step, (1500.0,) * 4, (0.0,) * 4)
        got = _outcome(fast.step, (1500.0,) * 4, (0.0,) * 4)
        assert want[0] == got[0], (i, value, want, got)
        assert same_bits(ref.state, fast.state)   # a refused step leaves the state as it was
