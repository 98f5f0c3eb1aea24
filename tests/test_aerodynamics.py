"""The plant's aerodynamics (simulator/aerodynamics.py): rotor drag, the flapping moment, body drag
and ground effect, against hand computations and an independent implementation of RotorPy's
form; a hover in a steady wind against the force balance; the paper's plant unchanged to the bit
with every coefficient zero; the C twin against its Python; the scenario schema's refusals.
"""
import math
import random
from dataclasses import replace

import numpy as np
import pytest
import yaml
from harness import fly, hover_setpoint
from plant_inputs import hopping_inputs
from scipy.optimize import brentq
from scipy.spatial.transform import Rotation

from dobc_sitl_shared.config import (
    AERO_TERMS,
    ConfigError,
    check_aerodynamics,
    check_wind,
    configs_dir,
    load_scenario,
    load_vehicle,
)
from simulator import native
from simulator.aerodynamics import AeroDerivative
from simulator.dynamics import Derivative
from simulator.noise import MeasurementNoise
from simulator.plant import Plant
from simulator.rotors import hover_speed
from simulator.wind import DisturbanceAndWind, Wind

ALL_ON = dict.fromkeys(AERO_TERMS, True)
DRAG_ONLY = check_aerodynamics({"rotor_drag": True}, "test")


@pytest.fixture(scope="module")
def coefficients(vehicle):
    """The shipped vehicle with every aerodynamic coefficient non-zero (the file's flapping and
    body drag are 0), values of the order RotorPy's Hummingbird uses, scaled down."""
    return replace(vehicle, k_flap=2.0e-8, c_dx=1.5e-3, c_dy=2.0e-3, c_dz=3.0e-3)


# -- rotor drag at hover, by hand ----------------------------------------------------------------

def test_rotor_drag_at_hover_in_a_steady_wind_is_the_formula(vehicle):
    """Level, at rest, yawed 30 deg, rotors at hover speed, in a wind (3, -1, 0.5) m/s ENU: the
    drag is 4 rotors x -Omega K a with a = R^T (v - w), summed; nothing else changes."""
    v = vehicle
    omega = hover_speed(v)
    yaw = math.radians(30.0)
    wind = (3.0, -1.0, 0.5)
    f = AeroDerivative(v, DRAG_ONLY)
    state = [0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, yaw, 0.0, 0.0, 0.0] + [omega] * 4
    d = f(state, state[12:16], (0.0, 0.0, 0.0, 0.0, *wind))
    # By hand: R = Rz(yaw); the body's airspeed a = R^T (0 - w); four equal rotors.
    c, s = math.cos(yaw), math.sin(yaw)
    a_body = (-(c * wind[0] + s * wind[1]), -(-s * wind[0] + c * wind[1]), -wind[2])
    drag_body = (-4 * omega * v.k_d * a_body[0], -4 * omega * v.k_d * a_body[1],
                 -4 * omega * v.k_z * a_body[2])
    drag_world = (c * drag_body[0] - s * drag_body[1], s * drag_body[0] + c * drag_body[1],
                  drag_body[2])
    # These numbers, written out: 4 * 2064.3 rad/s * 1.02506e-6 * 3 m/s is 0.0254 N East.
    assert drag_world[0] == pytest.approx(4 * omega * v.k_d * 3.0, rel=1e-12)
    assert d[3] == pytest.approx(drag_world[0] / v.m, rel=1e-12)
    assert d[4] == pytest.approx(drag_world[1] / v.m, rel=1e-12)
    assert d[5] == pytest.approx(drag_world[2] / v.m, rel=1e-9, abs=1e-12)
    assert d[3] == pytest.approx(0.9068, rel=1e-3)   # m/s^2: 9 % of g, a real force
    # Equal rotors, level, not rotating: no moment.
    assert max(abs(x) for x in d[9:12]) < 1e-9


