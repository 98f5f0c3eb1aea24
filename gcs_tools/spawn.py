"""Starting a simulator and an autopilot of our own, on free ports, and stopping them.

``gcs fly --spawn`` and ``gcs compare`` use this: each SITL gets an instance number N whose five
ports (4560+N, 14550+N, 14540+N, 18570+N, 14580+N) are all free, so several run side by side.
"""
from __future__ import annotations

import ctypes
import os
import signal
import socket
import subprocess
import sys
import time

__all__ = ["Sitl", "free_instance"]

BASE_PORTS = (4560, 14550, 14540, 18570, 14580)


def _port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def free_instance(start: int = 1, taken=()) -> int:
    """The lowest instance >= ``start`` (not in ``taken``) whose ports are all free."""
    n = start
    while n in taken or not all(_port_free(p + n) for p in BASE_PORTS):
        n += 1
        if n > start + 500:
            raise RuntimeError("no free SITL instance: too many ports in use on 127.0.0.1")
    return n


def _die_with_parent() -> None:
    """In the child, before exec: get SIGTERM when the spawning process dies (Linux prctl).

    So a ground station killed mid-flight (a test timeout, Ctrl-C twice) leaves no orphaned
    simulator or autopilot behind holding its ports.
    """
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except OSError:
        pass


class Sitl:
    """A spawned simulator + autopilot pair.

    Parameters
    ----------
    scenario, observer : str
    seed : int
    speed : str
        ``max`` or a factor of real time, as the simulator takes it.
    instance : int
    autopilot_log : str, optional
        ``autopilot --log`` file (both links at full rate).
    """

    def __init__(self, scenario: str, observer: str, seed: int, speed: str, instance: int,
                 autopilot_log: str | None = None, extra_sim_args=(), logdir: str | None = None):
        self.instance = instance
        py = sys.executable
        sim_cmd = [py, "-m", "simulator.cli", "--scenario", scenario, "--seed", str(seed),
                   "--speed", speed, "--instance", str(instance), *extra_sim_args]
        ap_cmd = [py, "-m", "autopilot.cli", "--observer", observer, "--instance", str(instance)]
        if autopilot_log:
            ap_cmd += ["--log", autopilot_log]
        self._outputs = []
        self.sim = self._start(sim_cmd, logdir, "simulator")
        self.autopilot = self._start(ap_cmd, logdir, "autopilot")

    def _start(self, cmd, logdir, name):
        if logdir:
            out = open(os.path.join(logdir, f"{name}-{self.instance}.txt"), "w")
            self._outputs.append(out)
        else:
            out = subprocess.DEVNULL
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                preexec_fn=_die_with_parent if sys.platform == "linux" else None)

    def check(self) -> None:
        """Raise if a process died."""
        for name, proc in (("simulator", self.sim), ("autopilot", self.autopilot)):
            code = proc.poll()
            if code is not None:
                raise RuntimeError(f"the spawned {name} exited with code {code}")

    def stop(self, timeout: float = 10.0) -> None:
        """SIGTERM both, wait, SIGKILL what is left."""
        for proc in (self.autopilot, self.sim):
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + timeout
        for proc in (self.autopilot, self.sim):
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for out in self._outputs:
            out.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
