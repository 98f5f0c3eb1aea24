"""What watching a flight live costs it: ``gcs fly --spawn`` with and without ``--live``, interleaved.

    python benchmarks/live_overhead.py [--scenario PATH|NAME] [--pairs 4] [--live-rate HZ]
                                       [--topics layout|all] [--no-client]
    python benchmarks/live_overhead.py --scene

Flies ``--pairs`` pairs of ``gcs fly SCENARIO --spawn --json --quiet`` processes, one plain and
one with ``--live 127.0.0.1:PORT`` watched by a Foxglove WebSocket client (tests/foxglove_client.py)
subscribed to the topics the shipped layout shows (``--topics all``: the MAVLink topics too;
``--no-client``: nobody connects), alternating which goes first from pair to pair. Prints each
flight's ``wall_time_s`` (first heartbeat wait to the end), ``flight_wall_time_s`` (arming to the
end), the three processes' CPU time, the ground station's own (read from /proc until it exits;
the lockstep pair spins while it waits, so theirs grows with the wall time) and the messages the
client got; then the medians, the ratios live / plain of the medians and the median of the pairs'
ratios. The two flights of a pair must have the same metrics (watching does not touch the flight).

Speed on this machine drifts by tens of percent over minutes and with the other work on it: only
ratios measured side by side in one run mean anything.

``--scene`` flies nothing: it replays a recorded flight's messages (``--log FILE``, default a fresh
``gcs fly short`` log) through the 3D scene (gcs_tools/scene3d.py) and through the recorder alone,
and prints the cost of each per message and per simulated second (best of 5).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))

__all__ = ["main"]

TIMES = ("wall_time_s", "flight_wall_time_s", "cpu_s", "gcs_cpu_s")
_NOT_FLIGHT = {*TIMES, "sim_time_s", "window_s", "log", "messages"}


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _own_cpu_s(pid: int) -> float | None:
    """A live process's own CPU time (utime + stime, not its children's), from /proc."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rpartition(")")[2].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


LAYOUT_TOPICS = {"/tf", "/figures", "/scene/vehicle", "/scene/flown", "/scene/reference"}


def _fly(scenario: str, live: bool, client: bool, rate_hz: float, topics: str) -> dict:
    from foxglove_client import ClientThread
    cmd = [sys.executable, "-m", "gcs_tools.cli", "fly", scenario, "--spawn", "--json", "--quiet"]
    watcher = None
    if live:
        port = _free_port()
        cmd += ["--live", f"127.0.0.1:{port}", "--live-rate", str(rate_hz)]
        if client:
            wanted = set(LAYOUT_TOPICS)
            if topics == "all":
                wanted |= {"/mavlink/" + n for n in (
                    "ATTITUDE", "DEBUG_FLOAT_ARRAY", "HEARTBEAT", "ACTUATOR_OUTPUT_STATUS",
                    "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "LOCAL_POSITION_NED",
                    "SIM_STATE")}
            watcher = ClientThread(f"ws://127.0.0.1:{port}", wanted, wall_timeout_s=1800.0)
    cpu0 = _children_cpu_s()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    if watcher is not None:
        watcher.start()
    # The ground station's own CPU (its SITL's excluded), read until it exits: the lockstep pair
    # spins while it waits, so the total grows with the wall time whatever the ground station does.
    gcs_cpu = 0.0
    while proc.poll() is None:
        gcs_cpu = _own_cpu_s(proc.pid) or gcs_cpu
        time.sleep(0.1)
    out, err = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {err[-2000:]}")
    metrics = json.loads(out.strip().splitlines()[-1])
    metrics["cpu_s"] = _children_cpu_s() - cpu0
    metrics["gcs_cpu_s"] = gcs_cpu
    metrics["messages"] = None if watcher is None else len(watcher.result_or_raise(60.0)["messages"])
    return metrics