def wrench_rotorpy_form(v, state, inputs, terms):
    """An independent implementation (numpy, scipy's rotations) of the body force and moment in
    RotorPy's form (rotorpy/vehicles/multirotor.py compute_body_wrench) with Cheeseman-Bennett
    ground effect, for the X frame of eq. (5)."""
    x, y, z, vx, vy, vz, phi, theta, psi, p, q, r = state[:12]
    speeds = np.array(state[12:16])
    rot = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()       # body -> ENU
    arm = v.l / math.sqrt(2.0)
    hubs = arm * np.array([[1, -1, 0], [-1, -1, 0], [-1, 1, 0], [1, 1, 0]], float)
    omega = np.array([p, q, r])
    airspeed = rot.T @ (np.array([vx, vy, vz]) - np.array(inputs[4:7]))
    local = airspeed + np.cross(omega, hubs)                              # (4, 3)
    thrust = v.k_f * speeds ** 2
    if terms["ground_effect"]:
        heights = z + v.h_rotor + hubs @ rot[2]
        heights = np.maximum(heights, v.r_rotor / 2)
        thrust = thrust / (1 - (v.r_rotor / (4 * heights)) ** 2)
    kd, kz = (v.k_d, v.k_z) if terms["rotor_drag"] else (0.0, 0.0)
    h_force = -speeds[:, None] * local * np.array([kd, kd, kz])
    kflap = v.k_flap if terms["rotor_flapping"] else 0.0
    flap = -kflap * speeds[:, None] * np.cross(local, [0.0, 0.0, 1.0])
    cd = np.array([v.c_dx, v.c_dy, v.c_dz]) if terms["body_drag"] else np.zeros(3)
    body = -np.linalg.norm(airspeed) * cd * airspeed
    forces = h_force + np.outer(thrust, [0.0, 0.0, 1.0])
    moment = np.cross(hubs, forces).sum(axis=0) + flap.sum(axis=0)
    moment[2] += v.kappa * v.k_f * (-speeds[0] ** 2 + speeds[1] ** 2 - speeds[2] ** 2
                                    + speeds[3] ** 2)
    return rot @ (forces.sum(axis=0) + body), moment


@pytest.mark.parametrize("terms", [ALL_ON, DRAG_ONLY,
                                   check_aerodynamics({"rotor_flapping": True}, "t"),
                                   check_aerodynamics({"body_drag": True}, "t"),
                                   check_aerodynamics({"ground_effect": True}, "t")],
                         ids=["all", "rotor_drag", "rotor_flapping", "body_drag", "ground_effect"])
