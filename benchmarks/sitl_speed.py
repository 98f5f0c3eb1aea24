"""Fly the waypoint scenario through a spawned SITL at --speed max; print the real-time factor.

    python benchmarks/sitl_speed.py [--observer cdobc] [--scenario waypoint] [--autopilot-log]

Measures the whole product path: two processes in lockstep over UDP, the ground station streaming
and recording telemetry. Prints the real-time factor and the wall microseconds per 1 ms step.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from gcs_tools.cli import fly_once  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observer", default="cdobc")
    parser.add_argument("--scenario", default="waypoint")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        metrics = fly_once(args.scenario, args.observer, args.seed, "max",
                           os.path.join(tmp, "bench.mcap"), quiet=True)
    sim, wall = metrics["sim_time_s"], metrics["wall_time_s"]
    print(f"{args.scenario} / {args.observer}: {sim:.1f} s simulated in {wall:.1f} s wall: "
          f"{sim / wall:.2f}x real time, {wall / sim * 1000:.1f} us per 1 ms step "
          f"(completed: {metrics['completed']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
