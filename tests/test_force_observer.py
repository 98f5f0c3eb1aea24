"""The translational disturbance observer (autopilot/observers/force_observer.py, issue 23): its
estimate of a force step against the continuous design, of a constant wind's drag through the real
plant (simulator/aerodynamics.py, wind.py) with the flight controller in one process; the steady
position error it removes; its parameters and their refusals.
"""
import math

import numpy as np
import pytest
from harness import fly, hover_setpoint
from scipy import signal

from autopilot.core_types import MeasuredState
from autopilot.flight_controller import FlightController
from autopilot.observers.force_observer import ForceObserver, horizontal_thrust
from autopilot.parameters import ParamError
from dobc_sitl_shared.config import check_aerodynamics, check_wind, load_controller
from dobc_sitl_shared.controllers import CONTROLLERS
from simulator.wind import DisturbanceAndWind, Wind

DRAG_ONLY = check_aerodynamics({"rotor_drag": True}, "test")
WIND_M_S = 3.0


def controller(vehicle, enable: int, observer: str = "cdobc") -> FlightController:
    fc = FlightController(vehicle, load_controller(), observer=observer)
    fc.params.set("FOBS_ENABLE", enable)
    return fc


def test_a_force_step_on_the_double_integrator_follows_q(vehicle):
    """On eq. (1)'s x axis alone (m x_ddot = F + d, integrated exactly over each 1 ms step with F
    held), a 0.02 N step of d gives an estimate that follows Q(s)'s continuous step response
    (K_d s + K_p) / (m s^2 + K_d s + K_p) within 0.2 % of the step, and settles on it."""
    fc = controller(vehicle, 1)
    m, kp, kd = vehicle.m, fc.params.get("FOBS_KP"), fc.params.get("FOBS_KD")
    obs = ForceObserver(m, fc.params, 0.001)
    dt, n, d, force = 0.001, 12000, 0.02, 0.003
    x, v = 0.0, 0.0
    est = []
    for _ in range(n):
        est.append(obs.update((v, 0.0), (force, 0.0))[0])
        a = (force + d) / m
        x, v = x + v * dt + 0.5 * a * dt * dt, v + a * dt
    t = np.arange(n) * dt
    _, q_step = signal.step(([kd, kp], [m, kd, kp]), T=t)
    assert np.max(np.abs(np.array(est) - d * q_step)) < 2e-3 * d
    assert est[-1] == pytest.approx(d, rel=1e-3)


def drag_at_rest(vehicle, run) -> float:
    """The rotor drag along the wind (N) on the vehicle at rest at the run's end, tilted by its
    pitch theta, with its rotor speeds: 4 Omega W (k_d cos^2 theta + k_z sin^2 theta) (the body's
    airspeed is -W along the wind; tests/test_aerodynamics.py's balance)."""
    theta = run.state[-1, 7]
    c, s = math.cos(theta), math.sin(theta)
    return float(np.sum(run.omega[-1]) * WIND_M_S * (vehicle.k_d * c * c + vehicle.k_z * s * s))


@pytest.fixture(scope="module")
def windy_hovers(vehicle):
    """Holding (0, 0, 1) for 16 s in a steady 3 m/s wind from the West, plant with rotor drag,
    CDOBC on the attitude: without and with the force observer."""
    runs = {}
    for enable in (0, 1):
        wind = Wind(check_wind({"mean_enu_m_s": [WIND_M_S, 0.0, 0.0]}, "test", DRAG_ONLY),
                    0.001, 0)
        fc = controller(vehicle, enable)
        run = fly(hover_setpoint(1.0), 16.0, controller=fc, aerodynamics=DRAG_ONLY,
                  dist=DisturbanceAndWind(lambda t: (0.0, 0.0, 0.0, 0.0), wind))
        runs[enable] = (run, fc)
    return runs


def test_the_estimate_converges_to_a_constant_winds_drag_force(vehicle, windy_hovers):
    """After 16 s the estimate East is the drag of the plant's aerodynamics (0.0254 N: 9 % of
    the weight's 0.27 N) within 5 % (the issue's bound; it is within 0.1 %), and North zero."""
    run, fc = windy_hovers[1]
    drag = drag_at_rest(vehicle, run)
    assert drag == pytest.approx(0.0254, rel=2e-3)
    d_x, d_y = fc.force_estimate
    assert d_x == pytest.approx(drag, rel=0.05)
    assert d_x == pytest.approx(drag, rel=1e-3)
    assert abs(d_y) < 1e-9


