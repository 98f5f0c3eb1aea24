"""Starting a simulator and an autopilot of our own, on ports nobody else holds, and stopping them.

``gcs fly --spawn``, ``gcs compare`` and campaigns use this. The ports are not chosen by number:
every socket of the SITL is bound here on port 0 (the kernel gives each a free port, atomically)
and handed to the child that uses it as an inherited file descriptor (``simulator --socket-fd``,
``autopilot --link-fds``), so two spawns started at the same instant by unrelated processes can
never pick the same port, and there is no moment between choosing a port and binding it. The
ground station's own socket is bound here too (:attr:`Sitl.gcs_socket`), and the autopilot's
QGroundControl link is told to send there; its API link sends nowhere until a ground station
writes to it.

Each spawn also gets a random 64-bit token that the autopilot reports as AUTOPILOT_VERSION.uid,
so the ground station can check it is talking to the autopilot it started (:func:`verify`).
"""
from __future__ import annotations

import ctypes
import os
import secrets
import signal
import subprocess
import sys
import tempfile
import time

from dobc_sitl_shared import udp

__all__ = ["Sitl"]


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
    """A spawned simulator + autopilot pair on private ports.

    Parameters
    ----------
    scenario, observer : str
    seed : int
    speed : str
        ``max`` or a factor of real time, as the simulator takes it.
    autopilot_log : str, optional
        ``autopilot --log`` file (both links at full rate).
    extra_sim_args : sequence of str
        More simulator options.
    logdir : str, optional
        Where the two processes' outputs go (``simulator.txt``, ``autopilot.txt``); default:
        discarded.
    signing_key_file : str, optional
        ``autopilot --signing-key``: the autopilot signs its ground-station links with that key.

    Attributes
    ----------
    token : int
        The autopilot's AUTOPILOT_VERSION.uid.
    gcs_socket : socket.socket
        The bound socket the autopilot's QGroundControl link sends to: give it to
        :class:`gcs_tools.link.GcsLink` (``sock=``).
    gcs_url : str
        ``udpin:`` URL naming that socket (for messages; it is already bound).
    """

    def __init__(self, scenario: str, observer: str, seed: int, speed: str,
                 autopilot_log: str | None = None, extra_sim_args=(), logdir: str | None = None,
                 signing_key_file: str | None = None, controller_config: str | None = None):
        self.token = secrets.randbits(64)
        self._outputs = []
        self._output_of = {}
        self.sim = self.autopilot = None
        hil = udp.bind(0, "the spawned simulator's HIL port")
        links = [udp.bind(0, f"the spawned autopilot's {name} link") for name in ("qgc", "api")]
        self.gcs_socket = udp.bind(0, "the ground station's port")
        gcs_port = self.gcs_socket.getsockname()[1]
        self.gcs_url = f"udpin:{udp.LOOPBACK}:{gcs_port}"
        # -P: the working directory is not put on the path, so a user's shared.py, simulator.py
        # or autopilot.py there cannot shadow the programs' own modules.
        py = (sys.executable, "-P")
        sim_cmd = [*py, "-m", "simulator.cli", "--scenario", scenario, "--seed", str(seed),
                   "--speed", speed, "--socket-fd", str(hil.fileno()), *extra_sim_args]
        ap_cmd = [*py, "-m", "autopilot.cli", "--observer", observer,
                  "--sim-port", str(hil.getsockname()[1]),
                  "--link-fds", ",".join(str(s.fileno()) for s in links),
                  "--gcs-ports", f"{gcs_port},0", "--uid", str(self.token)]
        if autopilot_log:
            ap_cmd += ["--log", autopilot_log]
        if signing_key_file:
            ap_cmd += ["--signing-key", os.path.abspath(signing_key_file)]
        if controller_config:
            ap_cmd += ["--controller-config", os.path.abspath(controller_config)]
        try:
            self.sim = self._start(sim_cmd, logdir, "simulator", (hil,))
            self.autopilot = self._start(ap_cmd, logdir, "autopilot", links)
        except BaseException:
            self.stop()
            raise
        finally:
            # The children hold their own copies now; ours would keep the ports after they exit.
            for sock in (hil, *links):
                sock.close()

    def _start(self, cmd, logdir, name, socks):
        # Without a logdir the output still goes to a file (unnamed, gone at stop): a process
        # that exits says why in the error of :meth:`check`.
        out = (open(os.path.join(logdir, f"{name}.txt"), "w+") if logdir
               else tempfile.TemporaryFile("w+"))
        self._outputs.append(out)
        self._output_of[name] = out
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                pass_fds=[s.fileno() for s in socks],
                                preexec_fn=_die_with_parent if sys.platform == "linux" else None)

    def check(self) -> None:
        """Raise if a process died, with the last lines it wrote (its error, usually)."""
        for name, proc in (("simulator", self.sim), ("autopilot", self.autopilot)):
            code = proc.poll() if proc is not None else None
            if code is not None:
                tail = self._tail(name)
                raise RuntimeError(f"the spawned {name} exited with code {code}"
                                   + (f":\n{tail}" if tail else ""))

    def _tail(self, name: str, lines: int = 5) -> str:
        out = self._output_of.get(name)
        if out is None or out.closed:
            return ""
        out.flush()
        out.seek(0)
        return "\n".join(out.read().strip().splitlines()[-lines:])

    def stop(self, timeout: float = 10.0) -> None:
        """SIGTERM both, wait, SIGKILL what is left."""
        procs = [p for p in (self.autopilot, self.sim) if p is not None]
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + timeout
        for proc in procs:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for out in self._outputs:
            out.close()
        self._outputs.clear()
        self.gcs_socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()