def test_forces_and_moments_are_rotorpys_form(coefficients, terms):
    """Random states (tilted, rotating, near the ground and far above it, unequal rotors) and
    winds: eqs (1) and (2) with the force and moment of the independent implementation."""
    v = coefficients
    f = AeroDerivative(v, terms)
    rng = random.Random(5)
    for _ in range(300):
        state = [rng.uniform(-5, 5), rng.uniform(-5, 5), rng.choice((0.0, 0.01, 0.04, 2.0)),
                 *(rng.uniform(-3, 3) for _ in range(3)), rng.uniform(-0.6, 0.6),
                 rng.uniform(-0.6, 0.6), rng.uniform(-math.pi, math.pi),
                 *(rng.uniform(-4, 4) for _ in range(3)),
                 *(rng.uniform(1500, 2800) for _ in range(4))]
        inputs = (rng.gauss(0, 1e-4), rng.gauss(0, 1e-4), rng.gauss(0, 1e-4), rng.gauss(0, 0.01),
                  rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(-2, 2))
        d = f(state, state[12:16], inputs)
        force, moment = wrench_rotorpy_form(v, state, inputs, terms)
        accel = force / v.m + np.array([0.0, 0.0, -v.g + inputs[3] / v.m])
        p, q, r = state[9:12]
        rates = [(moment[0] + (v.iy - v.iz) * q * r + inputs[0]) / v.ix,
                 (moment[1] + (v.iz - v.ix) * p * r + inputs[1]) / v.iy,
                 (moment[2] + (v.ix - v.iy) * p * q + inputs[2]) / v.iz]
        np.testing.assert_allclose(d[3:6], accel, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(d[9:12], rates, rtol=1e-9, atol=1e-9)


# -- ground effect ----------------------------------------------------------------------------

def _thrust(vehicle, terms, z, phi=0.0):
    """Total body-z force (N) at hover speed, at rest, from the derivative's vertical
    acceleration, level or rolled by ``phi``."""
    f = AeroDerivative(vehicle, terms)
    omega = hover_speed(vehicle)
    state = [0.0, 0.0, z, 0.0, 0.0, 0.0, phi, 0.0, 0.0, 0.0, 0.0, 0.0] + [omega] * 4
    d = f(state, state[12:16], (0.0,) * 7)
    return (d[5] * vehicle.m + vehicle.m * vehicle.g) / math.cos(phi), d


def test_ground_effect_at_two_rotor_radii_is_cheeseman_bennett(vehicle):
    """Each rotor 2R above the ground: T_IGE / T_OGE = 1 / (1 - (1/8)^2) = 64/63, +1.6 %."""
    ground = check_aerodynamics({"ground_effect": True}, "t")
    two_radii = 2 * vehicle.r_rotor - vehicle.h_rotor        # plant z of hubs at 2R
    ratio = _thrust(vehicle, ground, two_radii)[0] / (4 * vehicle.k_f * hover_speed(vehicle) ** 2)
    assert ratio == pytest.approx(64 / 63, rel=1e-12)
    assert 100 * (ratio - 1) == pytest.approx(1.587, abs=1e-3)
    # At 10 m it is gone (1 + 3e-7), below R/2 the clamp holds it at 4/3.
    far = _thrust(vehicle, ground, 10.0)[0] / (4 * vehicle.k_f * hover_speed(vehicle) ** 2)
    assert far - 1 == pytest.approx((vehicle.r_rotor / 4 / (10 + vehicle.h_rotor)) ** 2, rel=1e-6)
    low = _thrust(vehicle, ground, -0.02)[0] / (4 * vehicle.k_f * hover_speed(vehicle) ** 2)
    assert low == pytest.approx(4 / 3, rel=1e-12)
    # Off, the thrust is K_F Omega^2 to the bit, on the ground too.
    off = check_aerodynamics({}, "t")
    assert _thrust(vehicle, off, 0.0)[1] == Derivative(vehicle)(
        [0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0] + [hover_speed(vehicle)] * 4,
        [hover_speed(vehicle)] * 4, (0.0,) * 4)


def test_ground_effect_rights_a_vehicle_tilted_near_the_ground(vehicle):
    """Rolled right (phi > 0) 5 cm up, the left rotors are nearer the ground and push harder:
    the roll moment is negative (back to level), and zero without ground effect."""
    ground = check_aerodynamics({"ground_effect": True}, "t")
    _, d = _thrust(vehicle, ground, 0.005, phi=0.2)
    assert d[9] < -1.0                                           # rad/s^2
    _, d_off = _thrust(vehicle, check_aerodynamics({}, "t"), 0.005, phi=0.2)
    assert d_off[9] == 0.0


# -- hover in a steady wind: the tilt the force balance gives ---------------------------------

def balance_tilt(v, wind_m_s: float) -> tuple[float, float]:
    """The tilt theta (rad, negative: into a wind along body x) and rotor speed of a vehicle at
    rest in a horizontal wind, from the force balance with rotor drag: along the wind T sin
    theta + 4 Omega W (k_d cos^2 + k_z sin^2) = 0, up T cos theta + 4 Omega W (k_z - k_d) sin
    cos = m g, T = 4 K_F Omega^2."""
    def omega(theta):
        c, s = math.cos(theta), math.sin(theta)
        a, b = 4 * v.k_f * c, 4 * wind_m_s * s * c * (v.k_z - v.k_d)
        return (-b + math.sqrt(b * b + 4 * a * v.m * v.g)) / (2 * a)

    def along(theta):
        c, s, w = math.cos(theta), math.sin(theta), omega(theta)
        return 4 * v.k_f * w * w * s + 4 * w * wind_m_s * (v.k_d * c * c + v.k_z * s * s)

    theta = brentq(along, -0.7, 0.0, xtol=1e-15)
    return theta, omega(theta)


@pytest.mark.parametrize("direction", ["east", "north"])
def test_a_vehicle_holding_position_in_a_steady_wind_tilts_into_it_by_the_balance_angle(vehicle,
                                                                                         direction):
    """The project's flight controller (CDOBC) holds (0, 0, 1) in a 3 m/s wind through the real
    plant with rotor drag: after 15 s it is at rest, tilted into the wind by the balance's angle
    (5.292 deg; the naive atan(drag at hover speed / weight) is 5.287) within 1e-4 deg, its rotors
    at the balance's speed within 1e-4 rad/s, and it sits downwind of the set point (the position
    loop has no integral action)."""
    w = 3.0
    wind_enu = [w, 0.0, 0.0] if direction == "east" else [0.0, w, 0.0]
    wind = Wind(check_wind({"mean_enu_m_s": wind_enu}, "test", DRAG_ONLY), 0.001, 0)
    inputs = DisturbanceAndWind(lambda t: (0.0, 0.0, 0.0, 0.0), wind)
    run = fly(hover_setpoint(1.0), 16.0, observer="cdobc", dist=inputs, aerodynamics=DRAG_ONLY)
    last = slice(-1000, None)
    theta_pred, omega_pred = balance_tilt(vehicle, w)
    assert abs(math.degrees(theta_pred)) == pytest.approx(5.292, abs=1e-3)
    phi, theta = run.state[last, 6], run.state[last, 7]
    if direction == "east":      # thrust tilted West: a negative pitch
        tilt, other, downwind, across = theta, phi, run.state[last, 0], run.state[last, 1]
    else:                        # thrust tilted South: a positive roll
        tilt, other, downwind, across = -phi, theta, run.state[last, 1], run.state[last, 0]
    assert np.max(np.abs(np.degrees(tilt - theta_pred))) < 1e-4
    assert np.max(np.abs(np.degrees(other))) < 1e-6
    assert np.max(np.abs(run.omega[last] - omega_pred)) < 1e-4
    assert np.max(np.abs(run.state[last, 3:6])) < 1e-6                   # at rest
    assert np.all(downwind > 0.2) and np.max(np.abs(across)) < 1e-6


# -- the paper's plant unchanged ----------------------------------------------------------------

def zeroed(vehicle):
    return replace(vehicle, k_d=0.0, k_z=0.0, k_flap=0.0, c_dx=0.0, c_dy=0.0, c_dz=0.0)


def test_with_every_coefficient_zero_the_derivative_is_the_papers(vehicle):
    """Random states far from hover, any wind: every term on (ground effect off, which has no
    coefficient) and zero coefficients give Derivative's numbers exactly."""
    terms = {**ALL_ON, "ground_effect": False}
    paper, aero = Derivative(vehicle), AeroDerivative(zeroed(vehicle), terms)
    rng = random.Random(9)
    for _ in range(3000):
        state = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-1, 30),
                 *(rng.uniform(-10, 10) for _ in range(3)), rng.uniform(-1.5, 1.5),
                 rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi),
                 *(rng.uniform(-30, 30) for _ in range(3)),
                 *(rng.uniform(0, vehicle.omega_max) for _ in range(4))]
        cmd = [rng.uniform(0, vehicle.omega_max) for _ in range(4)]
        dist = (rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 1e-3), rng.gauss(0, 0.05))
        wind = (rng.uniform(-10, 10), rng.uniform(-10, 10), rng.uniform(-3, 3))
        assert aero(state, cmd, (*dist, *wind)) == paper(state, cmd, dist)


