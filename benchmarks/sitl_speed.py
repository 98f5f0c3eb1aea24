"""Fly a scenario through a spawned SITL at --speed max; print the real-time factor and CPU use.

    python benchmarks/sitl_speed.py [--observer cdobc] [--scenario waypoint] [--seed 0] [--runs 1]
                                    [--against waypoint-wind | --sensing imu [--estimator ekf]]

Measures the whole product path: simulator and autopilot in lockstep over UDP, the ground station
streaming and recording telemetry to MCAP. Prints the real-time factor of the flight (arming to
landing) and of the whole run (start-up included), the wall microseconds per 1 ms step, and the
CPU time per simulated second of the ground station and of the two SITL processes together.

This machine's speed drifts by tens of percent over minutes: compare two trees by running them
in turn (old, new, old, new), several runs each, and read the medians (``--runs N``). Two
scenarios of one tree are compared the same way by ``--against OTHER``: N pairs, each order in
turn (A B, B A, ...), and the ratio of the wall time per simulated step (and of the SITL's CPU
time per simulated second) of OTHER to the scenario's, pair by pair and as medians.
``--sensing RUNG`` (and ``--estimator NAME``) makes OTHER the scenario itself on that sensing
rung with that estimator (the keys ``sensing`` and ``estimator`` set in a copy of its YAML), so
``--scenario short --sensing imu --estimator ekf --runs 5`` alternates the paper rung's flight
and the imu rung's with the EKF (issue 22's speed target).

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

from dobc_sitl_shared.config import ConfigError, load_scenario, load_yaml  # noqa: E402
from dobc_sitl_shared.estimators import ESTIMATORS  # noqa: E402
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


def _run(args, scenario: str | None = None) -> tuple[float, float]:
    """One flight of ``scenario`` (default ``args.scenario``); prints its lines and returns its
    real-time factor and the SITL's CPU seconds per simulated second."""
    scenario = scenario or args.scenario
    gcs0, sitl0 = _cpu_s(resource.RUSAGE_SELF), _cpu_s(resource.RUSAGE_CHILDREN)
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "bench.mcap")
        metrics = fly_once(scenario, args.observer, args.seed, "max", log, quiet=True)
        sim_flight, flight = _flight_span(log)
    gcs_cpu = _cpu_s(resource.RUSAGE_SELF) - gcs0       # includes the metrics afterwards
    sitl_cpu = _cpu_s(resource.RUSAGE_CHILDREN) - sitl0  # simulator + autopilot, start-up too
    sim, wall = metrics["sim_time_s"], metrics["wall_time_s"]
    print(f"{scenario} / {args.observer}: flight {sim_flight:.1f} s simulated in "
          f"{flight:.2f} s wall: {sim_flight / flight:.2f}x real time, "
          f"{flight / sim_flight * 1000:.1f} us per 1 ms step; whole run {sim:.1f} s simulated in "
          f"{wall:.1f} s: {sim / wall:.2f}x (completed: {metrics['completed']})")
    print(f"CPU per simulated second: ground station {gcs_cpu / sim * 1000:.1f} ms, "
          f"simulator + autopilot {sitl_cpu / sim * 1000:.1f} ms", flush=True)
    return sim_flight / flight, sitl_cpu / sim


def _variant(scenario: str, sensing: str, estimator: str | None, folder: str) -> str:
    """A copy of ``scenario``'s YAML in ``folder`` with ``sensing`` (and ``estimator``) set; its
    path. The copy is loaded once, so a rung that cannot fly the estimator is refused here."""
    import yaml

    base = load_scenario(scenario)
    data = load_yaml(base.path)
    data["sensing"] = sensing
    if estimator is not None:
        data["estimator"] = estimator
    else:
        data.pop("estimator", None)     # the rung's default
    data["name"] = f"{base.name}-{sensing}" + (f"-{estimator}" if estimator else "")
    path = os.path.join(folder, f"{data['name']}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    load_scenario(path)
    return path


def _against(args) -> None:
    """``--runs`` interleaved pairs of the scenario and ``--against``; the ratios, other / one."""
    walls, cpus, loads = [], [], []
    for i in range(args.runs):
        order = (args.scenario, args.against) if i % 2 == 0 else (args.against, args.scenario)
        result = {name: _run(args, name) for name in order}
        (rtf_a, cpu_a), (rtf_b, cpu_b) = result[args.scenario], result[args.against]
        walls.append(rtf_a / rtf_b)
        cpus.append(cpu_b / cpu_a)
        loads.append(os.getloadavg()[0])
        print(f"pair {i + 1}: {args.against} / {args.scenario}, wall per simulated step "
              f"{walls[-1]:.3f}, SITL CPU per simulated second {cpus[-1]:.3f} (load average "
              f"{loads[-1]:.1f})", flush=True)
    print(f"{args.runs} pairs: wall per step ratio median {statistics.median(walls):.3f} "
          f"({min(walls):.3f}-{max(walls):.3f}), CPU ratio median {statistics.median(cpus):.3f} "
          f"({min(cpus):.3f}-{max(cpus):.3f}); load average {min(loads):.1f} to "
          f"{max(loads):.1f} (this machine has {os.cpu_count()} cores: above that the lockstep's "
          f"waits block and the ratios follow the load)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--observer", default="cdobc")
    parser.add_argument("--scenario", default="waypoint")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", type=int, default=1,
                        help="flights in a row, or pairs with --against (default 1)")
    parser.add_argument("--against", metavar="SCENARIO",
                        help="fly this scenario in turn with --scenario and print the ratios")
    parser.add_argument("--sensing", choices=("paper", "imu"),
                        help="fly --scenario in turn with itself on this sensing rung (a copy "
                             "of its YAML with 'sensing' set) and print the ratios; not with "
                             "--against")
    parser.add_argument("--estimator", choices=ESTIMATORS,
                        help="with --sensing: the estimator of that flight (default: the "
                             "rung's, ekf on imu)")
    args = parser.parse_args()
    if args.runs < 1:
        parser.error("--runs must be at least 1")
    if args.estimator and not args.sensing:
        parser.error("--estimator needs --sensing")
    if args.sensing and args.against:
        parser.error("--sensing and --against both name the other flight: give one")
    if args.sensing:
        with tempfile.TemporaryDirectory() as folder:
            try:
                args.against = _variant(args.scenario, args.sensing, args.estimator, folder)
            except ConfigError as error:
                parser.error(str(error))
            _against(args)
        return 0
    if args.against:
        _against(args)
        return 0
    factors = [_run(args)[0] for _ in range(args.runs)]
    if args.runs > 1:
        print(f"{args.runs} runs: {min(factors):.2f}-{max(factors):.2f}x real time in flight, "
              f"median {statistics.median(factors):.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
