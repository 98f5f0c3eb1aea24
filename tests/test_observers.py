"""Disturbance observers of section 2.2: designs, discretisation, closed loop on the plant."""
from __future__ import annotations

import math

import numpy as np
import pytest
from harness import fly
from scipy.signal import lti, step

from autopilot.control.backstepping import steady_state_error
from autopilot.discrete_lti import discretise, miso_from_tf
from autopilot.flight_controller import FlightController, Setpoint
from autopilot.observers.base import AttitudeSignals
from autopilot.observers.linear import LinearObserver
from autopilot.observers.registry import REGISTRY
from autopilot.parameters import ParamError
from dobc_sitl_shared.config import load_controller

DT = 0.001
LINEAR = [name for name, cls in REGISTRY.items() if issubclass(cls, LinearObserver)]
HOLD = Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0))


@pytest.fixture(scope="module")
def params(vehicle):
    return FlightController(vehicle, load_controller()).params


def _signals(y=(0.0, 0.0, 0.0), y_dot=(0.0, 0.0, 0.0), u=(0.0, 0.0, 0.0), e=(0.0, 0.0, 0.0),
             e_dot=(0.0, 0.0, 0.0)):
    sig = AttitudeSignals()
    sig.y, sig.y_dot, sig.u_applied, sig.e, sig.e_dot = y, y_dot, u, e, e_dot
    return sig


def test_registry_order_is_the_dob_observer_numbering():
    assert list(REGISTRY) == ["none", "cdobc", "oebdobc", "eidbc", "tddobc", "udebc"]
    assert LINEAR == ["cdobc", "oebdobc", "eidbc", "tddobc"]


def test_miso_realisation_has_the_transfer_functions():
    nums, den = [[1.0, 2.0], [3.0, 0.0, 5.0]], [1.0, 3.0, 7.0]
    a, b, c, d = miso_from_tf(nums, den)
    w = np.array([0.3, 2.0, 40.0])
    s = 1j * w
    for j, num in enumerate(nums):
        h = [(c @ np.linalg.solve(si * np.eye(len(a)) - a, b[:, j]) + d[:, j])[0] for si in s]
        assert h == pytest.approx(np.polyval(num, s) / np.polyval(den, s), rel=1e-12)


def test_cdobc_is_the_pd_designed_q(vehicle, params):
    # Q(s) = (K_d s + K_p) / (I s^2 + K_d s + K_p): ~110 rad/s, damping ~1.4 for roll (NOTES).
    a, _, _, _ = REGISTRY["cdobc"](vehicle, params, DT).design(params, "phi", vehicle.ix)
    poles = np.sort(np.linalg.eigvals(a).real)
    assert poles == pytest.approx([-254.2, -47.5], abs=0.1)
    wn = math.sqrt(abs(np.prod(poles)))
    assert wn == pytest.approx(109.9, abs=0.1)
    assert -sum(poles) / (2 * wn) == pytest.approx(1.37, abs=0.01)


def test_eidbc_observer_poles_are_the_ackermann_design(vehicle, params):
    # Table A5's L gives s^2 + 350 s + 30000 (poles -150, -200) on every axis, to the printed
    # digits of L (L_2 has two: 1 %); F(s) adds the pole -T_e.
    for axis, inertia in zip(("phi", "theta", "psi"), (vehicle.ix, vehicle.iy, vehicle.iz)):
        a, _, _, _ = REGISTRY["eidbc"](vehicle, params, DT).design(params, axis, inertia)
        a = np.asarray(a)
        assert np.poly(a[:2, :2]) == pytest.approx([1.0, 350.0, 30000.0], rel=1e-2)
        assert a[2, 2] == -100.0


def test_tddobc_bandwidth_uses_the_y_dot_first_state(vehicle, params):
    a, _, _, _ = REGISTRY["tddobc"](vehicle, params, DT).design(params, "phi", vehicle.ix)
    assert -a[0][0] == pytest.approx(0.008 / vehicle.ix, rel=1e-12)   # 483 rad/s


@pytest.mark.parametrize("name", LINEAR)
def test_at_rest_the_estimate_is_minus_the_applied_torque(name, vehicle, params):
    # d = I y_ddot - u: with the body at rest the observer must settle on -u, whatever y is.
    obs = REGISTRY[name](vehicle, params, DT)
    for system in obs._systems:
        system.settle((0.3, 0.0, 2e-4))
        assert system.output((0.3, 0.0, 0.0))[0] == pytest.approx(-2e-4, rel=1e-9)


