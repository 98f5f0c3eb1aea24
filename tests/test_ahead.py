"""Work done ahead of the next update (``autopilot/ahead.py``) changes no result, to the bit.

Every component that opts in (the rotor model, every observer, the command filter, and the flight
controller that prepares them) is run twice on the same inputs: once prepared after each step
with the inputs its next update will get, once never prepared. The two must give the same bits
(signs of zeros included), also when a preparation is for other inputs than the update gets, when
the state is reset, set (``start_from``, ``hold``) or read between the preparation and the update,
and when the flight controller switches observers or changes a parameter between steps.
"""
from __future__ import annotations

import math
import random
import struct

import pytest

from autopilot.ahead import Ahead
from autopilot.control.allocation import Allocator
from autopilot.control.command_filter import CommandFilter
from autopilot.control.rotor_model import RotorModel
from autopilot.flight_controller import FlightController, MeasuredState, Setpoint
from autopilot.observers.base import AttitudeSignals
from autopilot.observers.registry import REGISTRY
from simulator.plant import Plant
from simulator.rotors import hover_speed

DT = 0.001
NAMES = list(REGISTRY)
# A parameter of each observer to change in flight (TDDOBC has none, nor has "none": a gain of
# backstepping, which they correct, and one of an inactive observer, which builds and discards it).
PARAM = {"cdobc": ("CDOB_KP", 0.25), "oebdobc": ("OEB_PHI_KP", 0.25), "eidbc": ("EID_TE", 80.0),
         "tddobc": ("BS_PHI_A1", 5.0), "udebc": ("UDE_PHI_K", 12.0), "none": ("CDOB_KP", 0.25)}


def _bits(values) -> bytes:
    values = list(values)
    return struct.pack(f"{len(values)}d", *values)


def _signal_sequence(steps: int, seed: int):
    """Attitude signals of a wobbling body: fresh tuples each step, as the flight controller
    gives them."""
    rng = random.Random(seed)
    out = []
    for k in range(steps):
        t = k * DT
        sig = AttitudeSignals()
        sig.y = (0.05 * math.sin(3 * t), -0.03 * math.cos(2 * t), 0.5 * t)
        sig.y_dot = (0.15 * math.cos(3 * t), 0.06 * math.sin(2 * t), 0.5)
        sig.u_applied = tuple(1e-3 * rng.uniform(-1.0, 1.0) for _ in range(3))
        sig.e = tuple(1e-2 * rng.uniform(-1.0, 1.0) for _ in range(3))
        sig.e_dot = tuple(1e-1 * rng.uniform(-1.0, 1.0) for _ in range(3))
        sig.rd_ddot = (0.0, -0.0, 0.1 * math.sin(t))
        out.append(sig)
    return out


@pytest.mark.parametrize("name", NAMES)
def test_an_observer_prepared_gives_the_estimates_of_one_not(name, vehicle, config):
    params = FlightController(vehicle, config).params
    eager, lazy = REGISTRY[name](vehicle, params, DT), REGISTRY[name](vehicle, params, DT)
    signals = _signal_sequence(1200, seed=1)
    for k, sig in enumerate(signals):
        if k == 400:                       # reset between a preparation and the update
            eager.reset()
            lazy.reset()
        if k == 800:                       # a bumpless start between them
            for obs in (eager, lazy):
                assert obs.start_from(sig, (1e-4, -2e-4, 3e-5)) is not None
        d = lazy.update(sig)
        assert _bits(eager.update(sig)) == _bits(d), k
        nxt = signals[k + 1].u_applied if k + 1 < len(signals) else (0.0, 0.0, 0.0)
        if k % 7 == 3:
            eager.prepare(tuple(-u for u in nxt))    # for another torque: thrown away
        elif k % 7 == 5:
            eager.prepare(tuple(nxt))                # equal values, another object: recomputed
        else:
            eager.prepare(nxt)
            if k % 11 == 0:
                eager.prepare(nxt)                   # twice: the same part
    assert name == "none" or any(abs(x) > 1e-6 for x in d)     # it estimated something


