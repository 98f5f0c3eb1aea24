"""Fly a scenario through a spawned SITL at --speed max; print the real-time factor and CPU use.

    python benchmarks/sitl_speed.py [--observer cdobc] [--scenario waypoint] [--seed 0] [--runs 1]

Measures the whole product path: simulator and autopilot in lockstep over UDP, the ground station
streaming and recording telemetry to MCAP. Prints the real-time factor of the flight (arming to
landing) and of the whole run (start-up included), the wall microseconds per 1 ms step, and the
CPU time per simulated second of the ground station and of the two SITL processes together.

This machine's speed drifts by tens of percent over minutes: compare two trees by running them
in turn (old, new, old, new), several runs each, and read the medians (``--runs N``).

The flight is timed from the log: the STATUSTEXTs "Armed" and "Landed: disarmed" carry the
simulation time (log time) and the ground station's wall clock when they arrived (publish time),
so start-up and the mission upload before arming do not count.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from mcap.reader import make_reader  # noqa: E402

from gcs_tools.run_flight import fly_once  # noqa: E402


def _flight_span(log_path: str) -> tuple[float, float]:
    """(simulated s, wall s) from the "Armed" to the "Landed: disarmed" STATUSTEXT of a log."""
    marks = {}
    with open(log_path, "rb") as f:
        for _, _, msg in make_reader(f).iter_messages(topics=["/mavlink/STATUSTEXT"]):
            text = json.loads(msg.data)["text"]
            if text in ("Armed", "Landed: disarmed") and text not in marks:
                marks[text] = (msg.log_time * 1e-9, msg.publish_time * 1e-9)
    (sim0, wall0), (sim1, wall1) = marks["Armed"], marks["Landed: disarmed"]
    return sim1 - sim0, wall1 - wall0


def _cpu_s(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def _run(args) -> float:
    """One flight; prints its line and returns its real-time factor."""
    gcs0, sitl0 = _cpu_s(resource.RUSAGE_SELF), _cpu_s(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "bench.mcap")
        metrics = fly_once(args.scenario, args.observer, args.seed, "max", log, quiet=True)
        sim_flight, flight = _flight_span(log)
    gcs_cpu = _cpu_s(resource.RUSAGE_SELF) - gcs0       # includes the metrics afterwards
    sitl_cpu = _cpu_s(resource.RUSAGE_CHILDREN) - sitl0  # simulator + autopilot, start-up too
    sim, wall = metrics["sim_time_s"], metrics["wall_time_s"]
    print(f"{args.scenario} / {args.observer}: flight {sim_flight:.1f} s simulated in "
          f"{flight:.2f} s wall: {sim_flight / flight:.2f}x real time, "
          f"{flight / sim_flight * 1000:.1f} us per 1 ms step; whole run {sim:.1f} s simulated in "
          f"{wall:.1f} s: {sim / wall:.2f}x (completed: {metrics['completed']})")
    print(f"CPU per simulated second: ground station {gcs_cpu / sim * 1000:.1f} ms, "
          f"simulator + autopilot {sitl_cpu / sim * 1000:.1f} ms", flush=True)
    return sim_flight / flight


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observer", default="cdobc")
    parser.add_argument("--scenario", default="waypoint")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", type=int, default=1, help="flights in a row (default 1)")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    factors = [_run(args) for _ in range(args.runs)]
    if args.runs > 1:
        print(f"{args.runs} runs: {min(factors):.2f}-{max(factors):.2f}x real time in flight, "
              f"median {statistics.median(factors):.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
