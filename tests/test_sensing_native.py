"""The C twin of the imu rung's per-step sensor work (simulator/_native.c ``inertial_fields``)
against its Python reference (simulator/sensor_frames.py ``ImuRung._inertial`` with
simulator/imu.py ``InertialSensor.sample``), to the bit: the attitude, the specific force and
both inertial samples, the biases and low-pass states they leave, and so every datagram of a
rung's batch, over chained steps of a flight-like state sequence, the ground, saturation,
aerodynamics and a restart for the flight.

As in tests/test_simulator_native.py, a missing twin fails unless DOBC_PURE_PYTHON=1 says so.
"""
import math
import os
import random

import pytest

from dobc_sitl_shared.config import load_sensors, load_vehicle
from simulator import native
from simulator.plant import Plant
from simulator.rotors import hover_speed
from simulator.sensor_frames import ImuRung

if native.module is None:
    if os.environ.get(native.PURE_PYTHON_ENV, "") not in ("", "0"):
        pytest.skip("DOBC_PURE_PYTHON is set: the C twin is not built here", allow_module_level=True)
    pytest.fail("simulator/_native.c is not built: `pip install -e .` with a C compiler at hand "
                "builds it (or set DOBC_PURE_PYTHON=1 to run the Python sensors knowingly)",
                pytrace=False)

HOME_ALT = 488.0
AERO = {"rotor_drag": True, "rotor_flapping": True, "body_drag": True, "ground_effect": True}


def bits(values) -> tuple:
    """Each float as its exact bit pattern (so 0.0 and -0.0 differ, NaN equals NaN)."""
    return tuple(float(v).hex() for v in values)


def pair(vehicle, seed=0, aerodynamics=None):
    """A Python and a C rung on one plant's derivative, same seed."""
    plant = Plant(vehicle, compiled=False, aerodynamics=aerodynamics)
    sensors = load_sensors()
    ref = ImuRung(plant._f, vehicle.g, sensors, seed, plant.dt, HOME_ALT, 1, 51, compiled=False)
    fast = ImuRung(plant._f, vehicle.g, sensors, seed, plant.dt, HOME_ALT, 1, 51, compiled=True)
    return plant, ref, fast


def same_sensors(ref, fast):
    for name in ("accel", "gyro"):
        a, b = getattr(ref, name), getattr(fast, name)
        assert bits(a.bias) == bits(b.bias)
        assert bits(sum(a._states, [])) == bits(sum(b._states, []))


def test_random_states_give_the_reference_batch_to_the_bit(vehicle):
    """3000 chained steps from random states far outside hover (large angles and rates, the
    ground, rotor speeds up to the maximum, disturbances of every sign), with accelerations
    beyond the accelerometer's 16 g and rates beyond the gyro's 2000 deg/s now and then: the
    same 13 floats, the same bias and low-pass states, the same datagrams (every HIL_SENSOR,
    ODOMETRY and the mag and baro samples in them), step after step."""
    plant, ref, fast = pair(vehicle, seed=5)
    rng = random.Random(7)
    top = vehicle.omega_max
    state = [0.0] * 16
    for k in range(3000):
        if k % 3 == 0:
            state = [rng.uniform(-5, 5), rng.uniform(-5, 5), rng.choice((0.0, -0.01, 3.0)),
                     *(rng.uniform(-3, 3) for _ in range(3)),
                     rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-7, 7),
                     *(rng.uniform(-60, 60) for _ in range(3)),
                     *(rng.uniform(0, top) for _ in range(4))]
        else:       # a small change, as from step to step
            state = [v + rng.gauss(0, 1e-3) for v in state]
        inputs = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.3))
        sent = [rung.frames(k, k * 1000, state, inputs, b"truth") for rung in (ref, fast)]
        assert sent[0] == sent[1], k
        same_sensors(ref, fast)
    assert fast._twin is not None and ref._twin is None


def test_the_inertial_fields_are_the_reference_s_floats_with_aerodynamics(vehicle):
    """The aerodynamic derivative's specific force (the drag the accelerometer feels) in a
    hover-like climb with wind: the 13 floats of ``_inertial`` to the bit, 2000 steps."""
    plant, ref, fast = pair(vehicle, seed=2, aerodynamics=AERO)
    hover = hover_speed(vehicle)
    rng = random.Random(3)
    for k in range(2000):
        state = [0.1 * k * 1e-3, 0.0, 1.0 + 1e-3 * k, 0.5, -0.2, 0.3,
                 0.05 * math.sin(k * 0.01), -0.03, 0.2, 0.4, -0.1, 0.05,
                 hover * 1.01, hover * 0.99, hover, hover * 1.02]
        inputs = (1e-4, -1e-4, 0.0, 0.01, rng.uniform(-3, 3), rng.uniform(-3, 3), 0.2)
        if k == 0:                  # primes both low-passes, in Python
            assert bits(ref._inertial(state, inputs)) == bits(fast._inertial(state, inputs))
            continue
        a = ref._inertial(state, inputs)
        accel_in, gyro_in = fast.accel.twin_inputs(), fast.gyro.twin_inputs()
        b = fast._twin(state, inputs, *fast._twin_terms[:2], *accel_in, fast._twin_terms[2],
                       *gyro_in, fast._twin_terms[3])
        assert bits(a) == bits(b), k
        same_sensors(ref, fast)


def test_a_restart_for_the_flight_primes_in_python_then_the_twin_goes_on(vehicle):
    """restart_for_flight empties the low-passes: the next sample primes them in Python (both
    rungs alike), the ones after run in C, and every batch stays the reference's."""
    plant, ref, fast = pair(vehicle, seed=9)
    hover = hover_speed(vehicle)
    state = [0.0, 0.0, 0.0] + [0.0] * 9 + [0.0] * 4
    for k in range(400):
        if k == 150:
            for rung in (ref, fast):
                rung.restart_for_flight(k)
            assert fast.accel.twin_inputs() is None
        if k > 200:
            state = state[:2] + [0.002 * (k - 200)] + state[3:12] + [hover] * 4
        out = [rung.frames(k, k * 1000, state, (0.0, 0.0, 0.0, 0.0), b"") for rung in (ref, fast)]
        assert out[0] == out[1], k
    same_sensors(ref, fast)


