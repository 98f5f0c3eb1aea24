"""Backstepping laws (eqs 20 to 23): the equations, and closed-loop steps on the plant."""
from __future__ import annotations

import math

import numpy as np
import pytest
from harness import fly, hover_setpoint

from autopilot.control import backstepping
from autopilot.control.backstepping import Backstepping, steady_state_error
from autopilot.core_types import Setpoint
from autopilot.parameters import ParameterTable
from dobc_sitl_shared.config import load_controller

DT = 0.001


@pytest.fixture(scope="module")
def law(vehicle):
    params = ParameterTable(backstepping.param_specs(load_controller()["backstepping"]))
    return Backstepping(vehicle, params)


def _settling_time(t, y, target, band, start):
    """Time after ``start`` from which ``|y - target| <= band`` for good (s)."""
    k0 = round(start / DT)
    outside = np.nonzero(np.abs(y[k0:] - target) > band)[0]
    return 0.0 if len(outside) == 0 else t[k0 + outside[-1] + 1] - start


def test_gains_are_table_a2(law):
    assert law._gains == [(2.0, 1.0), (6.0, 6.0), (6.0, 6.0), (6.0, 6.0)]


def test_hover_thrust_is_the_weight(vehicle, law):
    assert law.thrust(0.0, 0.0, 0.0, 0.0, 1.0) == pytest.approx(vehicle.m * vehicle.g)
    tilt = math.cos(0.3) * math.cos(0.2)
    assert law.thrust(0.0, 0.0, 0.0, 0.0, tilt) == pytest.approx(vehicle.m * vehicle.g / tilt)
    # Near 90 degrees the quotient is capped at U1max instead of diverging.
    assert law.thrust(0.0, 0.0, 0.0, 0.0, 0.0) == vehicle.u1_max


def test_roll_law_matches_eq21(vehicle, law):
    e, yd, rd, rdd = (0.1, 0.0, 0.0), (0.5, 0.0, 0.0), (0.2, 0.0, 0.0), (1.0, 0.0, 0.0)
    a1, a2 = 6.0, 6.0
    e_b = 0.5 - 0.2 - a1 * 0.1
    expected = vehicle.ix * (1.0 + 0.1 - a1 * (e_b + a1 * 0.1) - a2 * e_b)
    assert law.torques(e, yd, rd, rdd, 0.0)[0] == pytest.approx(expected, rel=1e-12)


def test_yaw_coupling_is_phi_dot_theta_dot(vehicle, law):
    # Eq. (23) corrected: the yaw law cancels (I_x - I_y) p q, i.e. a5 phi_dot theta_dot.
    zero = (0.0, 0.0, 0.0)
    a5 = (vehicle.ix - vehicle.iy) / vehicle.iz
    u_psi = law.torques(zero, (2.0, 3.0, 0.0), zero, zero, 0.0)[2]
    assert u_psi == pytest.approx(-vehicle.iz * a5 * 2.0 * 3.0, rel=1e-12)
    # As printed (a5 phi_dot psi_dot) a roll rate with a yaw rate would couple: it must not.
    # Only the damping of the yaw rate remains: e_b = psi_dot, U = -I_z (a1 + a2) psi_dot.
    u_psi = law.torques(zero, (2.0, 0.0, 3.0), zero, zero, 0.0)[2]
    assert u_psi == pytest.approx(-vehicle.iz * (6.0 + 6.0) * 3.0, rel=1e-12)


def test_steady_state_error_formula():
    assert steady_state_error(2e-4, 16.57171e-6, 6.0, 6.0) == pytest.approx(-0.326183, rel=1e-5)


def test_roll_step_settles_within_1_05_s_without_overshoot():
    ref = math.radians(10.0)
    run = fly(lambda t: Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0),
                                 euler_rad=(ref if t >= 0.5 else 0.0, 0.0, 0.0)),
              2.5, observer="none")
    phi = run.state[:, 6]
    settle = _settling_time(run.t, phi, ref, 0.02 * ref, 0.5)
    overshoot = (phi[500:].max() - ref) / ref
    assert settle < 1.05
    assert overshoot < 0.02
    # Pitch and yaw stay put and altitude is held while rolling.
    assert np.abs(run.state[:, 7]).max() < 1e-6
    assert np.abs(run.state[:, 2] - 1.0).max() < 5e-3  # the rotor lag delays the tilt compensation


def test_pitch_and_yaw_steps_settle_too():
    ref = math.radians(10.0)
    run = fly(lambda t: Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0),
                                 euler_rad=(0.0, ref, ref) if t >= 0.5 else (0.0, 0.0, 0.0)),
              2.5, observer="none")
    for column in (7, 8):
        assert _settling_time(run.t, run.state[:, column], ref, 0.02 * ref, 0.5) < 1.05


def test_altitude_step_settles_within_3_s():
    run = fly(lambda t: hover_setpoint(2.0 if t >= 0.5 else 1.0), 4.5, observer="none")
    z = run.state[:, 2]
    assert _settling_time(run.t, z, 2.0, 0.02, 0.5) < 3.0
    assert z.max() - 2.0 < 0.02
