"""The flight controller: contract, bumpless observer switching, parameters in flight, yaw wrap."""
from __future__ import annotations

import math

import numpy as np
import pytest
from harness import fly, hover_setpoint

from autopilot.control.allocation import Allocator
from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from autopilot.observers.registry import REGISTRY
from autopilot.parameters import ParamError
from simulator.plant import Plant
from simulator.rotors import hover_speed

DIST = (2e-4, -1e-4, 5e-5, 0.0)
NAMES = list(REGISTRY)
PAIRS = [(a, b) for a in NAMES for b in NAMES if a != b]


def _controller(vehicle, config, observer):
    ctrl = FlightController(vehicle, config, observer=observer)
    ctrl.reset((hover_speed(vehicle),) * 4)      # the harness starts in hover
    return ctrl


def _wobble(t):
    """A gentle roll reference, so the body is moving when observers are switched."""
    return Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0),
                    euler_rad=(0.05 * math.sin(2 * t), 0.0, 0.0),
                    euler_rate_rad_s=(0.1 * math.cos(2 * t), 0.0, 0.0),
                    euler_acc_rad_s2=(-0.2 * math.sin(2 * t), 0.0, 0.0))


def _fly_and_act(ctrl, duration, at, action, setpoint=_wobble, dist=DIST):
    """Fly with the harness and call ``action(ctrl)`` just before the step at time ``at``."""
    k_act = round(at / 0.001)
    step = [0]

    def sp(t):
        if step[0] == k_act:
            action(ctrl)
        step[0] += 1
        return setpoint(t)

    return fly(sp, duration, controller=ctrl, dist=lambda t: dist), k_act


def test_hover_outputs(vehicle, config):
    run = fly(hover_setpoint(1.0), 1.0, observer="none")
    assert run.omega_cmd.min() >= vehicle.omega_min
    assert run.omega_cmd.max() <= vehicle.omega_max
    assert run.omega_cmd[-1] == pytest.approx([hover_speed(vehicle)] * 4, rel=1e-6)
    ctrl = FlightController(vehicle, config, observer="none")
    ctrl.step(MeasuredState(0.0, (0.0, 0.0, 1.0)), Setpoint(pos_m=(0.0, 0.0, 1.0), yaw_rad=0.3))
    assert ctrl.thrust_n == pytest.approx(vehicle.m * vehicle.g, rel=1e-9)
    assert ctrl.attitude_target == pytest.approx((0.0, 0.0, 0.3))
    assert ctrl.dist_estimate == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="mode"):
        ctrl.step(MeasuredState(0.0), Setpoint(mode="rate"))


def test_the_observer_choice_is_a_parameter(vehicle, config):
    ctrl = FlightController(vehicle, config)
    assert ctrl.observer_name == "cdobc"                    # observers.yaml default
    ctrl.params.set("DOB_OBSERVER", 4)
    assert ctrl.observer_name == "tddobc"
    ctrl.set_observer("udebc")
    assert ctrl.params.get("DOB_OBSERVER") == 5
    with pytest.raises(ParamError):
        ctrl.set_observer("kalman")
    with pytest.raises(ParamError):
        ctrl.params.set("DOB_OBSERVER", len(REGISTRY))
    assert ctrl.observer_name == "udebc"


@pytest.mark.parametrize("old,new", PAIRS)
def test_switching_in_flight_is_bumpless(old, new, vehicle, config):
    ctrl = _controller(vehicle, config, old)
    at = 6.0 if old == "udebc" else 3.0     # let the UDE's 22 Hz ringing die out first
    run, k = _fly_and_act(ctrl, at + 0.3, at, lambda c: c.set_observer(new))
    assert ctrl.observer_name == new
    steps = np.abs(np.diff(run.omega_cmd, axis=0)).max(axis=1)
    # The scale of the bump avoided: dropping or adding the whole estimate at once.
    alloc = Allocator(vehicle)
    u_z = vehicle.m * vehicle.g
    scale = max(abs(a - b) for a, b in zip(alloc.speeds(u_z, 0.0, 0.0, 0.0),
                                           alloc.speeds(u_z, *DIST[:3])))
    assert scale > 30.0
    assert steps[k - 1] < 0.1                    # command at the switch vs the one before
    if old != "none" and new != "none" and new != "udebc":
        # Estimate inherited: the steps after the switch are as small as those before.
        assert steps[k:k + 50].max() < max(3 * steps[k - 200:k - 1].max(), 0.02)
    elif "none" in (old, new) and new != "udebc":
        # The estimate is handed over by the fade: at most scale * dt / tau per step.
        assert steps[k:k + 50].max() < 1.2 * scale * 0.001 / ctrl.params.get("DOB_BUMP_TAU")


def test_switching_to_none_fades_out(vehicle, config):
    ctrl = _controller(vehicle, config, "cdobc")
    run, _ = _fly_and_act(ctrl, 4.0, 2.0, lambda c: c.set_observer("none"))
    reference = fly(_wobble, 4.0, controller=_controller(vehicle, config, "none"),
                    dist=lambda t: DIST)
    # Ten time constants later the fade is gone and the roll error is backstepping's alone.
    assert abs(ctrl._fade[0]) < 1e-2 * DIST[0]
    assert run.state[-1, 6] - 0.05 * math.sin(2 * 4.0) == pytest.approx(
        reference.state[-1, 6] - 0.05 * math.sin(2 * 4.0), rel=0.05)