def test_the_twin_refuses_bad_arguments_with_python_errors(vehicle):
    plant, ref, fast = pair(vehicle)
    state = [0.0] * 16
    fast.frames(0, 0, state, (0.0,) * 4, b"")
    accel_in, gyro_in = fast.accel.twin_inputs(), fast.gyro.twin_inputs()
    constants, terms, accel_terms, gyro_terms = fast._twin_terms
    call = fast._twin
    with pytest.raises(TypeError, match="inertial_fields"):
        call(state)
    with pytest.raises(ValueError, match="state: expected 16 numbers"):
        call(state[:5], (0.0,) * 4, constants, terms, *accel_in, accel_terms, *gyro_in, gyro_terms)
    bad = list(state)
    bad[7] = math.inf
    with pytest.raises(ValueError, match="math domain error"):
        call(bad, (0.0,) * 4, constants, terms, *accel_in, accel_terms, *gyro_in, gyro_terms)
    bad = list(state)
    bad[9] = math.nan
    with pytest.raises(ValueError, match="NaN"):
        call(bad, (0.0,) * 4, constants, terms, *accel_in, accel_terms, *gyro_in, gyro_terms)
    with pytest.raises(ValueError, match="NaN"):
        ref._inertial(bad, (0.0,) * 4)    # the reference says the same


def test_the_twin_is_chosen_only_for_the_plant_s_own_derivative(vehicle):
    """By default the rung takes the twin for the plant's Derivative (a bound __call__, as the
    plant keeps it); any other derivative (a subclass that changes the forces, a function)
    runs in Python, and asking for the twin with one is an error that says why."""
    plant = Plant(vehicle, compiled=False)
    sensors = load_sensors()
    assert ImuRung(plant._f, vehicle.g, sensors, 0, plant.dt, HOME_ALT, 1, 51)._twin is not None

    class Other(type(plant._f.__self__)):
        pass

    other = Other(vehicle).__call__
    assert ImuRung(other, vehicle.g, sensors, 0, plant.dt, HOME_ALT, 1, 51)._twin is None
    with pytest.raises(ValueError, match="only the plant's Derivative"):
        ImuRung(other, vehicle.g, sensors, 0, plant.dt, HOME_ALT, 1, 51, compiled=True)


def test_the_references_cover_what_the_python_runs(vehicle):
    """Whatever ``_inertial`` and the sensors' sampling run in Python is under a digest of the
    twin's TRANSCRIBES block (so an edit of any of it refuses the twin), apart from the
    low-pass's priming on a sensor's first sample, which runs in Python on both paths."""
    from test_twin_digest import covered, executed

    plant, ref, _ = pair(vehicle)
    state = [0.0, 0.0, 1.0, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6] + [2000.0] * 4
    ref._inertial(state, (0.0,) * 4)        # primes the low-passes (Python on both paths)
    ran = executed(lambda: (ref._inertial(state, (0.0,) * 4),
                            ref._inertial([0.0] * 16, (0.0,) * 4),
                            ref.accel.twin_inputs(), ref.accel.twin_terms()))
    assert ("simulator/dynamics.py", "Derivative.__call__") in ran
    assert ("simulator/imu.py", "InertialSensor.sample") in ran
    helpers = {("simulator/sensor_noise.py", "Normals.next")}   # the draws: Python on both
    assert not ran - covered("simulator/_native.c") - helpers


# -- the plain step in one call (simulator/_native.c imu_batch, ImuRung._plain_batch) ----------

def count_calls(obj, name, taken="taken", handed="handed back"):
    """Wrap the twin ``obj.<name>`` to count its calls: ``taken`` where it did the work, ``handed``
    where it handed back None for the Python to do it. The counts, a dict filled as it runs."""
    calls = {taken: 0, handed: 0}
    twin = getattr(obj, name)

    def count(*args):
        done = twin(*args)
        calls[taken if done is not None else handed] += 1
        return done

    setattr(obj, name, count)
    return calls


def counted(rung):
    """The rung's plain-step batch counted (:func:`count_calls`)."""
    return count_calls(rung, "_batch")


def test_the_plain_step_in_one_call_is_the_reference_s_to_the_bit(vehicle):
    """``imu_batch`` against ``_plain_batch`` on 2500 chained random states (saturating samples
    among them) across a block of the noise streams (1000 rows) and the sequence number's wrap:
    the same datagram, the same sensors' states and draws after it; and inside ``frames`` the C
    took 9 steps in 10 (the others sample the slower sensors) and no datagram moved."""
    plant, ref, fast = pair(vehicle, seed=4)
    rng = random.Random(5)
    top = vehicle.omega_max
    state = [0.0, 0.0, 1.0] + [0.0] * 9 + [0.5 * top] * 4
    for rung in (ref, fast):
        rung.frames(0, 0, state, (0.0,) * 4, b"")          # primes the low-passes, samples all
        rung._hil_sensor.seq = 200
    for k in range(1, 2500):
        if k % 7 == 0:
            state = [rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0.1, 3.0),
                     *(rng.uniform(-3, 3) for _ in range(3)),
                     rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(-7, 7),
                     *(rng.uniform(-60, 60) for _ in range(3)),
                     *(rng.uniform(0, top) for _ in range(4))]
        else:
            state = [v + rng.gauss(0, 1e-3) for v in state]
        inputs = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.3))
        frame = b"truth" if k % 20 == 0 else b""
        a = ref._plain_batch(k * 1000, state, inputs, frame)
        b = fast._batch(k * 1000, state, inputs, frame)
        assert a == b, k
        same_sensors(ref, fast)
        assert ref.accel._normals._i == fast.accel._normals._i
        assert ref._hil_sensor.seq == fast._hil_sensor.seq
    assert fast.accel._normals._i == 6 * (2500 - 2000)    # two blocks were drawn on the way
    plant, ref, fast = pair(vehicle, seed=6)
    calls = counted(fast)
    state = [0.0, 0.0, 1.0] + [0.0] * 9 + [0.5 * top] * 4
    for k in range(1000):
        state = [v + rng.gauss(0, 1e-3) for v in state]
        out = [rung.frames(k, k * 1000, state, (0.0,) * 4, b"") for rung in (ref, fast)]
        fast.after_send()
        assert out[0] == out[1], k
    same_sensors(ref, fast)
    assert calls == {"taken": 900, "handed back": 0}


