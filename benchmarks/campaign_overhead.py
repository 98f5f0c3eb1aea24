"""A campaign's cost per flight against bare ``gcs fly --spawn`` flights, and its fixed cost.

    python benchmarks/campaign_overhead.py [--scenario short] [--flights 4] [--workers 1]

Flies ``--flights`` flights of the scenario (observer none, seeds 0..N-1) one after another as
``gcs fly --spawn`` processes (what a user would run by hand, process start-up included), then
the same flights as a campaign on a LocalCluster of ``--workers`` workers, and prints:

- the bare flights' mean wall time per flight;
- the campaign's wall time per flight (its whole wall time less its fixed cost, divided by the
  flights and multiplied by the workers: the cost of one flight on one worker);
- the fixed cost: from the call to the cluster being ready (LocalCluster start), plus writing
  the table and the report.

With one worker the two per-flight numbers compare directly (the issue asks for within 20 %).
This machine's speed drifts, and other work on it slows flights by large factors: run it on an
idle machine, and read several runs.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from gcs_tools.campaign import run_campaign  # noqa: E402

__all__ = ["main"]


def main(argv=None) -> int:
    """Run the comparison and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="short")
    parser.add_argument("--flights", type=int, default=4)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        bare = []
        for seed in range(args.flights):
            t0 = time.monotonic()
            subprocess.run([sys.executable, "-m", "gcs_tools.cli", "fly", args.scenario, "--spawn",
                            "--observer", "none", "--seed", str(seed), "--quiet", "--json",
                            "--log", os.path.join(tmp, f"bare-{seed}.mcap")],
                           check=True, stdout=subprocess.DEVNULL)
            bare.append(time.monotonic() - t0)
        spec = Path(tmp) / "bench.yaml"
        spec.write_text(f"name: bench\nscenarios: [{args.scenario}]\nobservers: [none]\n"
                        f"seeds: {args.flights}\nkeep_logs: none\n")
        lines = []

        class Capture:
            def write(self, text):
                lines.append((time.monotonic(), text))

            def flush(self):
                pass

            def isatty(self):
                return False

        t0 = time.monotonic()
        run_campaign(spec, Path(tmp) / "out", workers=args.workers, stream=Capture(),
                     report=False)
        t_end = time.monotonic()
        ready = next(t for t, text in lines if "flights on" in text)
        first_row = next(t for t, text in lines if text.startswith("[1/"))
        last_row = max(t for t, text in lines if text.startswith("["))
    per_bare = sum(bare) / len(bare)
    flying = last_row - ready
    per_campaign = flying / args.flights * args.workers
    print(f"bare gcs fly --spawn: {per_bare:.2f} s per flight ({', '.join(f'{b:.1f}' for b in bare)})")
    print(f"campaign on {args.workers} worker(s): {per_campaign:.2f} s per flight per worker "
          f"({per_campaign / per_bare - 1:+.0%} against bare)")
    print(f"campaign fixed cost: {ready - t0:.2f} s to a ready cluster, "
          f"{t_end - last_row:.2f} s after the last flight (table, shutdown); first row after "
          f"{first_row - ready:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