def test_with_the_observer_on_the_steady_position_error_in_wind_falls(vehicle, windy_hovers):
    """Without the force observer the vehicle sits downwind by drag / (m K_p K_v) = 0.30 m (no
    integral action in eqs 25, 26); with it the offset after 16 s is below 3 mm, a hundredth (it
    settles at 1.1 mm: eq. 24 commands theta_d = cos(theta) a / g where the force needs
    tan(theta) = a / g, a 0.4 % gain error at 5.3 deg that the observer, which estimates forces
    and not the actuator's gain, leaves to the position loop)."""
    off, _ = windy_hovers[0]
    on, _ = windy_hovers[1]
    drag = drag_at_rest(vehicle, off)
    predicted = drag / (vehicle.m * 1.0 * 3.0)
    # (0.4 % more: eq. 24's small-angle inverse of the tangent at a 5.3 deg tilt)
    assert off.state[-1, 0] == pytest.approx(predicted, rel=1e-2)
    assert off.state[-1, 0] > 0.29
    assert abs(on.state[-1, 0]) < 3e-3
    assert abs(on.state[-1, 0]) < off.state[-1, 0] / 100.0
    # Both level across the wind and tilted into it by the same balance angle.
    assert on.state[-1, 7] == pytest.approx(off.state[-1, 7], abs=1e-4)


def test_off_by_default_and_nothing_runs(vehicle):
    fc = FlightController(vehicle, load_controller())
    assert fc.params.get("FOBS_ENABLE") == 0 and fc._fobs is None
    assert fc.force_estimate == (0.0, 0.0)


def test_bad_values_are_refused_with_the_parameter(vehicle):
    fc = controller(vehicle, 0)
    with pytest.raises(ParamError, match="FOBS_ENABLE"):
        fc.params.set("FOBS_ENABLE", 2)
    with pytest.raises(ParamError, match="FOBS_KP"):
        fc.params.set("FOBS_KP", -1.0)
    with pytest.raises(ParamError, match="FOBS_KD"):
        fc.params.set("FOBS_KD", float("nan"))
    assert fc._fobs is None


def test_new_gains_in_flight_continue_from_the_estimate(vehicle, windy_hovers):
    """Changing FOBS_KD while flying keeps the estimate (no jump in the compensation);
    switching FOBS_ENABLE off drops it."""
    run, fc = windy_hovers[1]
    before = fc.force_estimate
    s = run.state[-1]
    meas = MeasuredState(16.0, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]), tuple(s[9:12]))
    fc.params.set("FOBS_KD", 0.2)
    fc.step(meas, hover_setpoint(1.0))
    assert fc.force_estimate[0] == pytest.approx(before[0], rel=1e-3)
    fc.params.set("FOBS_ENABLE", 0)
    assert fc._fobs is None and fc.force_estimate == (0.0, 0.0)


def test_horizontal_thrust_is_eq_1():
    """Pitch 0.1 rad, yaw 90 deg: the thrust leans North (x_ddot from c_psi s_theta c_phi ...)."""
    fx, fy = horizontal_thrust(0.0, 0.1, math.pi / 2, 2.0)
    assert fx == pytest.approx(0.0, abs=1e-15) and fy == pytest.approx(2.0 * math.sin(0.1))
    fx, fy = horizontal_thrust(0.1, 0.0, 0.0, 2.0)     # roll right: thrust to -y (South)
    assert fx == pytest.approx(0.0) and fy == pytest.approx(-2.0 * math.sin(0.1))


# -- the position loop's margins (gcs_tools/frequency/position.py) against hand calculations ---

def hand_loops(kp_pos=1.0, kv=3.0, wn_cf=20.0, zeta_cf=1.0, m=0.028, fobs_kp=0.028,
               fobs_kd=0.056):
    """By hand, continuous: the position law C(s) = K_v (K_p + s) on -x (eqs 25, 26), the command
    filter's lag T(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2) standing for the whole attitude loop, the
    double integrator 1 / s^2 of eq. (1); with the force observer (d_hat / m = Q (s v - u), u the
    thrust's acceleration, which the loop returns) L = T (C / s^2 + Q) / (1 - T Q)."""
    def parts(f):
        s = 2j * np.pi * np.atleast_1d(np.asarray(f, float))
        c = kv * (kp_pos + s)
        t = wn_cf ** 2 / (s * s + 2 * zeta_cf * wn_cf * s + wn_cf ** 2)
        q = (fobs_kd * s + fobs_kp) / (m * s * s + fobs_kd * s + fobs_kp)
        return s, c, t, q

    def off(f):
        s, c, t, _ = parts(f)
        return t * c / (s * s)

    def on(f):
        s, c, t, q = parts(f)
        return t * (c / (s * s) + q) / (1.0 - t * q)
    return off, on, parts


