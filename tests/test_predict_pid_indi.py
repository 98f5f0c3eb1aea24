"""``gcs analyze predict`` for the firmware's ``pid`` and for ``indi`` (issue 25).

Three checks of the linearised closed loop (``gcs_tools/frequency/linearise.py``; each axis at
the attitude loop's own period, 2 ms for the PID and 1 ms for INDI, the 100 Hz thrust held at
hover):

- against the code: the real flight controller and plant, every loop at its own rate (the
  100 Hz position and velocity loops running), respond to small steps as the linear model does;
- against its design: the margins ``gcs analyze predict --controllers pid,indi`` prints;
- against a hand derivation: the roll axis's closed loop written in closed form from the plant's
  equations (eqs 2, 5, 7 at hover) and each controller's difference equations, the
  step-invariant (ZOH) transforms worked out by partial fractions, gives the step response and
  the disturbance-step response ``predict.step_responses`` gives, within 1 % of their peaks
  (``docs/baselines.md``, "The roll axis by hand").
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from autopilot.control.pid import DEG_PER_RAD, newton_to_pwm
from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from gcs_tools.frequency import predict as pred
from gcs_tools.frequency.linearise import INPUTS, HoverLoop
from simulator.plant import Plant


# ----------------------------------------------------------------------------- against the code
def _free_run(controller, inputs, period, vehicle, config, observer="none"):
    """The real closed loop at hover in attitude mode, every loop at its own rate: the angles at
    the start of each ``period`` (1 ms steps), ``inputs`` (rows of :data:`INPUTS`) held over each.
    Trimmed as at hover: the vertical velocity PID's integral holds the thrust the firmware's
    thrust base misses."""
    fc = FlightController(vehicle, config, observer=observer, controller=controller)
    plant = Plant(vehicle, 1e-3)
    h = math.sqrt(vehicle.m * vehicle.g / (4 * vehicle.k_f))
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=(h,) * 4)
    fc.reset((h,) * 4)
    law = fc._law
    outer = law if controller == "pid" else law._outer
    hover_pwm = newton_to_pwm(vehicle.m * vehicle.g / 4.0, outer.thrust_map)
    angles, k = [], 0
    for w in inputs:
        sp = Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0), euler_rad=tuple(w[4:7]))
        for i in range(period):
            s = plant.state
            if i == 0:
                angles.append(s[6:9])
            u = fc.step(MeasuredState(k * 1e-3, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                                      tuple(s[9:12])), sp)
            if k == 0:     # after the first step's reinitialisation of every PID
                vz = outer._vel[2]
                vz.integ = (hover_pwm - outer._thrust_base) / (outer._thrust_scale * vz.ki)
                if controller == "pid":
                    law.thrust_pwm = hover_pwm
                else:
                    law._thrust = vehicle.m * vehicle.g
            fc.finish_step()
            plant.step(u, tuple(w[0:4]))
            k += 1
    return np.array(angles)


@pytest.mark.parametrize("controller, observer", [("pid", "none"), ("indi", "none"),
                                                  ("pid", "cdobc")])
def test_the_linear_model_tracks_the_loop_with_every_loop_at_its_rate(controller, observer,
                                                                     vehicle, config):
    """A roll torque of 1e-6 N m, then a pitch and a yaw reference step of 1e-4 rad, 0.8 s: the
    real loop, its 100 Hz loops running, less the same loop undisturbed, is the linear model's
    response within 0.2 % of each angle's peak (measured 4.6e-4 for the PID's roll, 8.6e-4
    with CDOBC, the others below 2e-4): the 100 Hz loops, left out of the model, move no angle
    to first order."""
    loop = HoverLoop(observer, controller=controller)
    system = loop.linearise()
    n = int(round(0.8 / system.dt))
    w = np.zeros((n, len(INPUTS)))
    w[:, INPUTS.index("d_phi")] = 1e-6
    w[n // 4:, INPUTS.index("r_theta")] = 1e-4
    w[n // 2:, INPUTS.index("r_psi")] = -1e-4
    moved = (_free_run(controller, w, loop.period, vehicle, config, observer)
             - _free_run(controller, np.zeros_like(w), loop.period, vehicle, config, observer))
    rows = [system.outputs.index(a) for a in ("phi", "theta", "psi")]
    x, linear = np.zeros(system.a.shape[0]), []
    for wk in w:
        linear.append((system.c @ x + system.d @ wk)[rows])
        x = system.a @ x + system.b @ wk
    peak = np.abs(moved).max(axis=0)
    error = np.abs(moved - np.array(linear)).max(axis=0) / peak
    print(f"{controller}+{observer}: peaks {peak} rad, errors {error} of them")
    assert np.all(peak > 1e-5)
    assert np.all(error < 2e-3)


# ----------------------------------------------------------------------------- margins
@pytest.fixture(scope="module")
def predicted():
    return pred.predict(["none"], ["roll", "pitch", "yaw"], controllers=["pid", "indi"],
                        step_s=2.0)


def test_each_baselines_closed_loop_at_hover_has_the_margins_its_design_gives(predicted):
    """The rows ``gcs analyze predict --controllers pid,indi --observers none --axis all``
    prints (``docs/baselines.md``). The firmware's PID crosses over at 11 Hz with 41 deg of
    phase (its rate loop's P and D on the paper's 50 ms rotor lag) and 10 ms of delay margin;
    INDI at 2.6 Hz with 13 deg: its torque feedback through the rotor model closes an inner
    loop (an integrator, ``1 - H M`` below) that the loop broken at the plant input sees."""
    table = pred.margins_table(predicted)
    for row in ("| pid | roll | 26.1 | -36.2 | 40.9 | 10.99 | 0.736 | 6.71 / 40.4 | 1.47 | 12.4 | "
                "10.3 |",
                "| pid | yaw | 29.8 | -34.2 | 34.1 | 2.56 | 0.602 | 5.39 / 33.5 | 1.90 | 3.1 | "
                "36.9 |",
                "| indi | roll | 12.1 | -5.2 | 12.8 | 2.58 | 0.214 | 1.87 / 12.2 | 4.56 | 2.5 | "
                "13.8 |"):
        assert row in table, table
    pid, indi = predicted["pid"], predicted["indi"]
    assert pid["roll"]["loop"]["freq_hz"][-1] <= 250.0          # the 2 ms loop's Nyquist
    assert indi["roll"]["loop"]["freq_hz"][-1] == pytest.approx(500.0)
    for data in (pid, indi):
        assert data["roll"]["spectral_radius"] < 1.0
        # integral action (the PID's integrals; INDI's torque feedback): no offset
        assert data["roll"]["bandwidths"]["d_to_angle_dc_db"] == float("-inf")
    # INDI's gains are the same on every axis, scaled by the inertia: the same loop
    assert indi["yaw"]["margins"]["phase_deg"] == pytest.approx(
        indi["roll"]["margins"]["phase_deg"], abs=0.05)
    assert pid["pitch"]["margins"]["phase_deg"] == pytest.approx(
        pid["roll"]["margins"]["phase_deg"], abs=0.2)


# ----------------------------------------------------------------------------- by hand
# Polynomials in z as numpy coefficient arrays, highest power first.
def _poly(*factors):
    out = np.array([1.0])
    for f in factors:
        out = np.polymul(out, f)
    return out


Z1 = np.array([1.0, -1.0])          # z - 1


def _plant(vehicle, h):
    """Eqs (2) and (7) of the roll axis at hover, ``I_x p_dot = tau + d``, ``phi_dot = p``
    (eq. 3), ``T tau_dot = tau_c - tau`` (eq. 7's lag on each rotor, linearised, is the same lag
    on the torque eq. 5 makes of them), ``tau_c`` and ``d`` held over ``h``: the step-invariant
    transforms ``(1 - 1/z) Z{G(s)/s}`` by partial fractions. Returns ``a = exp(-h/T)`` and the
    numerators of ``G_phi = N_phi / (I (z-1)^2 (z-a))``, ``G_p = N_p / (I (z-1)(z-a))``; ``d``
    reaches ``p_dot`` without the lag: ``G_phid = h^2 (z+1) / (2 I (z-1)^2)``,
    ``G_pd = h / (I (z-1))``."""
    t = vehicle.t_rot
    a = math.exp(-h / t)
    za = np.array([1.0, -a])
    # G_phi(s)/s = (1/I)(1/s^3 - T/s^2 + T^2/s - T^2/(s + 1/T)), times (z-1)/z and the
    # common denominator (z-1)^2 (z-a); the z^3 terms cancel (T^2 z^3 - T^2 z^3).
    cubic = np.polysub(t * t * _poly(Z1, Z1, za), t * t * _poly(Z1, Z1, Z1))
    n_phi = np.polyadd(np.polysub(h * h / 2.0 * _poly([1.0, 1.0], za), t * h * _poly(Z1, za)),
                       cubic[1:])
    # G_p(s)/s = (1/I)(1/s^2 - T/s + T/(s + 1/T)):  h/(z-1) - T + T (z-1)/(z-a)
    n_p = np.array([h - t * (1.0 - a), t * (1.0 - a) - a * h])
    return a, n_phi, n_p


def _closed(vehicle, h, dc, ur, uphi, up):
    """phi/r and phi/d of the roll axis closed by ``u = (Ur r - Uphi phi - Up p) / Dc``.

    With ``P = I (z-1)^2 (z-a) Dc + Uphi N_phi + Up N_p (z-1)`` (the characteristic polynomial):
    ``phi/r = N_phi Ur / P`` and, from ``phi/d = G_phid - G_phi (U_phi G_phid + U_p G_pd) /
    (1 + L)``, ``phi/d = B / ((z-1) I P)`` with ``B = h^2 (z+1)/2 (I (z-1)(z-a) Dc + Up N_p) -
    h N_phi Up``, which vanishes at z = 1 (``N_p(1) = h (1-a)``, ``N_phi(1) = h^2 (1-a)``), so
    one factor z - 1 divides out exactly."""
    ix = vehicle.ix
    a, n_phi, n_p = _plant(vehicle, h)
    za = np.array([1.0, -a])
    p = np.polyadd(np.polyadd(ix * _poly(Z1, Z1, za, dc), _poly(uphi, n_phi)),
                   _poly(up, n_p, Z1))
    b = np.polysub(h * h / 2.0 * _poly([1.0, 1.0], np.polyadd(ix * _poly(Z1, za, dc),
                                                               _poly(up, n_p))),
                   h * _poly(n_phi, up))
    quotient, rest = np.polydiv(b, Z1)
    assert np.abs(rest).max() < 1e-9 * np.abs(b).max()
    return (np.polymul(n_phi, ur), p), (quotient, ix * p)


def _step(tf, samples: int) -> np.ndarray:
    """The unit-step response of ``num / den`` (in z), from rest: ``lfilter`` reads both in
    powers of 1/z, so the numerator is padded to the denominator's degree."""
    num, den = tf
    num = np.concatenate([np.zeros(len(den) - len(num)), num])
    return lfilter(num, den, np.ones(samples))


