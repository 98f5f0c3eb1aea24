"""End to end: a flight under seeded fuzz on every socket of the autopilot is the flight without.

During the hop mission (``test_sitl_robustness._hop``) ``tests/fuzz_frames.py`` sends random
bytes, truncated frames, bad CRCs, MAVLink 1 frames, unknown message ids and other systems'
messages to both ground-station ports and the HIL socket of the autopilot. Lockstep makes the
flight a function of the states and answers only, so its truth must equal the flight without fuzz
to the last digit; the autopilot counts exactly the malformed datagrams the fuzz held; the
heartbeat keeps its 1 Hz of wall time (the heartbeat's clock, as in PX4).
"""
import json
import random
import re
import subprocess
import sys
import time
from contextlib import contextmanager

import numpy as np
from fuzz_frames import datagrams
from sitl import ROOT
from test_sitl_robustness import _hop

from dobc_sitl_shared.hil_codec import parse_datagram

SEED = 3
RATE = 1000         # datagrams a second to each of the three sockets
POOL = 2000
MIN_WALL_S = 6.0    # fuzz at least this long (wall time), the heartbeats' count


def _malformed(pool, n: int) -> int:
    """How many of the first ``n`` datagrams sent from ``pool`` (cyclically) hold no message."""
    bad = [not parse_datagram(data) for _, data in pool]
    return sum(bad) * (n // len(pool)) + sum(bad[:n % len(pool)])


@contextmanager
def fuzzing(sitl, gcs, out, rate=RATE, seed=SEED):
    """The fuzz process on the autopilot's three sockets (``rate`` datagrams/s each); its report
    and the heartbeats' wall times into ``out``."""
    host, hil_port = sitl.autopilot_hil_address()
    targets = [f"127.0.0.1:{sitl.autopilot_gcs_port}", f"127.0.0.1:{14580 + sitl.instance}",
               f"{host}:{hil_port}:hil"]
    beats = []
    clock = time.monotonic

    def on_message(msg):
        if msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
            beats.append(clock())

    gcs.link.listeners.append(on_message)
    proc = subprocess.Popen([sys.executable, "tests/fuzz_frames.py", "--rate", str(rate),
                             "--seconds", "600", "--seed", str(seed),
                             *[a for t in targets for a in ("--target", t)]],
                            cwd=ROOT, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "fuzzing"
    start = clock()
    try:
        yield
    finally:
        # The heartbeat is paced in wall time: fuzz long enough to count it, however fast the
        # flight went (the SITL goes on, disarmed, after it).
        while clock() < start + MIN_WALL_S:
            gcs.pump(0.1)
        proc.terminate()
        report = json.loads(proc.communicate(timeout=30)[0].strip().splitlines()[-1])
        gcs.pump(0.5)         # the autopilot reads what is still queued for it
        gcs.link.listeners.remove(on_message)
        out.update(report=report, beats=beats)


def test_fuzz_on_every_socket_changes_nothing(tmp_path):
    fuzz = {}
    fuzzed, counts = _hop(tmp_path / "fuzzed", during=lambda s, g: fuzzing(s, g, fuzz))
    autopilot_log = (tmp_path / "fuzzed" / "autopilot-1.txt").read_text()
    clean, _ = _hop(tmp_path / "clean")
    report = fuzz["report"]
    sent = [sum(per_kind.values()) for per_kind in report["sent"]]
    print(f"fuzz: {report['total']} datagrams in {report['seconds']} s to {report['targets']}: "
          + ", ".join(f"{k} {v}" for k, v in sorted(report["sent"][0].items())))
    assert report["not_sent"] == 0 and min(sent) > 500
    # The autopilot saw every datagram, and exactly the malformed ones of the pools were rejected.
    m = re.search(r"qgc (\d+) \((\d+)\), api (\d+) \((\d+)\); HIL not from the simulator (\d+)",
                  autopilot_log)
    assert m, autopilot_log[-2000:]
    qgc, qgc_bad, api, api_bad, foreign = map(int, m.groups())
    rng = random.Random(SEED)
    pools = [datagrams(rng, POOL, hil) for hil in (False, False, True)]
    assert qgc >= sent[0] and api == sent[1] and foreign == sent[2]
    assert qgc_bad == _malformed(pools[0], sent[0]) and api_bad == _malformed(pools[1], sent[1])
    print(f"autopilot: qgc link {qgc} datagrams ({qgc_bad} malformed), api link {api} ({api_bad}), "
          f"HIL {foreign} not from the simulator")
    # The flight is the one without fuzz, to the last digit.
    common = sorted(set(fuzzed) & set(clean))
    assert len(common) > 0.99 * len(clean)
    assert np.array_equal(np.array([fuzzed[k] for k in common]), np.array([clean[k] for k in common]))
    # The heartbeat kept its 1 Hz of wall time (more go out at once on a change of mode or arming):
    # none was lost. The beats are timed where the test receives them, in a process that shares
    # the machine with the autopilot, the simulator and the fuzz, so on a busy machine one can be
    # received half a second late (CI saw a gap of 1.51 s followed by one of 0.49 s: the grid held).
    # A lost beat leaves a gap of two periods; a late one, less.
    beats = np.array(fuzz["beats"])
    gaps = np.diff(beats)
    span = beats[-1] - beats[0]
    print(f"heartbeat: {len(beats)} in {span:.1f} s of wall time, longest gap {gaps.max():.2f} s; "
          f"{counts['steps']} steps")
    assert span > MIN_WALL_S - 1.5 and len(beats) >= span and gaps.max() < 1.9