@pytest.mark.parametrize("name", LINEAR)
def test_start_from_gives_the_requested_estimate(name, vehicle, params):
    obs = REGISTRY[name](vehicle, params, DT)
    sig = _signals(y=(0.1, -0.2, 3.0), y_dot=(0.5, 0.1, -0.3))
    wanted = (1e-4, -2e-4, 5e-5)
    assert obs.start_from(sig, wanted) == wanted
    outputs = [system.output((y, yd, 0.0))[0]
               for system, y, yd in zip(obs._systems, sig.y, sig.y_dot)]
    assert outputs == pytest.approx(wanted, rel=1e-9)


def test_an_unstable_design_is_refused(vehicle, params):
    class Unstable(LinearObserver):
        name = "unstable"

        def design(self, params, axis, inertia):
            return [[1.0]], [[0.0, 0.0, 1.0]], [[1.0]], [[0.0, 0.0, 0.0]]

    with pytest.raises(ParamError, match="unstable"):
        Unstable(vehicle, params, DT)


def _continuous_estimate(name, inertia, params):
    """Transfer function from d to the estimate in continuous time (exact plant model)."""
    if name in ("cdobc", "oebdobc"):
        kp, kd = params.get("CDOB_KP"), params.get("CDOB_KD")
        return lti([kd, kp], [inertia, kd, kp])
    if name == "tddobc":
        lb = params.get("TD_PHI_L1") / inertia
        return lti([lb], [1.0, lb])
    c, l1, l2 = 1.0 / inertia, params.get("EID_PHI_L1"), params.get("EID_PHI_L2")
    te = params.get("EID_TE")
    return lti([l1 * c * te], np.polymul([1.0, l2 * c, l1 * c], [1.0, te]))


@pytest.mark.parametrize("name", LINEAR)
def test_discrete_estimate_follows_the_continuous_design(name, vehicle, params):
    # A roll torque step from t = 1 s; the estimate at step k has seen it for (k - 1000) dt.
    d, t_on = 1e-4, 1.0
    run = fly(HOLD, 1.25, observer=name, dist=lambda t: (d if t >= t_on else 0.0, 0.0, 0.0, 0.0))
    k0 = round(t_on / DT)
    est = run.dist_est[k0:, 0]
    elapsed = np.arange(len(est)) * DT
    grid = np.linspace(0.0, elapsed[-1], 50001)
    _, response = step(_continuous_estimate(name, vehicle.ix, params), T=grid)
    expected = d * np.interp(elapsed, grid, response)
    assert np.abs(est - expected).max() < 0.01 * d


@pytest.mark.parametrize("name", list(REGISTRY)[1:])
def test_constant_torques_are_estimated_and_rejected(name, vehicle):
    d = (2e-4, -1.5e-4, 1e-4)
    run = fly(HOLD, 8.0, observer=name, dist=lambda t: (*d, 0.0) if t >= 1.0 else (0.0,) * 4)
    last = slice(-1000, None)
    for axis in range(3):
        error = run.dist_est[last, axis] - d[axis]
        assert np.abs(error).max() < 0.02 * abs(d[axis])
        assert np.degrees(np.abs(run.state[last, 6 + axis])).max() < 0.1


def test_backstepping_alone_keeps_the_computed_offset(vehicle):
    d = 2e-4
    run = fly(HOLD, 6.0, observer="none", dist=lambda t: (d if t >= 1.0 else 0.0, 0.0, 0.0, 0.0))
    offset = -steady_state_error(d, vehicle.ix, 6.0, 6.0)     # y = r - e, 18.7 degrees
    assert run.state[-1, 6] == pytest.approx(offset, rel=1e-3)
    assert np.abs(run.dist_est).max() == 0.0


def test_ude_is_eq19(vehicle, params):
    obs = REGISTRY["udebc"](vehicle, params, DT)
    e, e_dot, rdd = (0.01, -0.02, 0.005), (0.03, 0.01, -0.02), (0.5, -0.2, 0.1)
    sig = _signals(e=e, e_dot=e_dot)
    sig.rd_ddot = rdd
    u0 = obs.nominal_torque(sig, None)
    d_hat = obs.update(sig)
    k, t, lam = 4.0, 0.001, 2.0
    for i, inertia in enumerate((vehicle.ix, vehicle.iy, vehicle.iz)):
        e_s = lam * e[i] + e_dot[i]
        integral = DT * e_s
        eq19 = inertia * ((k + 1 / t) * e_s + k / t * integral + lam * e_dot[i] + rdd[i])
        assert u0[i] - d_hat[i] == pytest.approx(eq19, rel=1e-12)