@pytest.fixture(scope="module")
def predicted():
    from gcs_tools.frequency.position import position_margins
    return position_margins(("cdobc",), ("x",))["cdobc"]


def test_predicted_position_margins_without_the_force_observer_are_the_hand_ones(predicted):
    """Without: the offset per unit acceleration disturbance is 1 / (K_p K_v) = -9.54 dB; with the
    command filter for the attitude loop the hand crossover is 0.490 Hz and the phase margin
    atan(w_c / K_p) - 2 atan(w_c / 20) = 54.5 deg; the linearised loop (the attitude loop's gain
    1.035 at 0.5 Hz with its rotor lag) says 0.506 Hz and 56.2 deg."""
    from gcs_tools.frequency.lti import margins
    off, _, _ = hand_loops()
    hand = margins(off, None, 500.0).as_dict()
    assert hand["crossover_hz"] == pytest.approx(0.4903, abs=1e-3)
    assert hand["phase_deg"] == pytest.approx(54.50, abs=0.05)
    m = predicted["off"]["x"]
    assert m["d_to_pos_dc_db"] == pytest.approx(20 * math.log10(1.0 / 3.0), abs=0.01)
    assert m["crossover_hz"] == pytest.approx(hand["crossover_hz"], rel=0.05)
    assert m["phase_deg"] == pytest.approx(hand["phase_deg"], abs=3.0)
    assert 9.0 < m["gain_db"] < 13.0 and m["gain_low_db"] == -math.inf


def test_predicted_position_margins_with_the_force_observer_are_the_hand_formula(predicted):
    """With: no steady offset (the estimate's steady gain is 1: integral action) and the loop is
    T (C / s^2 + Q) / (1 - T Q), with T the attitude path read off the loop without the observer
    (T = L_off s^2 / C): the linearised loop and this formula agree within 1 % from 0.02 to 3 Hz,
    and so do their margins (phase 42.8 deg against 56.2 without; the thrust gain may rise 8.3 dB
    and fall 11.3 dB: a conditionally stable loop). With the command filter for T, all by hand:
    42.5 deg and -11.2 dB (its rise, 18.4 dB, misses the attitude loop's resonance near 2 Hz)."""
    from gcs_tools.frequency.lti import loop_from_injection, margins
    from gcs_tools.frequency.position import closed_loop
    off_loop, _ = loop_from_injection(closed_loop("cdobc", False).channel("u_x", "w_x"))
    on_loop, _ = loop_from_injection(closed_loop("cdobc", True).channel("u_x", "w_x"))
    _, _, parts = hand_loops()

    def formula(f):
        s, c, _, q = parts(f)
        t = off_loop(f) * s * s / c
        return t * (c / (s * s) + q) / (1.0 - t * q)
    f = np.geomspace(0.02, 3.0, 200)
    assert np.max(np.abs(formula(f) / on_loop(f) - 1.0)) < 0.01
    hand = margins(formula, None, 500.0).as_dict()
    m = predicted["on"]["x"]
    assert m["d_to_pos_dc_db"] == -math.inf and m["d_to_dhat_dc"] == pytest.approx(1.0, abs=1e-6)
    assert m["phase_deg"] == pytest.approx(hand["phase_deg"], abs=0.5)
    assert m["phase_deg"] == pytest.approx(42.8, abs=0.5)
    assert m["crossover_hz"] == pytest.approx(hand["crossover_hz"], rel=0.01)
    assert m["gain_db"] == pytest.approx(hand["gain_db"], abs=0.1)
    assert m["gain_low_db"] == pytest.approx(hand["gain_low_db"], abs=0.1)
    assert m["phase_deg"] < predicted["off"]["x"]["phase_deg"] - 10.0
    # All by hand (the command filter for the attitude loop): 42.5 deg, down -11.2 dB.
    _, on, _ = hand_loops()
    by_hand = margins(on, None, 500.0).as_dict()
    assert m["phase_deg"] == pytest.approx(by_hand["phase_deg"], abs=1.0)
    assert m["gain_low_db"] == pytest.approx(by_hand["gain_low_db"], abs=0.5)