def test_the_plain_step_in_one_call_hands_back_what_the_python_runs(vehicle):
    """Before the sensors' first sample after a restart (their low-pass primed in Python), and
    for a time or state frame not of the bridge's types, ``imu_batch`` hands back None having
    drawn and changed nothing; a NaN rate and an infinite angle raise the reference's errors."""
    plant, ref, fast = pair(vehicle, seed=2)
    state = [0.0, 0.0, 1.0] + [0.0] * 9 + [2000.0] * 4
    twin = fast._batch
    calls = counted(fast)
    for rung in (ref, fast):
        rung.restart_for_flight(0)
        assert rung.frames(1, 1000, state, (0.0,) * 4, b"") is not None    # primes: Python
    assert calls == {"taken": 0, "handed back": 1}
    before = (fast.accel._normals._i, fast.gyro._normals._i, fast._hil_sensor.seq,
              bits(fast.accel.bias))
    for args in ((-1, state, (0.0,) * 4, b""), (1.0, state, (0.0,) * 4, b""),
                 (2000, tuple(state), (0.0,) * 4, b""), (2000, state, [0.0] * 4, b""),
                 (2000, state, (0.0,) * 4, bytearray()), (2000, state[:15], (0.0,) * 4, b"")):
        assert twin(*args) is None
    assert (fast.accel._normals._i, fast.gyro._normals._i, fast._hil_sensor.seq,
            bits(fast.accel.bias)) == before
    bad = list(state)
    bad[9] = math.nan
    for rung in (ref, fast):
        with pytest.raises(ValueError, match="NaN"):
            rung._batch(2000, bad, (0.0,) * 4, b"")
    bad = list(state)
    bad[6] = math.inf
    for rung in (ref, fast):
        with pytest.raises(ValueError, match="math domain error"):
            rung._batch(2000, bad, (0.0,) * 4, b"")
    with pytest.raises(TypeError, match="imu_batch"):
        twin.func(1)


def test_the_batch_s_checksum_table_sums_as_the_codec_s_crc():
    """imu_batch's table-driven X.25 checksum against the codec's (fastcrc) on 2000 random
    strings of 0 to 299 bytes, and the frames' own checks in the tests above."""
    from dobc_sitl_shared.hil_codec import _crc

    rng = random.Random(8)
    for n in range(2000):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(300)))
        assert native.module.crc_x25(data, 0xFFFF) == _crc(data), n


def test_the_plain_step_twin_s_references_cover_what_the_python_runs(vehicle):
    from test_twin_digest import covered, executed

    plant, ref, _ = pair(vehicle)
    state = [0.0, 0.0, 1.0, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6] + [2000.0] * 4
    ref.frames(0, 0, state, (0.0,) * 4, b"")             # primes the low-passes (Python on both)
    ran = executed(lambda: ref._plain_batch(1000, state, (0.0,) * 4, b""))
    assert ("simulator/imu.py", "InertialSensor.sample") in ran
    assert ("dobc_sitl_shared/hil_codec.py", "FastFrame.encode") in ran
    assert not ran - covered("simulator/_native.c")


# -- the autopilot's side: the imu rung's estimate snapshot (autopilot/_native.c) ---------------

HOMES = [(47.397742, 8.545594, 488.0), (-33.86, 151.21, 3.0), (0.0, 0.0, 0.0),
         (64.1, -21.9, 50.0), (-77.85, 166.67, 10.0)]


def test_the_estimate_snapshot_is_the_reference_s_to_the_bit():
    """hil.estimate_snapshot and its C twin on 20 000 random estimates about five homes, from
    hover to kilometres away and every attitude: the same 17 items, ints and floats alike."""
    from autopilot.core_types import MeasuredState
    from autopilot.services.hil import HilLink, estimate_snapshot

    link = HilLink(2618.0, compiled=True)
    assert link._native_snapshot is not None
    rng = random.Random(13)
    for i in range(20_000):
        home = HOMES[i % len(HOMES)]
        span = rng.choice((0.01, 10.0, 3000.0))
        state = MeasuredState(rng.uniform(0, 100),
                              tuple(rng.uniform(-span, span) for _ in range(3)),
                              tuple(rng.uniform(-10, 10) for _ in range(3)),
                              (rng.uniform(-3.2, 3.2), rng.uniform(-1.6, 1.6),
                               rng.uniform(-7, 7)),
                              tuple(rng.uniform(-30, 30) for _ in range(3)))
        t_us = rng.randrange(10 ** 9)
        a, b = estimate_snapshot(t_us, state, home), link.snapshot(t_us, state, home)
        assert [type(v) for v in a] == [type(v) for v in b]
        assert a[0] == b[0] and a[8:11] == b[8:11], (state, home)
        floats = [j for j in range(17) if j not in (0, 8, 9, 10)]
        assert bits([a[j] for j in floats]) == bits([b[j] for j in floats]), (state, home)