def _flights(args) -> None:
    runs = {"plain": [], "live": []}
    for pair in range(args.pairs):
        order = ("plain", "live") if pair % 2 == 0 else ("live", "plain")
        got = {}
        for kind in order:
            got[kind] = _fly(args.scenario, kind == "live", not args.no_client, args.live_rate,
                             args.topics)
            m = got[kind]
            print(f"pair {pair} {kind:5s} wall {m['wall_time_s']:7.2f} s  flight "
                  f"{m['flight_wall_time_s']:7.2f} s  cpu {m['cpu_s']:7.2f} s  ground station "
                  f"cpu {m['gcs_cpu_s']:6.2f} s  client messages {m['messages']}", flush=True)
        same = {k: v for k, v in got["plain"].items() if k not in _NOT_FLIGHT} == \
            {k: v for k, v in got["live"].items() if k not in _NOT_FLIGHT}
        if not same:
            print(f"pair {pair}: the metrics differ with --live", flush=True)
        for kind in runs:
            runs[kind].append(got[kind])
    for key in TIMES:
        plain = [m[key] for m in runs["plain"]]
        live = [m[key] for m in runs["live"]]
        ratios = [b / a for a, b in zip(plain, live)]
        print(f"{key:19s} median plain {statistics.median(plain):7.2f}  live "
              f"{statistics.median(live):7.2f}  ratio of medians "
              f"{statistics.median(live) / statistics.median(plain):.3f}  median of ratios "
              f"{statistics.median(ratios):.3f}  ratios {', '.join(f'{r:.2f}' for r in ratios)}")


def _scene(args) -> None:
    import base64

    from mcap.reader import make_reader
    from pymavlink.dialects.v20 import common as mavlink

    from dobc_sitl_shared.config import load_scenario
    from dobc_sitl_shared.recorder import Recorder
    from gcs_tools.scene3d import FlightScene

    log = args.log
    tmp = tempfile.mkdtemp(prefix="live-overhead-")
    if log is None:
        log = os.path.join(tmp, "short.mcap")
        subprocess.run([sys.executable, "-m", "gcs_tools.cli", "fly", "short", "--spawn",
                        "--quiet", "--log", log], cwd=ROOT, check=True, capture_output=True)
    mav = mavlink.MAVLink(None)
    mav.robust_parsing = True
    msgs = []
    with open(log, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic.startswith("/mavlink/"):
                raw = base64.b64decode(json.loads(message.data)["_raw"])
                msgs.append((message.log_time, mav.parse_buffer(raw)[0]))
    sim_s = (msgs[-1][0] - msgs[0][0]) * 1e-9
    truths = sum(1 for _, m in msgs if m.get_type() == "DEBUG_FLOAT_ARRAY" and m.array_id == 1)
    best = {}
    for _ in range(5):
        for with_scene in (False, True):
            recorder = Recorder(os.path.join(tmp, "replay.mcap"))
            if with_scene:
                recorder.taps.append(FlightScene(recorder, load_scenario("short")))
            start = time.perf_counter()
            for log_time, msg in msgs:
                recorder.record(msg, log_time_ns=log_time)
            elapsed = time.perf_counter() - start
            recorder.finish()
            best[with_scene] = min(best.get(with_scene, elapsed), elapsed)
    scene = best[True] - best[False]
    print(f"{len(msgs)} MAVLink messages, {truths} TRUTH, {sim_s:.1f} s of simulation time")
    print(f"recorder alone   {best[False] * 1e6 / len(msgs):6.1f} us a message, "
          f"{best[False] * 1e3 / sim_s:6.2f} ms a simulated second")
    print(f"scene added      {scene * 1e6 / truths:6.1f} us a TRUTH, "
          f"{scene * 1e3 / sim_s:6.2f} ms a simulated second")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="short")
    parser.add_argument("--pairs", type=int, default=4)
    parser.add_argument("--no-client", action="store_true")
    parser.add_argument("--live-rate", type=float, default=50.0)
    parser.add_argument("--topics", choices=("layout", "all"), default="layout")
    parser.add_argument("--scene", action="store_true")
    parser.add_argument("--log")
    args = parser.parse_args(argv)
    if args.scene:
        _scene(args)
    else:
        _flights(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
