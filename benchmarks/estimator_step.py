"""Time the estimators' per-step calls in CPython, on this machine.

The estimator runs in the autopilot's 1 ms lockstep step: ``imu()`` every step (the EKF's
prediction every tenth, the complementary filter's every fourth), ``position()`` when a mocap
sample arrives (every tenth step) and ``state()`` every step. The inputs replayed are those of a
real closed-loop flight (``controller_step.record``: hover under a roll disturbance, position
mode) with the IMU synthesised from its true rates and rotor thrust (MPU-9250 noise, a constant
gyro bias) and mocap at 100 Hz with 10 ms of latency, after one calibration at rest; every
repeat starts from a copy of the calibrated estimator, so it replays the same sequence.

Reported per estimator, each the best of ``--repeat`` over 250-step chunks
(``controller_step.best_time``): the whole step (``imu`` + ``position`` when due + ``state``,
then ``finish_step`` as the daemon calls it once its answer has gone), and the share of each
call, from runs with ``imu`` only and with ``imu`` + ``position``; and of the whole step, the part
before the answer (the lockstep's critical path) and ``finish_step``'s after it, per step and on
the tenth steps (those with a prediction and a mocap update), from perf_counter around each call.

Run: ``python benchmarks/estimator_step.py [--steps N] [--repeat N]``.
"""
from __future__ import annotations

import argparse
import copy
import math
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from controller_step import CHUNK, best_time, record  # noqa: E402

from autopilot.estimation import REGISTRY, create  # noqa: E402
from autopilot.estimation import config as est_config  # noqa: E402
from dobc_sitl_shared import frames  # noqa: E402
from dobc_sitl_shared.config import load_controller, load_vehicle  # noqa: E402

GYRO_SIGMA = math.radians(0.01) * math.sqrt(500.0)
ACCEL_SIGMA = 300e-6 * 9.80665 * math.sqrt(500.0)
BIAS = (0.026, -0.035, 0.014)
LATENCY_STEPS = 10


def sensor_steps(vehicle, flight, rest_steps: int = 1100, seed: int = 0):
    """Per step ``(t, gyro_frd, accel_frd, mocap or None)``: ``rest_steps`` standing still,
    then the recorded flight; ``mocap`` is ``(t_measured, pos_ned)``, 10 ms late."""
    rng = random.Random(seed)
    rows = []
    truth = [((0.0, 0.0, 0.0), (0.0, 0.0, vehicle.g), (0.0, 0.0, 0.0))] * rest_steps
    for _, s, _, _ in flight:
        thrust = vehicle.k_f * sum(w * w for w in s[12:16])
        truth.append((tuple(s[9:12]), (0.0, 0.0, thrust / vehicle.m), tuple(s[0:3])))
    for k, (rates, force, pos) in enumerate(truth):
        gyro = tuple(r + b + rng.gauss(0.0, GYRO_SIGMA) for r, b in zip(rates, BIAS))
        accel = tuple(f + rng.gauss(0.0, ACCEL_SIGMA) for f in force)
        mocap = None
        if k >= LATENCY_STEPS and (k - LATENCY_STEPS) % 10 == 0:
            p = truth[k - LATENCY_STEPS][2]
            mocap = ((k - LATENCY_STEPS) * 0.001,
                     frames.enu_to_ned(*(c + rng.gauss(0.0, 0.01) for c in p)))
        rows.append((k * 0.001, frames.flu_to_frd(*gyro), frames.flu_to_frd(*accel), mocap))
    return rows[:rest_steps], rows[rest_steps:]


def answer_split(est, steps, repeat: int, fresh) -> tuple[float, float, float, float]:
    """Best per-chunk times (us per step) of the part of the whole step before the answer and
    of ``finish_step`` after it, over all steps and over the tenth steps alone."""
    clock = time.perf_counter
    chunks = [steps[i:i + CHUNK] for i in range(0, len(steps), CHUNK)]
    best = [[math.inf] * 4 for _ in chunks]
    for _ in range(repeat):
        fresh()
        e = est[0]
        imu, position, state, finish = e.imu, e.position, e.state, e.finish_step
        for i, chunk in enumerate(chunks):
            sums = [0.0] * 4
            for t, gyro, accel, mocap in chunk:
                t0 = clock()
                if mocap:
                    position(*mocap)
                imu(t, gyro, accel)
                state(t)
                t1 = clock()
                finish()
                t2 = clock()
                sums[0] += t1 - t0
                sums[1] += t2 - t1
                if mocap:
                    sums[2] += t1 - t0
                    sums[3] += t2 - t1
            best[i] = [min(b, x) for b, x in zip(best[i], sums)]
    n, tenth = len(steps), sum(1 for row in steps if row[3])
    before, after, before10, after10 = (sum(b[j] for b in best) * 1e6 for j in range(4))
    return before / n, after / n, before10 / tenth, after10 / tenth


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    vehicle, config = load_vehicle(), est_config.load()
    flight, _ = record(vehicle, load_controller(), args.steps)
    rest, steps = sensor_steps(vehicle, flight)
    for name in REGISTRY:
        prepared = create(name, config, vehicle.g)
        for t, gyro, accel, mocap in rest:
            prepared.imu(t, gyro, accel)
            if mocap:
                prepared.position(*mocap)
        holder = [prepared]

        def fresh(holder=holder, prepared=prepared):
            holder[0] = copy.deepcopy(prepared)

        def imu_only(chunk, holder=holder):
            imu = holder[0].imu
            for t, gyro, accel, _ in chunk:
                imu(t, gyro, accel)

        def imu_position(chunk, holder=holder):
            est = holder[0]
            imu, position = est.imu, est.position
            for t, gyro, accel, mocap in chunk:
                imu(t, gyro, accel)
                if mocap:
                    position(*mocap)

        def whole_step(chunk, holder=holder):
            est = holder[0]
            imu, position, state, finish = est.imu, est.position, est.state, est.finish_step
            for t, gyro, accel, mocap in chunk:
                imu(t, gyro, accel)
                if mocap:
                    position(*mocap)
                state(t)
                finish()

        a = best_time(imu_only, steps, args.repeat, fresh)
        b = best_time(imu_position, steps, args.repeat, fresh)
        c = best_time(whole_step, steps, args.repeat, fresh)
        print(f"{name:13s} step {c:5.1f} us = imu {a:4.1f} + position {b - a:4.1f} (per step; "
              f"{(b - a) * 10:5.1f} per call) + state {c - b:4.1f}  "
              f"(best of {args.repeat} x {len(steps)} steps)")
        before, after, before10, after10 = answer_split(holder, steps, args.repeat, fresh)
        print(f"{'':13s} before the answer {before:5.1f} us a step ({before10:5.1f} on a tenth "
              f"step), after it {after:4.1f} ({after10:5.1f})")


if __name__ == "__main__":
    main()
