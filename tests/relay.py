"""The loss relay (``gcs_tools/loss_relay.py``) as a process of a test: start, address, counters."""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

from sitl import ROOT

__all__ = ["Relay"]


class Relay:
    """``python -m gcs_tools.loss_relay ARGS`` started, with its output in ``logdir``.

    Parameters
    ----------
    logdir : path
    name : str
        For its output file (``relay-<name>.txt``).
    listen : int
        Its listening port (0: a free one, read back into :attr:`port`).
    to : int
        The port on 127.0.0.1 it forwards to.
    loss, seed, delay_ms
        As the relay takes them; ``loss`` a float (both ways) or ``(out, back)``.
    """

    def __init__(self, logdir, name: str, listen: int, to: int, loss=0.0, seed: int = 0,
                 delay_ms: float = 0.0):
        out, back = loss if isinstance(loss, tuple) else (loss, loss)
        self.log_path = Path(logdir) / f"relay-{name}.txt"
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        self._out = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gcs_tools.loss_relay", "--listen", str(listen), "--to",
             f"127.0.0.1:{to}", "--loss-out", str(out), "--loss-back", str(back), "--seed",
             str(seed), "--delay-ms", str(delay_ms)],
            stdout=self._out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=ROOT)
        deadline = time.monotonic() + 20.0
        while True:
            m = re.search(r"127\.0\.0\.1:(\d+) <->", self.log_path.read_text())
            if m:
                self.port = int(m[1])
                break
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError("the relay did not start:\n" + self.log_path.read_text())
            time.sleep(0.02)

    def stop(self) -> dict:
        """Stop it; its counters ``{"out": (passed, dropped), "back": (...)}``."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._out.close()
        text = self.log_path.read_text()
        counts = {name: (int(p), int(d)) for name, p, d in
                  re.findall(r"(out|back): (\d+) passed, (\d+) dropped", text)}
        assert set(counts) == {"out", "back"}, f"no report from the relay:\n{text}"
        return counts