def test_a_closed_loop_flight_with_zero_coefficients_and_wind_is_the_papers(vehicle):
    """6 s of the way-point kind of flight (disturbance steps, Table 1 noise, a climb and a step
    of the set point) through the paper's plant and through the plant with every drag term on,
    zero coefficients and a turbulent, gusty wind: the same states to the last bit, and the same
    measurement noise draws (the wind has its own stream)."""
    def dist(t):
        return (8e-5 if t > 1 else 0.0, -6e-5 if t > 2 else 0.0, 4e-5 if t > 3 else 0.0, 0.0)

    def setpoint(t):
        return hover_setpoint(1.0 if t < 2 else 1.5)

    config = check_wind({"mean_enu_m_s": [2, 1, 0], "turbulence": {"altitude_m": 2,
                                                                   "w20_m_s": 8},
                         "gusts": [{"amplitude_m_s": 3, "length_m": 4, "start_s": 2,
                                    "direction_enu": [0, 1, 0]}]}, "t", DRAG_ONLY)
    terms = {**ALL_ON, "ground_effect": False}
    inputs = DisturbanceAndWind(dist, Wind(config, 0.001, 0))
    paper = fly(setpoint, 6.0, observer="udebc", dist=dist,
                noise=MeasurementNoise(0, 0.001, 0.001))
    aero = fly(setpoint, 6.0, observer="udebc", dist=inputs, aerodynamics=terms,
               noise=MeasurementNoise(0, 0.001, 0.001), vehicle=zeroed(vehicle))
    assert np.array_equal(paper.state, aero.state) and np.array_equal(paper.omega, aero.omega)
    assert np.array_equal(paper.omega_cmd, aero.omega_cmd)
    assert np.ptp(paper.state[:, 2]) > 0.4                     # it did fly
    # The wind is real: with the vehicle file's coefficients the same flight is blown off.
    windy = fly(setpoint, 6.0, observer="udebc", aerodynamics=terms,
                dist=DisturbanceAndWind(dist, Wind(config, 0.001, 0)),
                noise=MeasurementNoise(0, 0.001, 0.001))
    assert np.max(np.abs(windy.state[:, :2] - paper.state[:, :2])) > 0.05


