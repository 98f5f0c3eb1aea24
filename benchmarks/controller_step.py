"""Time one FlightController.step per observer, in CPython, on this machine.

The controller runs inside the autopilot daemon at 1 kHz in lockstep with the simulator, so a
step must stay well under 1 ms; the target is 40 us. The states replayed are those of a real
closed-loop flight (hover under a roll disturbance, position mode), recorded first with the
in-process harness, so every branch a flight takes is exercised.

Run: ``python benchmarks/controller_step.py [--steps N]``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from autopilot.config import load_controller, load_vehicle  # noqa: E402
from autopilot.flight_controller import FlightController, MeasuredState, Setpoint  # noqa: E402
from autopilot.observers.base import REGISTRY  # noqa: E402
from simulator.plant import Plant  # noqa: E402
from simulator.rotors import hover_speed  # noqa: E402


def record(vehicle, config, steps: int):
    """States of a position-mode hover at 1 m with a 1e-4 N m roll torque from 0.5 s."""
    ctrl = FlightController(vehicle, config, observer="cdobc")
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=(hover_speed(vehicle),) * 4)
    sp = Setpoint(mode="position", pos_m=(0.2, -0.1, 1.0), yaw_rad=0.1)
    states = []
    for k in range(steps):
        s = plant.state
        meas = MeasuredState(k * 0.001, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                             tuple(s[9:12]))
        states.append(meas)
        plant.step(ctrl.step(meas, sp), (1e-4 if k >= 500 else 0.0, 0.0, 0.0, 0.0))
    return states, sp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    vehicle, config = load_vehicle(), load_controller()
    states, sp = record(vehicle, config, args.steps)
    for name in REGISTRY:
        ctrl = FlightController(vehicle, config, observer=name)
        best = float("inf")
        for _ in range(3):
            ctrl.reset()
            start = time.perf_counter()
            for meas in states:
                ctrl.step(meas, sp)
            best = min(best, (time.perf_counter() - start) / len(states))
        print(f"{name:8s} {best * 1e6:6.1f} us per step (best of 3 x {len(states)} steps)")


if __name__ == "__main__":
    main()