def test_a_parameter_change_in_flight_rebuilds_the_observer_bumplessly(vehicle, config):
    ctrl = _controller(vehicle, config, "cdobc")
    before = ctrl._observer

    def change(c):
        c.params.set("CDOB_KP", 0.4)

    run, k = _fly_and_act(ctrl, 4.0, 2.0, change)
    assert ctrl._observer is not before
    assert ctrl.params.get("CDOB_KP") == 0.4
    steps = np.abs(np.diff(run.omega_cmd, axis=0)).max(axis=1)
    assert steps[k - 1:k + 50].max() < 0.05
    assert run.dist_est[-1] == pytest.approx(DIST[:3], rel=0.02)


def test_an_out_of_range_value_is_refused_in_flight(vehicle, config):
    ctrl = _controller(vehicle, config, "eidbc")
    twin = _controller(vehicle, config, "eidbc")
    errors = []

    def attempt(c):
        for name, value in (("BS_PHI_A1", 1000.0), ("EID_TE", 0.0), ("DOB_BUMP_TAU", -1.0)):
            try:
                c.params.set(name, value)
            except ParamError as exc:
                errors.append(exc.reason)

    run, _ = _fly_and_act(ctrl, 1.5, 1.0, attempt)
    reference = fly(_wobble, 1.5, controller=twin, dist=lambda t: DIST)
    assert len(errors) == 3
    assert ctrl.params.get("BS_PHI_A1") == 6.0 and ctrl.params.get("EID_TE") == 100.0
    np.testing.assert_array_equal(run.omega_cmd, reference.omega_cmd)


@pytest.mark.parametrize("name", ["oebdobc", "eidbc", "tddobc"])
def test_yaw_through_pi_does_not_upset_observers_of_the_angle(name, vehicle, config):
    ctrl = _controller(vehicle, config, name)
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1.0), yaw=3.0, omega=(hover_speed(vehicle),) * 4)
    target = 3.0 + 0.4 - 2 * math.pi            # 0.4 rad further, expressed across -pi
    sp = Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0), euler_rad=(0.0, 0.0, target))
    worst, crossed = 0.0, False
    for k in range(2000):
        s = plant.state
        psi = (s[8] + math.pi) % (2 * math.pi) - math.pi     # a sensor reports yaw in [-pi, pi)
        crossed |= psi < 0.0
        meas = MeasuredState(k * 0.001, tuple(s[0:3]), tuple(s[3:6]), (s[6], s[7], psi),
                             tuple(s[9:12]))
        plant.step(ctrl.step(meas, sp))
        worst = max(worst, abs(ctrl.dist_estimate[2]))
    assert crossed
    assert math.cos(plant.state[8] - target) > math.cos(0.01)
    # Without unwrapping, the 2 pi jump would give an estimate of order L 2 pi ~ 1e-2 N m.
    assert worst < 1e-5


def test_attitude_to_position_mode_is_smooth(vehicle, config):
    ctrl = _controller(vehicle, config, "cdobc")

    def setpoint(t):
        if t < 1.0:
            return Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0))
        return hover_setpoint(1.0)

    run = fly(setpoint, 1.5, controller=ctrl)
    steps = np.abs(np.diff(run.omega_cmd, axis=0)).max(axis=1)
    assert steps[990:1010].max() < 0.5


def test_finishing_a_step_after_the_answer_changes_nothing(vehicle, config):
    """finish_step() right after each step (the autopilot calls it once its answer has gone,
    and the observers then advance their state ahead) gives the commands of a controller whose
    observers do all their work in the step, to the bit:
    every observer, switches and parameter changes between steps, position and attitude
    setpoints, a reset in flight."""
    eager = _controller(vehicle, config, "cdobc")
    # Never finished: the rotor model, the observers and the command filters compute everything
    # in the step, nothing prepared.
    lazy = FlightController(vehicle, config, observer="cdobc")
    lazy.reset((hover_speed(vehicle),) * 4)
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=(hover_speed(vehicle),) * 4)
    events = {700: ("DOB_OBSERVER", "eidbc"), 1400: ("EID_TE", 80.0),
              2100: ("DOB_OBSERVER", "udebc"), 2800: ("DOB_OBSERVER", "none"),
              3500: ("DOB_OBSERVER", "tddobc"), 4200: ("DOB_OBSERVER", "oebdobc"),
              4900: "reset", 5600: ("DOB_OBSERVER", "cdobc"), 6300: ("CDOB_KP", 0.25),
              800: ("POS_CF_WN", 15.0), 6700: ("POS_CF_ZETA", 0.8)}
    for k in range(7000):
        event = events.get(k)
        for ctrl in (lazy, eager):
            if event == "reset":
                ctrl.reset(plant.omega)
            elif event is not None and event[0] == "DOB_OBSERVER":
                ctrl.set_observer(event[1])
            elif event is not None:
                ctrl.params.set(*event)
        s = plant.state
        meas = MeasuredState(k * 0.001, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                             tuple(s[9:12]))
        sp = hover_setpoint(1.0 + 0.2 * (k > 1000)) if k % 3000 < 1500 else _wobble(k * 0.001)
        cmd = lazy.step(meas, sp)
        assert eager.step(meas, sp) == cmd, k
        assert lazy.dist_estimate == eager.dist_estimate, k
        eager.finish_step()
        plant.step(cmd, (2e-4 * math.sin(k * 0.003), -1e-4, 5e-5, 0.0))
    assert eager.observer_name == lazy.observer_name == "cdobc"
    assert abs(eager.dist_estimate[0]) > 1e-5          # it flew, estimating