def test_without_aerodynamics_the_plant_is_todays(vehicle):
    """No ``aerodynamics``: the paper's derivative and the C step of old, 4 inputs."""
    plant = Plant(vehicle)
    assert plant._f.__func__ is Derivative.__call__ and plant.zero_input == (0.0,) * 4
    if plant.compiled:
        assert plant._native_step is native.module.rk4_step
    windy = Plant(vehicle, aerodynamics=DRAG_ONLY)
    assert windy._f.__func__ is AeroDerivative.__call__ and windy.zero_input == (0.0,) * 7


# -- the C twin of the aerodynamic step ---------------------------------------------------------

needs_twin = pytest.mark.skipif(native.module is None, reason="simulator/_native.c is not built")


def same_bits(a, b) -> bool:
    return len(a) == len(b) and all(
        (x == y or (math.isnan(x) and math.isnan(y))) and math.copysign(1, x) == math.copysign(1, y)
        for x, y in zip(a, b))


@needs_twin
def test_the_c_twin_steps_the_aerodynamic_plant_to_the_bit(coefficients):
    """Single steps from random states (large angles and rates, below and above the ground,
    commands beyond the limits, strong winds), every term on with non-zero coefficients."""
    v = coefficients
    ref = Plant(v, compiled=False, aerodynamics=ALL_ON)
    fast = Plant(v, compiled=True, aerodynamics=ALL_ON)
    rng = random.Random(21)
    for _ in range(3000):
        state = [rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-0.1, 3),
                 *(rng.uniform(-10, 10) for _ in range(3)), rng.uniform(-1.5, 1.5),
                 rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi),
                 *(rng.uniform(-30, 30) for _ in range(3)),
                 *(rng.uniform(0, v.omega_max) for _ in range(4))]
        cmd = tuple(rng.uniform(-0.2, 1.2) * v.omega_max for _ in range(4))
        inputs = (*(rng.gauss(0, 1e-3) for _ in range(3)), rng.gauss(0, 0.05),
                  *(rng.gauss(0, 5) for _ in range(3)))
        for plant in (ref, fast):
            plant.state = list(state)
            plant.step(cmd, inputs)
        assert same_bits(ref.state, fast.state), (state, cmd, inputs)


@needs_twin
def test_a_long_windy_flight_with_touchdowns_stays_identical_in_c(coefficients):
    """20 000 chained steps hopping off the ground (ground effect, the contact branch) in a wind
    of 4 m/s with a slow swing, prepare() before each step as the simulator does."""
    v = coefficients
    ref = Plant(v, compiled=False, aerodynamics=ALL_ON)
    fast = Plant(v, compiled=True, aerodynamics=ALL_ON)
    h = hover_speed(v)
    for plant in (ref, fast):
        plant.reset(pos_enu=(0.0, 0.0, 0.05), omega=(h,) * 4)
    contacts = 0
    for k, (cmd, dist) in enumerate(hopping_inputs(h, 4, 20_000)):
        inputs = (*dist, 4.0 * math.cos(k * 1e-3), 4.0 * math.sin(k * 1e-3), 0.3)
        for plant in (ref, fast):
            plant.prepare(inputs)
            plant.step(cmd, inputs)
        assert same_bits(ref.state, fast.state), k
        contacts += fast.state[2] == 0.0
    assert contacts > 10 and ref.touchdown_speed_m_s == fast.touchdown_speed_m_s