def pid_roll_by_hand(vehicle, config):
    """The firmware cascade on the roll axis at 500 Hz (``h`` = 2 ms), in its units
    (``docs/baselines.md``): the attitude PI ``C_a = kp + ki h z/(z-1)`` (deg -> deg/s;
    pid.c's rectangle integral holds the current error), the rate PI on the error
    ``C_r = kp + ki h z/(z-1)`` with the D on the measurement ``D_m = kd (z-1)/(h z)`` (deg/s ->
    "PWM"), the mixer ``m = T +- r/2`` and the thrust map's slope at hover:
    ``tau_c = K r``, ``K = 2 (l/sqrt 2) f'(u_0)`` N m a roll "PWM", times 180/pi for the
    degrees. ``u = K c [C_r C_a (r - phi) - (C_r + D_m) p]`` over ``Dc = h z (z-1)^2``."""
    pid = config["pid"]
    h = 1.0 / pid["rates_hz"]["attitude"]
    kp_a, ki_a, _ = pid["attitude"]["roll"]
    kp_r, ki_r, kd_r = pid["rate"]["roll"]
    tmap = pid["thrust_map"]
    u0 = newton_to_pwm(vehicle.m * vehicle.g / 4.0, tmap)
    slope = 2.0 * tmap["a2"] * u0 + tmap["a1"]                  # N per "PWM", a motor
    k = 2.0 * vehicle.l / math.sqrt(2.0) * slope * DEG_PER_RAD   # N m per rad (or rad/s)
    a_n = np.array([kp_a + ki_a * h, -kp_a])                     # C_a = a_n / (z-1)
    r_n = np.array([kp_r + ki_r * h, -kp_r])                     # C_r = r_n / (z-1)
    dc = h * _poly([1.0, 0.0], Z1, Z1)
    ur = k * h * _poly([1.0, 0.0], r_n, a_n)
    up = k * _poly(np.polyadd(h * _poly([1.0, 0.0], r_n), kd_r * _poly(Z1, Z1)), Z1)
    return _closed(vehicle, h, dc, ur, ur, up), h


