"""The plant of eqs (1) to (7): hover, rotor lag, free rigid-body motion, mixer geometry."""
import math

import pytest
from plant_inputs import hopping_inputs
from plant_wrench import wrench as mix

from simulator.plant import Plant
from simulator.rotors import hover_speed


def test_hover_holds_still_for_10_s(vehicle):
    plant = Plant(vehicle)
    h = hover_speed(vehicle)
    plant.reset(pos_enu=(1.0, -2.0, 3.0), omega=(h,) * 4)
    for _ in range(10_000):
        plant.step((h, h, h, h))
    assert abs(plant.t - 10.0) < 1e-9
    for got, want in zip((plant.x, plant.y, plant.z), (1.0, -2.0, 3.0)):
        assert abs(got - want) < 1e-9
    assert max(abs(a) for a in (plant.phi, plant.theta, plant.psi)) < 1e-12


def test_rotor_reaches_63_percent_after_t_rot(vehicle):
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 100.0))
    target = 2000.0
    level = (1.0 - math.exp(-1.0)) * target
    before = plant.omega[0]
    while plant.omega[0] < level:
        before = plant.omega[0]
        plant.step((target,) * 4)
    # Crossing time by linear interpolation inside the last step.
    crossing = plant.t - plant.dt * (plant.omega[0] - level) / (plant.omega[0] - before)
    assert abs(crossing - vehicle.t_rot) < 1e-3
    assert abs(crossing - vehicle.t_rot) < 1e-5   # RK4 at 1 ms is in fact far better than that


def test_rotor_command_clamped_to_motor_range(vehicle):
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 100.0))
    for _ in range(2000):
        plant.step((1e5, -5.0, 1e5, -5.0))
    assert plant.omega[0] == pytest.approx(vehicle.omega_max, rel=1e-6)
    assert abs(plant.omega[1] - vehicle.omega_min) < 1e-6


def test_free_rigid_body_conserves_rotational_energy(vehicle):
    assert vehicle.j == 0.0
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1e4), rates=(0.8, -0.5, 1.2))

    def energy():
        return 0.5 * (vehicle.ix * plant.p ** 2 + vehicle.iy * plant.q ** 2 + vehicle.iz * plant.r ** 2)

    e0 = energy()
    for _ in range(10_000):
        plant.step((0.0,) * 4)
    assert abs(energy() - e0) / e0 < 1e-9
    assert abs(plant.p - 0.8) > 1e-6 or abs(plant.q + 0.5) > 1e-6   # it really precessed


def test_mixer_geometry_equal_thrust_gives_no_torque(vehicle):
    uz, uphi, utheta, upsi = mix(vehicle, (4e6,) * 4)
    assert uz == pytest.approx(4 * vehicle.k_f * 4e6)
    assert max(abs(uphi), abs(utheta), abs(upsi)) < 1e-18
    # Rotors 3 and 4 (left side, +y in FLU) faster: positive roll torque tau_x = y f.
    _, uphi, _, _ = mix(vehicle, (4e6, 4e6, 5e6, 5e6))
    assert uphi > 0
    # Rotors 2 and 3 (rear, -x) faster: positive pitch torque tau_y = -x f (nose down in FLU).
    _, _, utheta, _ = mix(vehicle, (4e6, 5e6, 5e6, 4e6))
    assert utheta > 0


def test_ground_stops_descent(vehicle):
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 0.5))
    for _ in range(2000):
        plant.step((0.0,) * 4)
    assert plant.z == 0.0 and plant.vz == 0.0
    assert plant.touchdown_speed_m_s == pytest.approx(math.sqrt(2 * vehicle.g * 0.5), rel=0.02)


def test_prepared_first_stage_gives_the_same_state_to_the_bit(vehicle):
    """prepare(dist) before the command is known (as the simulator does while the autopilot
    computes) changes nothing: random commands and disturbances, touchdowns included."""
    a, b = Plant(vehicle, compiled=False), Plant(vehicle, compiled=False)
    h = hover_speed(vehicle)
    for plant in (a, b):
        plant.reset(pos_enu=(0.0, 0.0, 0.05), omega=(h,) * 4)
    contacts = 0
    for cmd, dist in hopping_inputs(h, 5, 4000):
        b.prepare(dist)
        a.step(cmd, dist)
        b.step(cmd, dist)
        assert a.state == b.state and all(
            math.copysign(1, x) == math.copysign(1, y) for x, y in zip(a.state, b.state))
        contacts += a.state[2] == 0.0
    assert contacts > 10                     # the ground contact branch ran too
    # A preparation for another disturbance, or a state changed since, is not used.
    b.prepare((1.0, 0.0, 0.0, 0.0))
    a.step((h,) * 4, (0.0,) * 4)
    b.step((h,) * 4, (0.0,) * 4)
    assert a.state == b.state