def test_the_estimate_snapshot_refuses_what_the_reference_refuses():
    from autopilot.core_types import MeasuredState
    from autopilot.services.hil import HilLink, estimate_snapshot

    link = HilLink(2618.0, compiled=True)
    home = HOMES[0]
    level = ((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for bad in ((math.nan, 0.0, 1.0), (0.0, math.inf, 1.0)):   # int(round(lat * 1e7)) refuses
        state = MeasuredState(0.0, bad, *level[1:])
        for fn in (estimate_snapshot, link.snapshot):
            with pytest.raises((ValueError, OverflowError)):
                fn(0, state, home)
    spin = MeasuredState(0.0, *level[:2], (math.inf, 0.0, 0.0), level[3])   # math.cos(inf)
    for fn in (estimate_snapshot, link.snapshot):
        with pytest.raises(ValueError):
            fn(0, spin, home)


def test_the_snapshot_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    from autopilot.core_types import MeasuredState
    from autopilot.services.hil import estimate_snapshot

    state = MeasuredState(1.0, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.1, 0.2, 0.3), (0.4, 0.5, 0.6))
    ran = executed(lambda: estimate_snapshot(1000, state, HOMES[0]))
    assert ("dobc_sitl_shared/frames.py", "ned_to_geodetic") in ran
    helpers = {("dobc_sitl_shared/frames.py", "_tangent_origin")}   # cached; in the terms
    assert not ran - covered("autopilot/_native.c") - helpers


# -- the autopilot's side: the EKF's output (autopilot/_native.c ekf_output) --------------------

def _ekf_pair():
    from autopilot.estimation import config as est_config
    from autopilot.estimation.ekf import Ekf

    config, g = est_config.load(), load_vehicle().g
    ref, fast = Ekf(config, g, compiled=False), Ekf(config, g, compiled=True)
    assert fast._output == fast._output_c and ref._output != ref._output_c
    assert fast.imu == fast._imu_c and ref.imu != ref._imu_c
    return ref, fast


def _same_front_end(a, b):
    """Everything the IMU step changes: clocks, the calibration's sums, the low-passes, the rate
    and specific force, the filter's sums and mean."""
    cal_a, cal_b = a._calibration, b._calibration
    assert bits([a._t_now, a._t_imu, *a._rates, *a._accel, *a._sums, *a._p, *a._v, *a._q]) == bits(
        [b._t_now, b._t_imu, *b._rates, *b._accel, *b._sums, *b._p, *b._v, *b._q])
    assert (a._n, cal_a._n, a._started) == (b._n, cal_b._n, b._started)
    assert bits(cal_a._sums) == bits(cal_b._sums) and cal_a._t_last == cal_b._t_last
    for lp in ("_gyro_lp", "_accel_lp"):
        assert bits(getattr(a, lp)._s or ()) == bits(getattr(b, lp)._s or ())


def _ekf_state_of(est, rng):
    """A random filter state: any attitude (unit or a little off), near and far positions,
    0 to 12 gyro samples since the last prediction, some at gimbal lock."""
    q = [rng.gauss(0.0, 1.0) for _ in range(4)]
    n = math.sqrt(sum(c * c for c in q))
    q = [c / n * rng.choice((1.0, 1.0, 1.0 + 1e-9)) for c in q]
    if rng.random() < 0.05:
        q = [math.sqrt(0.5), 0.0, rng.choice((1.0, -1.0)) * math.sqrt(0.5), 0.0]   # pitch +-90
    span = rng.choice((0.01, 10.0, 3000.0))
    est._q = tuple(q)
    est._p = tuple(rng.uniform(-span, span) for _ in range(3))
    est._v_world = tuple(rng.uniform(-10, 10) for _ in range(3))
    est._rates = tuple(rng.uniform(-30, 30) for _ in range(3))
    est._n = rng.randrange(13)
    est._sums = tuple(rng.uniform(-30, 30) * est._n for _ in range(6))
    est._t_pred = rng.uniform(0.0, 100.0)
    return est._t_pred + rng.uniform(0.0, 0.012)


def _same_state(a, b):
    assert type(a) is type(b)
    assert bits([a.t, *a.pos_m, *a.vel_m_s, *a.euler_rad, *a.rates_rad_s]) == bits(
        [b.t, *b.pos_m, *b.vel_m_s, *b.euler_rad, *b.rates_rad_s])


def test_the_ekf_output_is_the_reference_s_to_the_bit_on_random_states():
    """Ekf._output and its C twin on 20 000 random filter states: every float of the
    MeasuredState the step flies on, to the bit."""
    ref, fast = _ekf_pair()
    rng = random.Random(22)
    for _ in range(20_000):
        t_s = _ekf_state_of(ref, random.Random(seed := rng.getrandbits(32)))
        _ekf_state_of(fast, random.Random(seed))
        _same_state(ref._output(t_s), fast._output(t_s))


def test_the_ekf_output_is_the_reference_s_to_the_bit_in_flight():
    """The two filters fed the same 20 s of the spiral (IMU every 1 ms, mocap position and
    attitude at 100 Hz, 12 ms late): every step's state equal to the bit, so the filters
    never part, and after every fourth motion-capture sample the whole filter
    (:func:`_same_filter`): the twin's ekf_mocap takes every sample after the start."""
    import sys

    sys.path.insert(0, os.path.dirname(__file__))
    from estimation_flight import DT, sensors, spiral_truth

    truth = spiral_truth(22.0)
    stream = sensors(truth, seed=3)
    ref, fast = _ekf_pair()
    arrivals, measured = stream.mocap_t_arrival, stream.mocap_t_measured
    j = 0
    # The motion capture's sample in one call (ekf_mocap).
    mocap_calls = count_calls(fast, "_native_mocap", "twin", "python")
    for k in range(len(truth.t)):
        t = k * DT
        while j < len(arrivals) and arrivals[j] <= t + 1e-9:
            for est in (ref, fast):
                est.position(measured[j], stream.mocap_pos_ned[j], stream.mocap_q_ned_frd[j])
            if ref._started and j % 4 == 0:
                _same_filter(ref, fast)
            j += 1
        used = [est.imu(t, stream.gyro_frd[k], stream.accel_frd[k]) for est in (ref, fast)]
        assert used[0] == used[1]
        _same_front_end(ref, fast)
        _same_state(ref.state(t), fast.state(t))
        for est in (ref, fast):
            est.finish_step()
    assert ref._started and j > 2000 and ref._calibration.residual_rad_s is not None
    assert mocap_calls["twin"] > 2000 and ref.monitors["attitude"].count > 2000
    # The measurement updates' covariance too (the twin's ekf_gain and ekf_update_covariance).
    assert fast._native_gain is not None
    assert ref.covariance.tobytes() == fast.covariance.tobytes()


def test_the_ekf_output_refuses_what_the_reference_refuses():
    """A zero quaternion with samples to turn it by divides by zero in both."""
    ref, fast = _ekf_pair()
    for est in (ref, fast):
        _ekf_state_of(est, random.Random(5))
        est._q, est._n = (0.0, 0.0, 0.0, 0.0), 3
        with pytest.raises(ZeroDivisionError):
            est._output(est._t_pred + 0.001)


def test_the_ekf_output_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    ref, _ = _ekf_pair()
    t_s = _ekf_state_of(ref, random.Random(1))
    ref._n = 2
    ran = executed(lambda: ref._output(t_s))
    assert ("autopilot/estimation/rotations.py", "rotate_small") in ran
    assert not ran - covered("autopilot/_native.c")


def test_the_ekf_imu_step_is_the_reference_s_to_the_bit_on_random_samples():
    """The front end's C step on 30 000 random samples after a calibration at rest: rates and
    forces up to and past the full scales, NaN and infinite fields, times that stand still or
    go back, and restarts for a flight, each sample's use, refusals and all state equal."""
    ref, fast = _ekf_pair()
    rng = random.Random(7)
    lim_g, lim_a = ref._gyro_range, ref._accel_range
    for k in range(1500):   # at rest: the calibration freezes, the filter starts
        for est in (ref, fast):
            est.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
            est.position(k * 0.001, (0.0, 0.0, -1.0))
    assert ref._started and fast._started
    t = 1.5
    for _ in range(30_000):
        t += rng.choice((0.001, 0.001, 0.001, 0.0, -0.002, 0.0013))
        gyro = [rng.uniform(-1.1, 1.1) * lim_g * rng.choice((0.01, 1.0)) for _ in range(3)]
        accel = [rng.uniform(-1.1, 1.1) * lim_a * rng.choice((0.05, 1.0)) for _ in range(3)]
        if rng.random() < 0.01:
            (gyro if rng.random() < 0.5 else accel)[rng.randrange(3)] = rng.choice(
                (math.nan, math.inf, -math.inf))
        t_s = math.nan if rng.random() < 0.002 else t
        if rng.random() < 0.001:
            for est in (ref, fast):
                est.restart_flight()
        used = [est.imu(t_s, tuple(gyro), tuple(accel)) for est in (ref, fast)]
        assert used[0] == used[1]
        _same_front_end(ref, fast)
        assert ref.rejected == fast.rejected
        _same_state(ref.state(t), fast.state(t))
    assert sum(ref.rejected.values()) > 1000


def test_the_ekf_imu_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    ref, _ = _ekf_pair()
    for k in range(1500):
        ref.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
    ref._t_pred = 1.4995 - ref.period_s     # the next sample is due a prediction
    ran = executed(lambda: ref.imu(1.5, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81)))
    assert ("autopilot/estimation/lpf2p.py", "LowPass2p.apply") in ran
    helpers = {("autopilot/estimation/ekf.py", "Ekf._predict"),       # Python on both paths
               ("autopilot/estimation/rotations.py", "rotation_matrix"),
               ("autopilot/estimation/rotations.py", "rotate_by"),
               ("autopilot/estimation/rotations.py", "quat_exp"),
               ("autopilot/estimation/rotations.py", "quat_mul"),
               ("autopilot/estimation/ekf.py", "Ekf._refresh"),
               ("autopilot/estimation/ekf.py", "Ekf.finish_step"),
               ("autopilot/estimation/history.py", "History.push")}
    assert not ran - covered("autopilot/_native.c") - helpers