def _second_order(wn, zeta, h):
    """The INDI filter ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` and its rate output, ZOH over
    ``h``, as ``(H_n, H_dn, H_den)``: ``H = 1 - (z-1)((z - b cos) + (s/wd) b sin) / H_den``,
    ``H_d = (wn^2/wd) b sin (z-1) / H_den``, ``H_den = z^2 - 2 b cos z + b^2``, ``s = zeta wn``,
    ``wd = wn sqrt(1 - zeta^2)``, ``b = exp(-s h)``, ``cos``, ``sin`` of ``wd h`` (the sampled
    step response ``1 - e^{-st}(cos wd t + s/wd sin wd t)`` and its derivative, times
    (z-1)/z)."""
    sigma, wd = zeta * wn, wn * math.sqrt(1.0 - zeta * zeta)
    b, co, si = math.exp(-sigma * h), math.cos(wd * h), math.sin(wd * h)
    den = np.array([1.0, -2.0 * b * co, b * b])
    h_n = np.polysub(den, np.polymul(Z1, [1.0, -b * co + sigma / wd * b * si]))
    return h_n, Z1 * (wn * wn / wd * b * si), den


def indi_roll_by_hand(vehicle, config):
    """INDI on the roll axis at 1 ms: ``tau_c = tau_f + I (k_r (k_a (r - phi) - Omega_f) -
    Omega_dot_f)`` with ``Omega_f = H p``, ``Omega_dot_f = H_d p`` and ``tau_f = H M tau_c``,
    ``M`` the rotor model's mean torque over the last step (eq. 7, exact):
    ``M = M_n / M_d = ((1 - m)(z - a) + m (1 - a)) / (z (z - a))``, ``m = (T/h)(1 - a)``. So
    ``tau_c = I / (1 - H M) (k_r k_a (r - phi) - (k_r H + H_d) p)``: over
    ``Dc = E = H_den M_d - H_n M_n`` (a root at z = 1: ``1 - H M`` is an integrator),
    ``Ur = Uphi = I k_r k_a H_den M_d``, ``Up = I M_d (k_r H_n + H_dn)``."""
    indi = config["indi"]
    h = 1e-3
    t, ix = vehicle.t_rot, vehicle.ix
    a = math.exp(-h / t)
    m = t / h * (1.0 - a)
    k_a, k_r = indi["k_att"], indi["k_rate"]
    h_n, h_dn, h_den = _second_order(indi["filter_wn_rad_s"], indi["filter_zeta"], h)
    m_n = np.array([1.0 - m, -(1.0 - m) * a + m * (1.0 - a)])
    m_d = np.array([1.0, -a, 0.0])
    e = np.polysub(np.polymul(h_den, m_d), np.polymul(h_n, m_n))
    ur = ix * k_r * k_a * np.polymul(h_den, m_d)
    up = ix * np.polymul(m_d, np.polyadd(k_r * h_n, h_dn))
    return _closed(vehicle, h, e, ur, ur, up), h