def test_the_force_observer_is_refused_with_another_controller(vehicle):
    """It compensates eqs (24) to (26) only: with CTRL_TYPE se3 FOBS_ENABLE 1 is refused, and
    with it on CTRL_TYPE se3 is, each naming what to set first; nothing changes."""
    fc = FlightController(vehicle, load_controller(), observer="none", controller="se3")
    with pytest.raises(ParamError, match="set CTRL_TYPE 0"):
        fc.params.set("FOBS_ENABLE", 1)
    assert fc.params.get("FOBS_ENABLE") == 0 and fc._fobs is None
    fc = controller(vehicle, 1, observer="none")
    with pytest.raises(ParamError, match="set FOBS_ENABLE 0 first"):
        fc.params.set("CTRL_TYPE", CONTROLLERS.index("se3"))
    assert fc.params.get("CTRL_TYPE") == 0 and fc._fobs is not None


def test_the_estimate_is_logged_in_dist_est_after_the_torques():
    """DIST_EST carries [d_phi, d_theta, d_psi] (N m) then the force estimate [d_x, d_y] (N),
    at the indices dobc_sitl_shared/arrays.py names; the rest zero."""
    from fake_vehicle import FakeVehicle
    from pymavlink.dialects.v20 import common as mavlink

    from autopilot.services.telemetry import MessageBuilders
    from dobc_sitl_shared.arrays import DIST_EST, DIST_EST_FORCE
    vehicle = FakeVehicle()
    msg = MessageBuilders(vehicle, (1, 2, 3), uid=42).builders()[
        mavlink.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY](5000)
    data = list(msg.data)
    assert data[DIST_EST] == pytest.approx(vehicle.dist_estimate(), rel=1e-6)
    assert data[DIST_EST_FORCE] == pytest.approx(vehicle.force_estimate(), rel=1e-6)
    assert DIST_EST_FORCE.start == DIST_EST.stop and not any(data[DIST_EST_FORCE.stop:])


# -- the campaign factor -------------------------------------------------------------------------

def test_the_force_observer_factor_sets_fobs_enable(tmp_path):
    """factors.force_observer: [off, on] (YAML's false, true) flies each cell with FOBS_ENABLE 0
    and 1 (set before arming); a value not a switch, and on with another controller, refuse the
    SPEC on load, naming the key."""
    from dobc_sitl_shared.config import ConfigError
    from gcs_tools.campaign.spec import expand, load_spec
    spec = tmp_path / "c.yaml"
    spec.write_text("scenarios: [short]\nobservers: [none, cdobc]\nseeds: 1\n"
                    "factors:\n  force_observer: [off, on]\n")
    tasks = expand(load_spec(spec))
    assert sorted((t.observer, t.params["FOBS_ENABLE"]) for t in tasks) == [
        ("cdobc", 0), ("cdobc", 1), ("none", 0), ("none", 1)]
    assert all(t.params["FOBS_ENABLE"] == t.factors["force_observer"] for t in tasks)
    spec.write_text("scenarios: [short]\nobservers: [cdobc]\nseeds: 1\n"
                    "factors:\n  force_observer: [1]\n")
    with pytest.raises(ConfigError, match=r"force_observer\[0\]: must be false or true"):
        load_spec(spec)
    spec.write_text("scenarios: [short]\nobservers: [none]\nseeds: 1\ncontrollers: [se3]\n"
                    "factors:\n  force_observer: [on]\n")
    with pytest.raises(ConfigError, match="controller se3 cannot fly it on"):
        load_spec(spec)


def test_gcs_analyze_predict_position_prints_the_table_and_json(capsys, predicted):
    """``gcs analyze predict --position --observers cdobc --json``: the table's rows for off and on
    per axis, then the JSON with the same margins as the module's."""
    import json

    from gcs_tools.cli import main
    assert main(["analyze", "predict", "--position", "--observers", "cdobc", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    rows = [line for line in lines if line.startswith("| cdobc")]
    assert [r.split("|")[2].strip() + r.split("|")[3].strip() for r in rows] == [
        "offx", "offy", "onx", "ony"]
    data = json.loads(lines[-1])
    assert data["cdobc"]["on"]["x"]["phase_deg"] == pytest.approx(predicted["on"]["x"]["phase_deg"])
    assert data["cdobc"]["on"]["x"]["d_to_pos_dc_db"] is None        # -inf, as JSON null
    assert main(["analyze", "predict", "--position", "--freqs", "1,2"]) == 1
    assert "--axis and --freqs do not apply" in capsys.readouterr().err