@needs_twin
def test_the_c_twin_refuses_what_the_reference_refuses(vehicle):
    fast = Plant(vehicle, compiled=True, aerodynamics=DRAG_ONLY)
    with pytest.raises(ValueError, match="dist: expected 7"):
        fast.step((1.0,) * 4, (0.0,) * 4)
    ref = Plant(vehicle, compiled=False, aerodynamics=DRAG_ONLY)
    for plant in (ref, fast):
        plant.state[7] = math.inf
        with pytest.raises(ValueError, match="math domain error"):
            plant.step((1.0,) * 4, (0.0,) * 7)


def test_the_twins_references_cover_what_the_aerodynamic_python_runs(coefficients):
    """Whatever the aerodynamic plant's Python runs is under a digest of simulator/_native.c, so
    an edit of it retires the twin (tests/test_twin_digest.py for the paper's plant)."""
    from test_twin_digest import covered, executed

    v = coefficients
    hover = (hover_speed(v),) * 4

    def fly_windy():
        plant = Plant(v, compiled=False, aerodynamics=ALL_ON)
        plant.reset(pos_enu=(1.0, 2.0, 0.001), omega=hover)
        for k in range(50):
            inputs = (1e-4, -1e-4, 0.0, 0.01, 3.0, -1.0, 0.2)
            plant.prepare(inputs)
            plant.step((0.0,) * 4 if k > 10 else hover, inputs)

    ran = executed(fly_windy)
    assert ("simulator/aerodynamics.py", "AeroDerivative.__call__") in ran
    both = {("simulator/plant.py", "Plant.reset"), ("simulator/plant.py", "Plant._ground_contact"),
            ("dobc_sitl_shared/twins.py", "Twin.choose")}
    assert not ran - covered("simulator/_native.c") - both


def test_ground_effect_without_a_rotor_radius_is_refused(vehicle):
    with pytest.raises(ValueError, match="r_rotor"):
        AeroDerivative(replace(vehicle, r_rotor=0.0), check_aerodynamics({"ground_effect": True},
                                                                         "t"))


# -- the schema ---------------------------------------------------------------------------------

def write_scenario(tmp_path, **extra):
    spec = yaml.safe_load(open(load_scenario("short").path))
    spec.update(extra)
    path = tmp_path / "windy.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def refusal(tmp_path, **extra) -> ConfigError:
    path = write_scenario(tmp_path, **extra)
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(err.value).startswith(f"{path}: {err.value.key}: ")
    return err.value


def test_the_scenario_keys_read_as_written(tmp_path):
    path = write_scenario(tmp_path, aerodynamics={"rotor_drag": True, "body_drag": False,
                                                  "ground_effect": False},
                          wind={"mean_enu_m_s": [2, 0, 0], "turbulence": {"altitude_m": 3,
                                                                          "w20_m_s": 5},
                                "gusts": [{"amplitude_m_s": 1.5, "length_m": 3, "start_s": 4,
                                           "direction_enu": [0, 2, 0]}]})
    s = load_scenario(path)
    assert s.aerodynamics == {"rotor_drag": True, "rotor_flapping": False, "body_drag": False,
                              "ground_effect": False}
    assert s.wind["mean_enu_m_s"] == (2.0, 0.0, 0.0)
    assert s.wind["gusts"][0]["direction_enu"] == (0.0, 1.0, 0.0)
    assert check_wind(s.wind, path, s.aerodynamics) == s.wind         # checked twice: the same
    plain = load_scenario("short")
    assert plain.aerodynamics is None and plain.wind is None


def test_wind_without_aerodynamics_is_refused_with_the_reason(tmp_path):
    err = refusal(tmp_path, wind={"mean_enu_m_s": [2, 0, 0]})
    assert err.key == "wind" and "only through drag" in str(err)
    err = refusal(tmp_path, aerodynamics={"ground_effect": True}, wind={"mean_enu_m_s": [2, 0, 0]})
    assert err.key == "wind" and "rotor_drag, rotor_flapping or body_drag" in str(err)