def test_ude_integral_is_frozen_while_saturated(vehicle, params):
    obs = REGISTRY["udebc"](vehicle, params, DT)
    big = _signals(e=(0.5, -0.5, 0.0))           # U far beyond tau_max / tau_min
    for _ in range(100):
        obs.update(big)
    assert obs._integral[:2] == [0.0, 0.0]
    small = _signals(e=(1e-4, -1e-4, 0.0))       # well inside the box: integrates
    for _ in range(100):
        obs.update(small)
    assert obs._integral[0] == pytest.approx(100 * DT * 2.0 * 1e-4, rel=1e-9)
    assert obs._integral[1] == pytest.approx(-100 * DT * 2.0 * 1e-4, rel=1e-9)
    obs.reset()
    assert obs._integral == [0.0, 0.0, 0.0]


def test_ude_start_from_gives_the_requested_estimate(vehicle, params):
    obs = REGISTRY["udebc"](vehicle, params, DT)
    sig = _signals(e=(0.01, 0.0, -0.02), e_dot=(0.0, 0.1, 0.0))
    obs.start_from(sig, (1e-4, -1e-4, 2e-5))
    # The next update adds one step of e_s; remove it to compare with the requested value.
    d_hat = obs.update(sig)
    for i, inertia in enumerate((vehicle.ix, vehicle.iy, vehicle.iz)):
        e_s = 2.0 * sig.e[i] + sig.e_dot[i]
        one_step = -inertia * 4.0 * DT * e_s / 0.001
        assert d_hat[i] - one_step == pytest.approx((1e-4, -1e-4, 2e-5)[i], rel=1e-9)


def test_discretise_mixes_holds_per_input():
    # A pure integrator fed a ramp (first-order hold) and a constant (zero-order hold): exact.
    integ = discretise([[0.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]], 0.1, ["foh", "zoh"])
    with pytest.raises(ValueError):          # an integrator has no equilibrium
        integ.settle((0.0, 0.0))
    x_true, ramp = 0.0, lambda t: 2.0 * t
    integ.x = [0.0]
    for k in range(10):
        integ.advance((ramp(0.1 * k), 3.0))
        x_true = (0.1 * (k + 1)) ** 2 + 3.0 * 0.1 * (k + 1)
        assert integ.output((ramp(0.1 * (k + 1)), 0.0))[0] == pytest.approx(x_true, rel=1e-12)


def _ude_loop_phase_margin(vehicle, extra_delay_steps=0):
    """Phase margin (deg) of eq. (19)'s loop on 1/(I s^2 (T_rot s + 1)), sampled with a ZOH.

    The loop is broken at the torque command; the law sees y and y_dot of the sampled plant.
    """
    from scipy.signal import cont2discrete

    inertia, t_rot = vehicle.ix, vehicle.t_rot
    k, t, lam = 4.0, 0.001, 2.0
    a = np.array([[-1 / t_rot, 0, 0], [1 / inertia, 0, 0], [0, 1, 0]])  # torque, y_dot, y
    b = np.array([[1 / t_rot], [0], [0]])
    c = np.array([[0, 0, 1], [0, 1, 0]])
    ad, bd, cd, _, _ = cont2discrete((a, b, c, np.zeros((2, 1))), DT, "zoh")
    w = np.linspace(50.0, 400.0, 35001)
    z = np.exp(1j * w * DT)
    resolvent = z[:, None, None] * np.eye(3) - ad
    p_y, p_yd = np.einsum("ij,njk->nik", cd, np.linalg.solve(resolvent, bd))[:, :, 0].T
    integral = DT * z / (z - 1)            # backward rectangle, as in udebc.py
    loop = inertia * ((k + 1 / t + k / t * integral) * (lam * p_y + p_yd) + lam * p_yd)
    loop = loop * z ** -extra_delay_steps
    i = np.nonzero(np.abs(loop) < 1.0)[0][0]
    return w[i], (np.degrees(np.angle(loop[i])) + 360.0) % 360.0 - 180.0


def test_ude_loop_margin_is_thin(vehicle):
    # NOTES: with T = dt the UDE is barely damped and one sample more makes it unstable.
    crossover, margin = _ude_loop_phase_margin(vehicle)
    assert crossover == pytest.approx(141.0, abs=1.0)      # about 22 Hz
    assert 1.0 < margin < 2.5
    assert _ude_loop_phase_margin(vehicle, extra_delay_steps=1)[1] < 0.0
