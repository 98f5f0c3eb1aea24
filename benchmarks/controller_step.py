"""Time one FlightController.step per observer, in CPython, on this machine.

The controller runs inside the autopilot daemon at 1 kHz in lockstep with the simulator, so a
step must stay well under 1 ms; the target is 40 us. The states replayed are those of a real
closed-loop flight (hover under a roll disturbance, position mode), recorded first with the
in-process harness, so every branch a flight takes is exercised.

The machine may be shared, so a run is timed in chunks of ``CHUNK`` steps and each chunk's best
time over the repeats is kept (:func:`best_time`): a chunk is short enough that most repeats of
it run undisturbed.

``--controller NAME`` (issue 25: a baseline's step must cost no more than backstepping with
CDOBC): NAME (with ``--observer``, default ``none``) and backstepping with CDOBC are timed
interleaved, chunk by chunk (:func:`best_times`), so a load that comes and goes on a shared
machine falls on both alike. Both replay the same recorded states (backstepping+CDOBC's flight):
the baseline is not closed around them, which changes what its integrators hold, not the work of
a step.

Run: ``python benchmarks/controller_step.py [--steps N] [--repeat N] [--controller NAME
[--observer NAME]]``.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from autopilot.flight_controller import FlightController, MeasuredState, Setpoint  # noqa: E402
from autopilot.observers.registry import REGISTRY  # noqa: E402
from autopilot.parameters import ParamError  # noqa: E402
from dobc_sitl_shared.config import load_controller, load_vehicle  # noqa: E402
from dobc_sitl_shared.controllers import CONTROLLERS  # noqa: E402
from simulator.plant import Plant  # noqa: E402
from simulator.rotors import hover_speed  # noqa: E402

CHUNK = 250


def best_time(run, items, repeat: int, reset=lambda: None) -> float:
    """Best time per item, us: ``run(chunk)`` over consecutive chunks of ``items``, ``repeat`` times.

    Each chunk keeps its best time over the repeats; ``reset()`` precedes each repeat, so a
    stateful ``run`` replays the same sequence every time.
    """
    chunks = [items[i:i + CHUNK] for i in range(0, len(items), CHUNK)]
    best = [float("inf")] * len(chunks)
    for _ in range(repeat):
        reset()
        for i, chunk in enumerate(chunks):
            start = time.perf_counter()
            run(chunk)
            best[i] = min(best[i], time.perf_counter() - start)
    return sum(best) / len(items) * 1e6


def best_times(runs, items, repeat: int, resets) -> list[float]:
    """:func:`best_time` of several ``runs`` at once, interleaved: in each repeat every run is
    reset, then each chunk is timed for every run in turn before the next chunk."""
    chunks = [items[i:i + CHUNK] for i in range(0, len(items), CHUNK)]
    best = [[float("inf")] * len(chunks) for _ in runs]
    for _ in range(repeat):
        for reset in resets:
            reset()
        for i, chunk in enumerate(chunks):
            for j, run in enumerate(runs):
                start = time.perf_counter()
                run(chunk)
                best[j][i] = min(best[j][i], time.perf_counter() - start)
    return [sum(b) / len(items) * 1e6 for b in best]


def record(vehicle, config, steps: int):
    """A position-mode hover at 1 m with a 1e-4 N m roll torque from 0.5 s.

    Returns the setpoint and, per step, the controller's input, the plant state it came from,
    and the plant's inputs (rotor commands, disturbance), so ``plant_step.py`` can replay it.
    """
    ctrl = FlightController(vehicle, config, observer="cdobc")
    plant = Plant(vehicle)
    plant.reset(pos_enu=(0.0, 0.0, 1.0), omega=(hover_speed(vehicle),) * 4)
    sp = Setpoint(mode="position", pos_m=(0.2, -0.1, 1.0), yaw_rad=0.1)
    steps_taken = []
    for k in range(steps):
        s = plant.state
        meas = MeasuredState(k * 0.001, tuple(s[0:3]), tuple(s[3:6]), tuple(s[6:9]),
                             tuple(s[9:12]))
        cmd = ctrl.step(meas, sp)
        dist = (1e-4 if k >= 500 else 0.0, 0.0, 0.0, 0.0)
        steps_taken.append((meas, s, cmd, dist))
        plant.step(cmd, dist)
    return steps_taken, sp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--controller", choices=CONTROLLERS,
                        help="time this controller against backstepping with CDOBC, interleaved "
                             "(default: backstepping with each observer, one after the other)")
    parser.add_argument("--observer", choices=tuple(REGISTRY), default="none",
                        help="the observer on --controller (default none)")
    args = parser.parse_args()
    if args.steps < 1 or args.repeat < 1:
        parser.error("--steps and --repeat must be at least 1")
    vehicle, config = load_vehicle(), load_controller()
    flight, sp = record(vehicle, config, args.steps)
    states = [meas for meas, _, _, _ in flight]
    if args.controller is not None:
        try:
            pair = [FlightController(vehicle, config, observer=args.observer,
                                     controller=args.controller),
                    FlightController(vehicle, config, observer="cdobc")]
        except ParamError as exc:
            parser.error(exc.reason)

        def runner(ctrl):
            def run(chunk, step=ctrl.step):
                for meas in chunk:
                    step(meas, sp)
            return run

        mine, reference = best_times([runner(c) for c in pair], states, args.repeat,
                                     [c.reset for c in pair])
        label = args.controller + ("" if args.observer == "none" else f"+{args.observer}")
        print(f"{label:18s} {mine:6.1f} us per step\nbackstepping+cdobc {reference:6.1f} us per "
              f"step\nratio {mine / reference:.3f} (best of {args.repeat} x {len(states)} steps, "
              "interleaved)")
        return
    for name in REGISTRY:
        ctrl = FlightController(vehicle, config, observer=name)

        def run(chunk, step=ctrl.step):
            for meas in chunk:
                step(meas, sp)

        best = best_time(run, states, args.repeat, ctrl.reset)
        print(f"{name:8s} {best:6.1f} us per step (best of {args.repeat} x {len(states)} steps)")

if __name__ == "__main__":
    main()