def test_the_command_filter_prepared_gives_the_references_of_one_not():
    eager, lazy = CommandFilter(20.0, 1.0, DT), CommandFilter(20.0, 1.0, DT)
    rng = random.Random(2)
    for k in range(3000):
        u = 0.1 * math.sin(k * 0.004) + 1e-3 * rng.uniform(-1.0, 1.0)
        if k % 500 == 250:                 # held elsewhere between a preparation and the step
            eager.hold(u, 0.5)
            lazy.hold(u, 0.5)
        if k % 300 == 100:                 # the state read between them (a parameter change)
            assert _bits(eager.state) == _bits(lazy.state), k
        assert _bits(eager.step(u)) == _bits(lazy.step(u)), k
        eager.prepare()
        if k % 13 == 0:
            eager.prepare()
    assert _bits(eager.state) == _bits(lazy.state)


def test_the_rotor_model_prepared_gives_the_torques_of_one_not(vehicle):
    allocator = Allocator(vehicle)
    eager, lazy = RotorModel(vehicle, allocator, DT), RotorModel(vehicle, allocator, DT)
    hover = hover_speed(vehicle)
    rng = random.Random(3)
    commands = [[hover * rng.uniform(0.5, 1.5) for _ in range(4)] for _ in range(500)]
    for k, cmd in enumerate(commands):
        if k == 250:                       # reset between a preparation and the update
            eager.prepare(cmd)
            eager.reset((hover,) * 4)
            lazy.reset((hover,) * 4)
        if k % 5 == 2:
            eager.prepare(list(cmd))       # equal, another object: recomputed
        elif k % 5 != 4:
            eager.prepare(cmd)
        assert _bits(eager.advance(cmd)) == _bits(lazy.advance(cmd)), k
        assert _bits(eager.omega) == _bits(lazy.omega), k


@pytest.mark.parametrize("name", NAMES)
def test_finished_and_unfinished_flight_controllers_agree(name, vehicle, config):
    """Each observer in turn: a flight with finish_step after every step gives the bits of one
    without, through a change of the observer's parameter, a command-filter retune, a switch
    to the next observer and back, and both setpoint modes."""
    hover = (hover_speed(vehicle),) * 4
    eager = FlightController(vehicle, config, observer=name)
    lazy = FlightController(vehicle, config, observer=name)
    for ctrl in (eager, lazy):
        ctrl.reset(hover)
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=hover)
    other = NAMES[(NAMES.index(name) + 1) % len(NAMES)]
    events = {300: PARAM[name], 500: ("POS_CF_WN", 15.0),
              700: ("DOB_OBSERVER", other), 1000: ("DOB_OBSERVER", name)}
    for k in range(1500):
        event = events.get(k)
        for ctrl in (eager, lazy):
            if event is not None and event[0] == "DOB_OBSERVER":
                ctrl.set_observer(event[1])
            elif event is not None:
                ctrl.params.set(*event)
        s = plant.state
        meas = MeasuredState(k * DT, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                             tuple(s[9:12]))
        if 1200 <= k < 1350:
            sp = Setpoint(mode="attitude", pos_m=(0.0, 0.0, 1.0),
                          euler_rad=(0.02 * math.sin(k * 0.01), 0.0, 0.1))
        else:
            sp = Setpoint(mode="position", pos_m=(0.2 * (k > 100), -0.1, 1.0), yaw_rad=0.1)
        cmd = lazy.step(meas, sp)
        assert _bits(eager.step(meas, sp)) == _bits(cmd), k
        assert _bits(eager.dist_estimate) == _bits(lazy.dist_estimate), k
        eager.finish_step()
        plant.step(cmd, (2e-4 * math.sin(k * 0.003), -1e-4, 5e-5, 0.0))
    assert eager.observer_name == lazy.observer_name == name


def test_a_component_that_does_not_opt_in_needs_nothing():
    """The default part is none: prepare keeps nothing and take computes nothing."""
    class Plain(Ahead):
        pass

    plain = Plain()
    assert plain.prepare((1.0,)) is None
    assert plain.take((1.0,)) is None
