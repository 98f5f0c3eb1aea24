"""Allocation (eq. 6 with Table A1's limits) and the internal rotor model (eq. 7)."""
from __future__ import annotations

import math
import random

import pytest
from plant_wrench import wrench as mix

from autopilot.control.allocation import Allocator
from autopilot.control.rotor_model import RotorModel
from simulator.plant import Plant
from simulator.rotors import hover_speed


@pytest.fixture(scope="module")
def alloc(vehicle):
    return Allocator(vehicle)


def _full_scale(v):
    """Round-trip tolerance: 1e-12 of each channel's limit (torques are small differences of
    large rotor thrusts, so a purely relative tolerance would test the floating point instead)."""
    return [1e-12 * v.u1_max] + [1e-12 * v.tau_max] * 3


def _random_wrench(rng, v):
    return (rng.uniform(v.u1_min, 4 * v.k_f * v.omega_max ** 2),
            rng.uniform(v.tau_min, v.tau_max) * 0.3,
            rng.uniform(v.tau_min, v.tau_max) * 0.3,
            rng.uniform(v.tau_min, v.tau_max) * 0.1)


def test_inverse_mixer_round_trips_with_the_simulators_forward_mixer(vehicle, alloc):
    rng = random.Random(1)
    for _ in range(1000):
        u = _random_wrench(rng, vehicle)
        back = mix(vehicle, alloc.squared_speeds(*u))
        for a, b, tol in zip(u, back, _full_scale(vehicle)):
            assert abs(b - a) <= tol


def test_forward_mixer_round_trips_through_eq6(vehicle, alloc):
    rng = random.Random(2)
    for _ in range(1000):
        w2 = [rng.uniform(0.0, vehicle.omega_max ** 2) for _ in range(4)]
        back = alloc.squared_speeds(*mix(vehicle, w2))
        for a, b in zip(w2, back):
            assert b == pytest.approx(a, rel=1e-12, abs=1e-6)


def test_autopilot_forward_map_is_the_simulators(vehicle, alloc):
    rng = random.Random(3)
    for _ in range(100):
        w2 = [rng.uniform(0.0, vehicle.omega_max ** 2) for _ in range(4)]
        for a, b, tol in zip(alloc.wrench(w2), mix(vehicle, w2), _full_scale(vehicle)):
            assert abs(b - a) <= tol


def test_speeds_inside_the_limits_are_exact(vehicle, alloc):
    rng = random.Random(4)
    checked = 0
    for _ in range(1000):
        u = _random_wrench(rng, vehicle)
        w2 = alloc.squared_speeds(*u)
        if not all(vehicle.omega_min ** 2 <= w <= vehicle.omega_max ** 2 for w in w2):
            continue
        checked += 1
        back = mix(vehicle, [w * w for w in alloc.speeds(*u)])
        for a, b, tol in zip(u, back, _full_scale(vehicle)):
            assert abs(b - a) <= tol
    assert checked > 500


def test_equal_rotors_make_no_torque(vehicle, alloc):
    # Eq. (5) as printed would pitch here; the corrected map does not.
    h = hover_speed(vehicle)
    u_z, *torques = alloc.wrench([h * h] * 4)
    assert u_z == pytest.approx(vehicle.m * vehicle.g, rel=1e-12)
    assert torques == [0.0, 0.0, 0.0]


def test_thrust_and_torque_boxes_clip(vehicle, alloc):
    omega = alloc.speeds(10.0, 0.0, 0.0, 0.0)
    assert max(omega) <= vehicle.omega_max
    omega = alloc.speeds(0.0, 0.0, 0.0, 0.0)
    assert alloc.thrust_n == pytest.approx(vehicle.u1_min, rel=1e-12)
    omega = alloc.speeds(0.3, 5e-3, -5e-3, 0.0)
    _, u_phi, u_theta, _ = mix(vehicle, [w * w for w in omega])
    assert u_phi == pytest.approx(vehicle.tau_max, rel=1e-12)
    assert u_theta == pytest.approx(vehicle.tau_min, rel=1e-12)


def test_rotor_limit_shifts_collective_and_keeps_torques(vehicle, alloc):
    # Near full thrust, a roll torque pushes rotors 3 and 4 past Omega_max: the collective gives.
    u = (0.58, 8e-4, 0.0, 2e-4)
    assert max(alloc.squared_speeds(*u)) > vehicle.omega_max ** 2
    omega = alloc.speeds(*u)
    assert max(omega) == pytest.approx(vehicle.omega_max, rel=1e-12)
    u_z, *torques = mix(vehicle, [w * w for w in omega])
    assert u_z < u[0]
    assert torques == pytest.approx(u[1:], rel=1e-9)
    # Near zero thrust the lower limit gives the same way.
    u = (0.07, -9e-4, 9e-4, 9e-4)
    omega = alloc.speeds(*u)
    assert min(omega) == pytest.approx(vehicle.omega_min, abs=1e-9)
    assert mix(vehicle, [w * w for w in omega])[1:] == pytest.approx(u[1:], rel=1e-9)


def test_rotor_model_mean_torque_is_exact(vehicle, alloc):
    dt = 0.001
    model = RotorModel(vehicle, alloc, dt)
    start, cmd = [2000.0, 2100.0, 1900.0, 2050.0], [2600.0, 1500.0, 2200.0, 1800.0]
    model.reset(start)
    torque = model.advance(cmd)
    # Fine quadrature of eq. (7)'s exact solution over the step.
    n = 20000
    acc = [0.0, 0.0, 0.0]
    for i in range(n):
        tau = (i + 0.5) * dt / n
        w2 = [(c + (w - c) * math.exp(-tau / vehicle.t_rot)) ** 2 for w, c in zip(start, cmd)]
        acc = [a + b / n for a, b in zip(acc, mix(vehicle, w2)[1:])]
    assert torque == pytest.approx(acc, rel=1e-8)
    expected = [c + (w - c) * math.exp(-dt / vehicle.t_rot) for w, c in zip(start, cmd)]
    assert model.omega == pytest.approx(expected, rel=1e-14)


def test_rotor_model_tracks_the_plants_rotors(vehicle, alloc):
    dt = 0.001
    model = RotorModel(vehicle, alloc, dt)
    plant = Plant(vehicle, dt)
    plant.reset(pos_enu=(0.0, 0.0, 5.0))
    rng = random.Random(5)
    for _ in range(300):
        cmd = [rng.uniform(1500.0, 2500.0) for _ in range(4)]
        model.advance(cmd)
        plant.step(cmd)
    assert model.omega == pytest.approx(plant.omega, rel=1e-9)