@pytest.mark.parametrize("extra, key, words", [
    ({"aerodynamics": {"rotor_drag": True, "blade_flutter": True}}, "aerodynamics.blade_flutter",
     "unknown key"),
    ({"aerodynamics": {"rotor_drag": "yes"}}, "aerodynamics.rotor_drag", "must be a bool"),
    ({"aerodynamics": True}, "aerodynamics", "must be a mapping"),
    ({"wind": {"mean": [1, 0, 0]}}, "wind.mean", "unknown key"),
    ({"wind": {"mean_enu_m_s": [1, 0]}}, "wind.mean_enu_m_s", "three numbers"),
    ({"wind": {"mean_enu_m_s": [1, "x", 0]}}, "wind.mean_enu_m_s[1]", "must be a number"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "turbulence": {"length_m": [5, -1, 2],
                                                         "sigma_m_s": [1, 1, 1]}}},
     "wind.turbulence.length_m[1]", "above 0"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "turbulence": {"altitude_m": -3, "w20_m_s": 4}}},
     "wind.turbulence.altitude_m", "above 0"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "turbulence": {"w20_m_s": 4}}},
     "wind.turbulence.altitude_m", "missing"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "turbulence": {"altitude_m": 3, "w20_m_s": 4,
                                                         "sigma_m_s": [1, 1, 1]}}},
     "wind.turbulence.w20_m_s", "give one of them"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0],
               "turbulence": {"altitude_m": 3, "sigma_m_s": [1, -1, 1]}}},
     "wind.turbulence.sigma_m_s[1]", "at least 0"),
    ({"wind": {"turbulence": {"altitude_m": 3, "w20_m_s": 4}}}, "wind.airspeed_m_s",
     "give airspeed_m_s"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "gusts": [{"amplitude_m_s": 1, "length_m": -2,
                                                     "start_s": 1, "direction_enu": [1, 0, 0]}]}},
     "wind.gusts[0].length_m", "above 0"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "gusts": [{"amplitude_m_s": 1, "length_m": 2,
                                                     "start_s": 1, "direction_enu": [0, 0, 0]}]}},
     "wind.gusts[0].direction_enu", "must not be zero"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "gusts": [{"amplitude_m_s": 1, "length_m": 2,
                                                     "start_s": 1}]}},
     "wind.gusts[0].direction_enu", "missing key"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "ramp": {"to_enu_m_s": [3, 0, 0], "start_s": 5,
                                                   "end_s": 5}}}, "wind.ramp.end_s",
     "must be after start_s"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "ramp": {"to_enu_m_s": [3, 0, 0], "start_s": 1,
                                                   "end_s": 5},
               "steps": [{"start_s": 1, "enu_m_s": [1, 0, 0]}]}}, "wind.steps", "not both"),
    ({"wind": {"steps": [{"start_s": 3, "enu_m_s": [1, 0, 0]},
                         {"start_s": 2, "enu_m_s": [2, 0, 0]}]}}, "wind.steps[1].start_s",
     "after the step before"),
    ({"wind": {"mean_enu_m_s": [2, 0, 0], "airspeed_m_s": 0}}, "wind.airspeed_m_s", "above 0"),
], ids=lambda x: x if isinstance(x, str) and "." in x else None)
def test_impossible_values_and_unknown_keys_are_refused_naming_file_and_key(tmp_path, extra, key,
                                                                            words):
    if "wind" in extra:
        extra = {"aerodynamics": {"rotor_drag": True}, **extra}
    err = refusal(tmp_path, **extra)
    assert err.key == key and words in str(err), str(err)


def test_a_negative_coefficient_in_the_vehicle_file_is_refused(tmp_path):
    data = yaml.safe_load((configs_dir() / "vehicle" / "crazyflie2.yaml").read_text())
    data["k_d"] = -1e-6
    path = tmp_path / "vehicle.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"vehicle.yaml: k_d: must be 0 or more"):
        load_vehicle(path)
    for key in ("k_d", "k_z", "k_flap", "c_dx", "c_dy", "c_dz", "r_rotor", "h_rotor"):
        data.pop(key)
    path.write_text(yaml.safe_dump(data))
    assert load_vehicle(path).k_d == 0.0                         # optional: 0 when left out