def test_an_attribute_the_twin_reads_that_is_none_is_the_python_s_case_not_an_error():
    """The C front end hands a sample whose state holds None (here the accelerometer bias, which
    the code never sets to None: a subclass or a future change might) to the Python step, which
    then fails as the reference fails; before, the twin returned NULL without an exception and
    Python raised SystemError."""
    ref, fast = _ekf_pair()
    for k in range(1500):
        for est in (ref, fast):
            est.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
    assert ref._started and fast._started
    errors = []
    for est in (ref, fast):
        est.accel_bias_m_s2 = None
        with pytest.raises(TypeError) as info:
            est.imu(1.5, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
        errors.append(str(info.value))
    assert errors[0] == errors[1]


# -- the EKF's measurement update (autopilot/_native.c ekf_gain, ekf_update_covariance) ----------

def _random_update(rng):
    """A covariance (random, or diagonal with its signed zeros), a block, an innovation."""
    import numpy as np

    m = np.array([[rng.gauss(0.0, 1.0) for _ in range(12)] for _ in range(12)])
    m *= 10.0 ** rng.randint(-7, 2)
    P = np.diag([rng.random() for _ in range(12)]) if rng.random() < 0.2 else m @ m.T
    y = tuple(rng.choice((0.0, -0.0, 1.0, rng.gauss(0.0, 1.0))) * rng.choice((1e-3, 1.0))
              for _ in range(3))
    return P, rng.choice((0, 3, 6, 9)), y, 10.0 ** rng.randint(-6, 0)


def test_the_ekf_update_is_the_reference_s_to_the_bit_on_random_covariances():
    """ekf_gain and ekf_update_covariance against ekf._gain and ekf._covariance_update (numpy's
    products) on 3000 random covariances: the gain, the correction, the NIS and the updated
    covariance, every float to the bit (signed zeros included); and the twin's update is the
    one a compiled filter uses here."""
    import numpy as np

    from autopilot import native as ap_native
    from autopilot.estimation.ekf import _covariance_update, _gain, update_twin_matches

    assert update_twin_matches()
    _, fast = _ekf_pair()
    assert fast._native_gain is not None and fast._native_covariance is not None
    rng = random.Random(23)
    for _ in range(3000):
        P, i0, y, r = _random_update(rng)
        gain, dx, nis = _gain(P, i0, y, r)
        twin_gain = np.empty((12, 3))
        twin_dx, twin_nis = ap_native.module.ekf_gain(P, i0, y, r, twin_gain)
        assert gain.tobytes() == twin_gain.tobytes()
        assert bits(dx + [nis]) == bits(twin_dx + [twin_nis])
        rows, (ex, ey, ez) = P[i0:i0 + 3, :], dx[6:9]
        twin_cov = np.empty((12, 12))
        ap_native.module.ekf_update_covariance(P, twin_gain, rows, ex, ey, ez, twin_cov)
        assert _covariance_update(P, gain, rows, ex, ey, ez).tobytes() == twin_cov.tobytes()


def test_the_ekf_update_refuses_what_the_reference_refuses():
    """A singular innovation covariance divides by zero in both; arrays of the wrong shape or
    type are refused with a TypeError, not read out of bounds."""
    import numpy as np

    from autopilot import native as ap_native
    from autopilot.estimation.ekf import _gain

    P = np.zeros((12, 12))
    with pytest.raises(ZeroDivisionError):
        _gain(P, 0, (1.0, 0.0, 0.0), 0.0)
    with pytest.raises(ZeroDivisionError):
        ap_native.module.ekf_gain(P, 0, (1.0, 0.0, 0.0), 0.0, np.empty((12, 3)))
    for bad in (np.zeros((11, 12)), np.zeros((12, 12), dtype=np.float32),
                np.zeros((12, 24))[:, ::2]):     # not contiguous: numpy's ValueError
        with pytest.raises((TypeError, ValueError)):
            ap_native.module.ekf_gain(bad, 0, (1.0, 0.0, 0.0), 1e-4, np.empty((12, 3)))
    with pytest.raises(TypeError):
        ap_native.module.ekf_update_covariance(np.eye(12), np.empty((12, 2)), np.eye(12)[:3],
                                               0.0, 0.0, 0.0, np.empty((12, 12)))
    with pytest.raises(ValueError):
        ap_native.module.ekf_gain(np.eye(12), 10, (1.0, 0.0, 0.0), 1e-4, np.empty((12, 3)))


def test_the_ekf_update_twin_s_references_cover_what_the_python_runs():
    import numpy as np
    from test_twin_digest import covered, executed

    from autopilot.estimation.ekf import _covariance_update, _gain, _propagated
    from autopilot.estimation.rotations import rotation_matrix

    P, i0, y, r = _random_update(random.Random(2))

    def update():
        gain, dx, _ = _gain(P, i0, y, r)
        cov = _covariance_update(P, gain, P[i0:i0 + 3, :], *dx[6:9])
        _propagated(cov, 0.01, 10, rotation_matrix((1.0, 0.0, 0.0, 0.0)), (1.0, 0.0, 0.0),
                    (0.1, 0.2, 0.3), (0.0, 0.0, -9.81), (0.0,) * 9, np.zeros(12), 1e-6)

    # A comprehension runs as a code object of its own, but it is in its function's syntax tree
    # and so in the function's digest.
    ran = {(path, name) for path, name in executed(update) if "<" not in name}
    assert ("autopilot/estimation/ekf.py", "_inverse") in ran
    assert not ran - covered("autopilot/_native.c")


def test_the_ekf_prediction_is_the_reference_s_to_the_bit_on_random_states():
    """ekf_propagate against ekf._propagated (numpy's A P A') on 2000 random covariances and
    predictions (any attitude, 1 to 12 samples, rates up to 30 rad/s, the first-order branch of
    quat_exp at rest): every float of the new covariance to the bit."""
    import numpy as np

    from autopilot import native as ap_native
    from autopilot.estimation.ekf import _propagated
    from autopilot.estimation.rotations import rotation_matrix

    _, fast = _ekf_pair()
    assert fast._native_propagate is not None
    rng = random.Random(24)
    for _ in range(2000):
        P, _, _, _ = _random_update(rng)
        q = [rng.gauss(0.0, 1.0) for _ in range(4)]
        n = math.sqrt(sum(c * c for c in q))
        rate = rng.choice((0.0, 1e-8, 1.0, 30.0))
        args = (0.001 * rng.randint(1, 12), rng.randint(1, 12),
                rotation_matrix(tuple(c / n for c in q)),
                tuple(rng.uniform(-10, 10) for _ in range(3)),
                tuple(rng.uniform(-rate, rate) for _ in range(3)),
                tuple(rng.uniform(-9.81, 9.81) for _ in range(3)),
                tuple(rng.uniform(-1e-5, 1e-5) for _ in range(9)))
        q_sample = np.array([rng.random() * 1e-6 for _ in range(9)] + [0.0] * 3)
        twin = np.empty((12, 12))
        ap_native.module.ekf_propagate(P, *args, q_sample, 1e-6, twin)
        assert _propagated(P, *args, q_sample, 1e-6).tobytes() == twin.tobytes()


# -- the imu rung's step input in one call (autopilot/_native.c ekf_sensor) ----------------------

def _sensor_fields(rng, t_us, lim_g, lim_a, baro_every=0):
    """HIL_SENSOR's wire tuple (as FastFrame.decode unpacks it: float32 values) at t_us."""
    import struct

    gyro = [rng.uniform(-1.1, 1.1) * lim_g * rng.choice((0.01, 0.01, 1.0)) for _ in range(3)]
    accel = [rng.uniform(-1.1, 1.1) * lim_a * rng.choice((0.05, 0.05, 1.0)) for _ in range(3)]
    if rng.random() < 0.01:
        (gyro if rng.random() < 0.5 else accel)[rng.randrange(3)] = rng.choice(
            (math.nan, math.inf, -math.inf))
    flags = rng.choice((0, 7 | 56, 7 | 56 | 448, 512 | 2048 | 4096 | 63, 512 | 4096, 2048))
    if baro_every and t_us % baro_every == 0:
        flags |= 512 | 2048 | 4096
    alt = rng.choice((rng.uniform(-5.0, 30.0), math.nan, 1e6))
    f32 = struct.unpack("<6f", struct.pack("<6f", *accel, *gyro))
    return (t_us, *f32, 0.2, 0.0, 0.4, 1000.0, 0.0, alt, 20.0, flags, 0)


def test_the_sensor_step_in_one_call_is_the_reference_s_to_the_bit_on_random_frames():
    """hil.sensor_step's C twin (``sensor_twin``) against its Python on 15 000 random HIL_SENSOR
    tuples after a calibration at rest: rates and forces up to and past the full scales, NaN and
    infinite fields, barometer samples (the Python's) with good and bad altitudes, times that
    stand still or go back, predictions due, restarts for a flight, an epoch that moves: the
    same estimate, front end, refusals and filter state."""
    from autopilot.core_types import MeasuredState
    from autopilot.services.hil import sensor_step

    ref, fast = _ekf_pair()
    assert ref.sensor_twin is None and fast.sensor_twin is not None
    for k in range(1500):   # at rest: the calibration freezes, the filter starts
        for est in (ref, fast):
            est.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
            est.position(k * 0.001, (0.0, 0.0, -1.0))
    rng = random.Random(11)
    lim_g, lim_a = ref._gyro_range, ref._accel_range
    t_us, epoch, twin_steps = 1_500_000, 0, 0
    for _ in range(15_000):
        t_us += rng.choice((1000, 1000, 1000, 1000, 0, -2000, 1300))
        fields = _sensor_fields(rng, t_us, lim_g, lim_a)
        if rng.random() < 0.001:
            epoch = t_us - rng.randrange(5000)
            for est in (ref, fast):
                est.restart_flight()
        stamp = t_us * 1e-6
        state = fast.sensor_twin(fields, epoch, stamp)
        twin_steps += state is not None
        if state is None:
            state = sensor_step(fast, fields, epoch, stamp)
        _same_state(sensor_step(ref, fields, epoch, stamp), state)
        assert type(state) is MeasuredState
        _same_front_end(ref, fast)
        assert ref.rejected == fast.rejected
        fast.finish_step()
        ref.finish_step()
        assert bits([*ref._v, *ref._b]) == bits([*fast._v, *fast._b])
    assert sum(ref.rejected.values()) > 500 and twin_steps > 5000
    assert ref.covariance.tobytes() == fast.covariance.tobytes()


def test_the_sensor_step_in_one_call_is_the_reference_s_to_the_bit_in_flight():
    """12 s of the spiral as HIL_SENSOR tuples (the barometer every 20 ms) into a Python and a
    compiled filter, with mocap position and attitude at 100 Hz: every step's estimate equal to
    the bit, the twin taking the steps without a barometer sample."""
    import struct
    import sys

    from autopilot.services.hil import sensor_step

    sys.path.insert(0, os.path.dirname(__file__))
    from estimation_flight import DT, sensors, spiral_truth

    truth = spiral_truth(12.0)
    stream = sensors(truth, seed=4)
    ref, fast = _ekf_pair()
    arrivals, measured = stream.mocap_t_arrival, stream.mocap_t_measured
    j = twin_steps = 0
    for k in range(len(truth.t)):
        t_us = k * round(DT * 1e6)
        while j < len(arrivals) and arrivals[j] <= k * DT + 1e-9:
            for est in (ref, fast):
                est.position(measured[j], stream.mocap_pos_ned[j], stream.mocap_q_ned_frd[j])
            j += 1
        f32 = struct.unpack("<6f", struct.pack("<6f", *stream.accel_frd[k], *stream.gyro_frd[k]))
        flags = 63 | (512 | 2048 | 4096 if k % 20 == 0 else 0)
        fields = (t_us, *f32, 0.2, 0.0, 0.4, 1000.0, 0.0, 0.01 * (k % 7), 20.0, flags, 0)
        stamp = t_us * 1e-6
        state = fast.sensor_twin(fields, 0, stamp)
        twin_steps += state is not None
        if state is None:
            state = sensor_step(fast, fields, 0, stamp)
        _same_state(sensor_step(ref, fields, 0, stamp), state)
        _same_front_end(ref, fast)
        for est in (ref, fast):
            est.finish_step()
    assert ref._started and j > 1000 and twin_steps > 11_000     # of 14 000
    assert ref.covariance.tobytes() == fast.covariance.tobytes()


def test_the_sensor_step_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    from autopilot.services.hil import sensor_step

    ref, _ = _ekf_pair()
    for k in range(1500):
        ref.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
    fields = (1_500_000, 0.0, 0.0, -9.81, 0.01, -0.02, 0.005, 0.2, 0.0, 0.4, 1000.0, 0.0, 1.0,
              20.0, 63, 0)
    ran = executed(lambda: sensor_step(ref, fields, 0, 1.5))
    assert ("autopilot/services/hil.py", "sensor_step") in ran
    assert not ran - covered("autopilot/_native.c")


# -- the motion capture's whole update in one call (autopilot/_native.c ekf_position) ------------

def _same_array(x, y) -> bool:
    """Two float arrays the same to the bit, as :func:`bits` has it (a NaN equals a NaN: the
    gain twin's fused chains and numpy's BLAS need not give a NaN the same sign)."""
    return x.shape == y.shape and (x.tobytes() == y.tobytes()
                                   or bits(x.ravel().tolist()) == bits(y.ravel().tolist()))


def _same_filter(a, b):
    """Everything a measurement update reads or changes: the means, the reset's attitude and
    rotation, the covariance and the work left pending (in order, with its arguments), the
    history (entries, corrections, extrapolation), every divergence check's window, the
    refusals and the divergence flag."""
    assert bits([*a._p, *a._v, *a._b, *a._q, *a._R, *a._v_world]) == bits(
        [*b._p, *b._v, *b._b, *b._q, *b._R, *b._v_world])
    assert _same_array(a._P, b._P)
    assert len(a._pending) == len(b._pending)
    for (work_a, args_a), (work_b, args_b) in zip(a._pending, b._pending):
        assert work_a.__func__ is work_b.__func__ and len(args_a) == len(args_b)
        for x, y in zip(args_a, args_b):
            if hasattr(x, "tobytes"):
                assert _same_array(x, y)
            else:
                assert bits(x if isinstance(x, tuple) else [x]) == bits(
                    y if isinstance(y, tuple) else [y])
    ha, hb = a._history, b._history
    assert bits([*ha._dp, *ha._dq, *ha._velocity, *(ha._rate or ())]) == bits(
        [*hb._dp, *hb._dq, *hb._velocity, *(hb._rate or ())])
    assert [bits([t, *p, *q]) for t, p, q in ha._entries] == [
        bits([t, *p, *q]) for t, p, q in hb._entries]
    assert a.monitors.keys() == b.monitors.keys()
    for name, mon in a.monitors.items():
        other = b.monitors[name]
        assert bits(mon._values) == bits(other._values) and mon.count == other.count
        assert (mon.last is None) == (other.last is None)
        assert mon.last is None or bits([mon.last]) == bits([other.last])
    assert a.rejected == b.rejected and a.diverged == b.diverged


def _started_pair():
    ref, fast = _ekf_pair()
    assert ref._position != ref._position_c and fast._position == fast._position_c
    assert ref.position != ref._mocap_c and fast.position == fast._mocap_c
    for k in range(1500):   # at rest: the calibration freezes, the filter starts
        for est in (ref, fast):
            est.imu(k * 0.001, (0.01, -0.02, 0.005), (0.0, 0.0, -9.81))
            est.position(k * 0.001, (0.0, 0.0, -1.0))
    assert ref._started and fast._started
    return ref, fast


def test_the_mocap_update_in_one_call_is_the_reference_s_to_the_bit_on_random_samples():
    """ImuEstimator.position with Ekf._position in one C call (ekf_mocap) against the Python
    on 4000 random motion-capture samples of a
    tumbling filter: times inside the history, between its entries and past the newest (the
    extrapolation and the turn), older than it (refused); attitudes or none; consistent
    innovations and outliers that trip the divergence check (its reason, the flag); NaN and
    infinite positions and attitudes, attitudes not unit (refused: handed back); work pending from
    predictions and updates, or not; restarts. After every sample the whole filter the same."""
    from dobc_sitl_shared import frames

    ref, fast = _started_pair()
    calls = count_calls(fast, "_native_mocap", "twin", "python")
    rng = random.Random(41)
    t = 1.5
    for _ in range(10_000):
        t += 0.001
        gyro = tuple(rng.gauss(0.0, 1.0) for _ in range(3))
        accel = tuple(rng.gauss(0.0, 2.0) + (-9.81 if i == 2 else 0.0) for i in range(3))
        for est in (ref, fast):
            est.imu(t, gyro, accel)
        if rng.random() < 0.4:
            lag = rng.choice((0.0, 0.0005, 0.004, 0.012, 0.03, 0.0995, 0.15))
            t_meas = t - lag + rng.choice((0.0, 0.0, 0.0007, -0.0003))
            p = ref._p
            scale = rng.choice((0.0, 1e-3, 1e-2, 1e-2, 0.1, 3.0))
            pos = tuple(c + rng.gauss(0.0, scale) for c in frames.enu_to_ned(*p))
            if rng.random() < 0.01:
                pos = tuple(rng.choice((c, math.nan, math.inf)) for c in pos)
            quat = None
            if rng.random() < 0.7:
                q = ref._q
                turn = rng.choice((0.0, 1e-3, 1e-2, 0.3))
                q = rotations_turned(q, [rng.gauss(0.0, turn) for _ in range(3)])
                quat = frames.quat_enu_flu_to_ned_frd(*q)
                if rng.random() < 0.01:
                    quat = (math.nan, *quat[1:])
                elif rng.random() < 0.3:
                    quat = tuple(-c for c in quat)
                elif rng.random() < 0.02:
                    quat = tuple(1.01 * c for c in quat)
            used = [est.position(t_meas, pos, quat) for est in (ref, fast)]
            assert used[0] == used[1]
            _same_filter(ref, fast)
        if rng.random() < 0.5:
            for est in (ref, fast):
                est.finish_step()
        if rng.random() < 0.0005:
            for est in (ref, fast):
                est.reset()
    assert calls["twin"] > 3000 and calls["python"] > 200    # handed back: the refusals
    assert ref.diverged is not None and sum(ref.rejected.values()) > 100
    ref.finish_step()
    fast.finish_step()
    _same_filter(ref, fast)


def rotations_turned(q, r):
    from autopilot.estimation.rotations import rotate_by

    return rotate_by(q, *r)


@pytest.mark.parametrize("case", ["pos_inf", "pos_nan", "quat_nan", "quat_zero", "cov_nan",
                                  "singular", "outlier", "time_nan", "older", "newer",
                                  "zero_history_turn", "no_monitor"])
def test_the_mocap_update_twin_fails_and_hands_back_as_the_reference(case):
    """Ekf._position called directly with what the front refuses, or on a filter gone bad:
    the same exception (type and words) or result, and the same filter after it, whatever
    was half done when the Python raised (the position's covariance work pending included)."""
    import numpy as np

    ref, fast = _started_pair()
    for est in (ref, fast):
        est.imu(1.5, (0.3, -0.2, 0.1), (0.5, 0.0, -9.81))
        est.finish_step()
    t_meas, pos, quat = 1.495, (0.01, -0.02, 1.03), (1.0, 0.0, 0.0, 0.0)
    if case == "pos_inf":
        pos = (math.inf, 0.0, 1.0)
    elif case == "pos_nan":
        pos = (0.0, math.nan, 1.0)
    elif case == "quat_nan":
        quat = (math.nan, 0.0, 0.0, 0.0)
    elif case == "quat_zero":
        quat = (0.0, 0.0, 0.0, 0.0)
    elif case == "time_nan":
        t_meas = math.nan
    elif case == "older":
        t_meas = 1.2
    elif case == "newer":
        t_meas = 1.53
    for est in (ref, fast):
        if case == "cov_nan":
            est._P = est._P.copy()
            est._P[3, 4] = est._P[4, 3] = math.nan
        elif case == "singular":
            est._P = est._P.copy()
            est._P[0:3, 0:3] = -est._r_pos * np.eye(3)
        elif case == "outlier":
            pos = (30.0, -40.0, 2.0)
        elif case == "zero_history_turn":   # the history's lookup divides by zero
            est._history._dq = (0.0, 0.0, 0.0, 0.0)
        elif case == "no_monitor":      # a KeyError after the position's reset: its work pending
            del est.monitors["position"]
    outcomes = []
    for est in (ref, fast):
        try:
            outcomes.append(("returned", est._position(t_meas, pos, quat)))
        except Exception as error:   # noqa: BLE001 -- whichever the reference raises
            outcomes.append((type(error), str(error)))
    assert outcomes[0] == outcomes[1]
    _same_filter(ref, fast)
    if case == "outlier":
        assert ref.diverged and "position innovations inconsistent" in ref.diverged
    if case == "no_monitor":
        assert outcomes[0][0] is KeyError and len(ref._pending) == 1


def test_the_mocap_update_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    ref, _ = _started_pair()
    ref.imu(1.5, (0.3, -0.2, 0.1), (0.5, 0.0, -9.81))
    ran = executed(lambda: (ref._position(1.4995, (0.01, -0.02, 1.03), (1.0, 0.0, 0.0, 0.0)),
                            ref._position(1.5005, (0.01, -0.02, 1.03), None)))
    assert ("autopilot/estimation/history.py", "History.at") in ran
    assert ("autopilot/estimation/consistency.py", "NisMonitor.add") in ran
    ran = {(path, name) for path, name in ran if "<" not in name}     # in their functions' digests
    helpers = {("autopilot/estimation/ekf.py", "Ekf._propagate")}   # finish_step's: its own twin
    assert not ran - covered("autopilot/_native.c") - helpers


def test_the_mocap_sample_twin_s_references_cover_what_the_python_runs():
    from test_twin_digest import covered, executed

    from dobc_sitl_shared import frames

    ref, _ = _started_pair()
    ref.imu(1.5, (0.3, -0.2, 0.1), (0.5, 0.0, -9.81))
    quat = frames.quat_enu_flu_to_ned_frd(*ref._q)
    ran = executed(lambda: (ref.position(1.4995, (0.01, -0.02, -1.03), quat),
                            ref.position(1.4995, (0.01, -0.02, -1.03), None)))
    assert ("autopilot/estimation/base.py", "ImuEstimator.position") in ran
    assert ("dobc_sitl_shared/frames.py", "quat_ned_frd_to_enu_flu") in ran
    assert not ref.diverged
    ran = {(path, name) for path, name in ran if "<" not in name}
    helpers = {("autopilot/estimation/ekf.py", "Ekf._propagate")}
    assert not ran - covered("autopilot/_native.c") - helpers