@pytest.mark.parametrize("controller, by_hand", [("pid", pid_roll_by_hand),
                                                 ("indi", indi_roll_by_hand)])
def test_the_roll_steps_by_hand_agree_with_the_prediction(controller, by_hand, vehicle, config,
                                                         predicted):
    """A unit roll-reference step and a unit roll-torque step, 2 s: the closed form (above) and
    ``gcs analyze predict --steps 2`` agree within 1 % of each response's peak at every sample
    (measured: 5e-7 of it for the PID, 9e-5 for INDI, whose closed form is a 7th-degree
    polynomial with roots within 6e-3 of z = 1: rounding of its coefficients)."""
    (phi_r, phi_d), h = by_hand(vehicle, config)
    steps = predicted[controller]["roll"]["steps"]
    assert steps["t_s"][1] == pytest.approx(h)
    n = len(steps["t_s"])
    for name, tf in (("r_to_angle", phi_r), ("d_to_angle", phi_d)):
        mine, theirs = _step(tf, n), np.array(steps[name])
        worst = np.abs(mine - theirs).max() / np.abs(mine).max()
        print(f"{controller} {name}: peak {np.abs(mine).max():.6g}, differs by {worst:.2e} of it")
        assert worst < 0.01


def test_the_cli_prints_the_margins_and_the_steps():
    """``gcs analyze predict --controllers pid,indi --observers none --steps 2`` prints the
    rows asserted above and the step responses' table; a length that is not positive is refused
    in one line."""
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    run = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "analyze", "predict",
                          "--controllers", "pid,indi", "--observers", "none", "--steps", "2"],
                         capture_output=True, text=True, timeout=120, cwd=root)
    assert run.returncode == 0, run.stderr
    assert ("| pid | roll | 26.1 | -36.2 | 40.9 | 10.99 | 0.736 | 6.71 / 40.4 | 1.47 | 12.4 | "
            "10.3 |") in run.stdout
    assert "| pid | roll | 1.0585 (0.898) | 1.0368 |" in run.stdout
    assert "| indi | roll | 1.0544 (0.714) | 1.0033 |" in run.stdout
    bad = subprocess.run([sys.executable, "-m", "gcs_tools.cli", "analyze", "predict",
                          "--controllers", "pid", "--observers", "none", "--steps", "0"],
                         capture_output=True, text=True, timeout=120, cwd=root)
    assert bad.returncode == 1 and bad.stderr.startswith("gcs: --steps takes a length in "
                                                         "seconds"), bad.stderr
    assert bad.stderr.count("\n") == 1


