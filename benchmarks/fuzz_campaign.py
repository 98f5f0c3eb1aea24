"""Flood every socket of the autopilot with seeded garbage during a flight; print the figures.

    python benchmarks/fuzz_campaign.py [--rate 10000] [--seed 1] [--flights 1]

Flies the hop mission of tests/test_sitl_robustness.py (take-off to 0.6 m, hold, land; seed 5)
once without fuzz and ``--flights`` times while tests/fuzz_frames.py sends ``--rate`` datagrams a
second to each of the autopilot's three sockets (its two ground-station ports and its HIL
socket). Prints, per fuzzed flight: datagrams sent (by kind), received by the autopilot, rejected
as malformed, accepted (parsed, then ignored: for someone else) and lost before the autopilot
read them (the kernel's socket buffer, under a flood); the heartbeat's rate and longest gap (wall
time, its clock); and whether the truth equals the flight without fuzz to the last digit.
"""
from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

import numpy as np  # noqa: E402
from test_sitl_fuzz import fuzzing  # noqa: E402
from test_sitl_robustness import _hop  # noqa: E402


def _autopilot_counts(logdir: Path) -> dict:
    text = (logdir / "autopilot-1.txt").read_text()
    m = re.search(r"qgc (\d+) \((\d+)\), api (\d+) \((\d+)\); HIL not from the simulator (\d+)", text)
    if not m:
        raise SystemExit(f"no final counts in the autopilot's output:\n{text[-2000:]}")
    qgc, qgc_bad, api, api_bad, hil = map(int, m.groups())
    return {"qgc": (qgc, qgc_bad), "api": (api, api_bad), "hil": (hil, hil)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=10000.0, help="datagrams/s to each socket")
    parser.add_argument("--seed", type=int, default=1, help="seed of the fuzz")
    parser.add_argument("--flights", type=int, default=1, help="fuzzed flights (seeds seed..)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        clean, _ = _hop(tmp / "clean")
        print(f"flight without fuzz: {len(clean)} truth rows")
        for k in range(args.flights):
            seed = args.seed + k
            out = {}
            logdir = tmp / f"fuzzed-{k}"
            fuzzed, _ = _hop(logdir, during=lambda s, g: fuzzing(s, g, out, args.rate, seed))
            report, beats = out["report"], np.array(out["beats"])
            seen = _autopilot_counts(logdir)
            print(f"\nfuzzed flight {k + 1} (seed {seed}): {report['total']} datagrams in "
                  f"{report['seconds']:.1f} s of wall time ({report['total'] / report['seconds']:.0f}/s)")
            kinds = {}
            for per_target in report["sent"]:
                for kind, n in per_target.items():
                    kinds[kind] = kinds.get(kind, 0) + n
            print("  sent by kind: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
            for (name, (got, bad)), sent in zip(seen.items(), (sum(s.values()) for s in report["sent"])):
                print(f"  {name:4s} sent {sent:7d}  received {got:7d}  rejected {bad:7d}  "
                      f"accepted (ignored) {got - bad:6d}  lost in the socket buffer {max(0, sent - got):6d}")
            if report["not_sent"]:
                print(f"  not sent (the fuzzer's own buffer full): {report['not_sent']}")
            gaps = np.diff(beats)
            span = beats[-1] - beats[0]
            print(f"  heartbeat: {len(beats)} in {span:.1f} s of wall time, longest gap {gaps.max():.2f} s")
            common = sorted(set(fuzzed) & set(clean))
            same = np.array_equal(np.array([fuzzed[t] for t in common]),
                                  np.array([clean[t] for t in common]))
            print(f"  truth identical to the flight without fuzz: {'yes' if same else 'NO'} "
                  f"({len(common)} of {len(clean)} rows compared)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
