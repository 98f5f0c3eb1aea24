"""Fly a scenario through a spawned SITL at --speed max; print the real-time factor and CPU use.

    python benchmarks/sitl_speed.py [--observer cdobc] [--scenario waypoint] [--seed 0]

Measures the whole product path: simulator and autopilot in lockstep over UDP, the ground station
streaming and recording telemetry to MCAP. Prints the real-time factor of the flight (arming to
landing) and of the whole run (start-up included), the wall microseconds per 1 ms step, and the
CPU time per simulated second of the ground station and of the two SITL processes together.
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from gcs_tools.cli import fly_once  # noqa: E402


def _cpu_s(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observer", default="cdobc")
    parser.add_argument("--scenario", default="waypoint")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    gcs0, sitl0 = _cpu_s(resource.RUSAGE_SELF), _cpu_s(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        metrics = fly_once(args.scenario, args.observer, args.seed, "max",
                           os.path.join(tmp, "bench.mcap"), quiet=True)
    gcs_cpu = _cpu_s(resource.RUSAGE_SELF) - gcs0       # includes the metrics afterwards
    sitl_cpu = _cpu_s(resource.RUSAGE_CHILDREN) - sitl0  # simulator + autopilot, start-up too
    sim, wall, flight = metrics["sim_time_s"], metrics["wall_time_s"], metrics["flight_wall_time_s"]
    print(f"{args.scenario} / {args.observer}: {sim:.1f} s simulated; flight {flight:.1f} s wall: "
          f"{sim / flight:.2f}x real time, {flight / sim * 1000:.1f} us per 1 ms step; "
          f"whole run {wall:.1f} s: {sim / wall:.2f}x (completed: {metrics['completed']})")
    print(f"CPU per simulated second: ground station {gcs_cpu / sim * 1000:.1f} ms, "
          f"simulator + autopilot {sitl_cpu / sim * 1000:.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