# ----------------------------------------------------------------------------- pid + udebc
def test_pid_with_udebc_is_stable_at_hover(vehicle, config):
    """The PID reports its attitude set point's own rate as the tracked attitude's (the
    reference's, as se3 does), so UDEBC's e_dot (eq. 19) is ``r_d_dot - y_dot`` and UDEBC on the
    PID is UDEBC on its set point: the same spectral radius as se3 + udebc over the same 2 ms
    (0.996064, UDEBC's own 22.5 Hz mode). When it reported its attitude PID's rate set point
    (``kp e + ki int e - kd dy/dt``) the loop was unstable: 1.01358 per 2 ms (yaw at 25.9 Hz,
    the yaw PID's D; roll and pitch 1.00205 at 22.5 Hz, the attitude P), and the real loop's
    roll grew from a 1e-5 N m kick to a 1.4e-3 rad limit cycle (``docs/baselines.md``)."""
    pid = HoverLoop("udebc", controller="pid").linearise()
    se3 = HoverLoop("udebc", controller="se3").linearise()
    rho = np.abs(np.linalg.eigvals(pid.a)).max()
    assert rho == pytest.approx(0.996064, abs=2e-6)
    assert rho == pytest.approx(np.abs(np.linalg.eigvals(se3.a)).max() ** 2, rel=1e-6)
    # The real loop, every loop at its rate: a 50 ms kick of 1e-5 N m on each axis dies out.
    w = np.zeros((2000, len(INPUTS)))
    w[:50, 0:3] = 1e-5
    angles = np.abs(_free_run("pid", w, 1, vehicle, config, "udebc"))
    first, last = angles[:500].max(axis=0), angles[-500:].max(axis=0)
    print(f"pid+udebc: peaks {first} rad, over the last 0.5 s {last} rad")
    assert np.all(first > 1e-6) and np.all(last < 0.1 * first)
    # What UDEBC is given: e_dot = r_d_dot - y_dot with the reference's own rate.
    fc = FlightController(vehicle, config, observer="udebc", controller="pid")
    h = math.sqrt(vehicle.m * vehicle.g / (4 * vehicle.k_f))
    fc.reset((h,) * 4)
    sp = Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0), euler_rad=(0.01, -0.02, 0.03),
                  euler_rate_rad_s=(0.1, -0.2, 0.3))
    for k in range(3):
        fc.step(MeasuredState(k * 1e-3, (0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3, (0.0,) * 3), sp)
        fc.finish_step()
        assert fc._sig.e_dot == pytest.approx((0.1, -0.2, 0.3), abs=1e-15)
