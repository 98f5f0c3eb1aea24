"""A small driver of the real MAVProxy ground station (``pip install MAVProxy``), for interop tests.

:class:`Mavproxy` starts ``python -u -m MAVProxy.mavproxy --master=... --state-basedir=DIR`` as a
child process with pipes on its standard input and output, reads its output in a thread, and
offers two things: :meth:`Mavproxy.send` writes a command line (as a user types it at the
``MAV>`` prompt) and :meth:`Mavproxy.wait_for` waits for a regular expression in the output
that came after a mark, with a wall-clock timeout (MAVProxy works on the wall clock). A timeout
raises :class:`MavproxyTimeout` with the tail of MAVProxy's own output.

Facts about MAVProxy 1.8 that this relies on (checked with 1.8.75):

- It is started *without* ``--non-interactive``: with that option it never reads its standard
  input. Without it, it reads commands from a pipe too (no terminal needed), and it stops on
  end of file there, which is how :meth:`Mavproxy.close` asks it to quit before killing it.
- ``-u``: its ``print()`` output is block-buffered into a pipe otherwise. Its prompt (``MAV>``,
  then the mode name, ``POSCTL>``) is printed without a newline, so it prefixes the next line
  of output; match messages anywhere in a line, not at its start.
- Commands written before "online system 1" (the first autopilot heartbeat) may be lost or
  fail; :meth:`Mavproxy.wait_online` waits for it.
- ``HOME`` is pointed at the state directory, so that no ``~/.mavinit.scr`` or
  ``~/.mavproxy/mavinit.scr`` of whoever runs the tests changes its behaviour (and it creates
  its ``.mavproxy`` folder there instead of in the real home).

The process is killed (its whole process group) in :meth:`Mavproxy.close`, which the ``with``
statement calls whatever happens.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

__all__ = ["Mavproxy", "MavproxyTimeout", "udp_socket_stats"]


class MavproxyTimeout(AssertionError):
    """A wait for MAVProxy's output ran out of time (the message has MAVProxy's output tail)."""


class Mavproxy:
    """MAVProxy connected to ``master`` (a pymavlink address such as ``udpin:127.0.0.1:14551``).

    Parameters
    ----------
    master : str
        Its ``--master`` connection.
    state_dir : path
        Its ``--state-basedir`` (logs, ``mav.parm``, ``way.txt``) and its ``HOME``; created.
    args : sequence of str
        More MAVProxy options (``--cmd=set param_ftp false``).
    """

    def __init__(self, master: str, state_dir, args=()):
        self.master = master
        self.state_dir = Path(state_dir)
        self.state_dir.mkdir(parents=True, exist_ok=True)
        self.args = list(args)
        self.proc: subprocess.Popen | None = None
        self.lines: list[tuple[float, str]] = []      # (monotonic time, line), every line so far
        self._cond = threading.Condition()
        self._reader: threading.Thread | None = None
        self.started_at = None

    # -- life cycle ---------------------------------------------------------------------------
    def start(self) -> Mavproxy:
        cmd = [sys.executable, "-u", "-m", "MAVProxy.mavproxy", f"--master={self.master}",
               f"--state-basedir={self.state_dir}", *self.args]
        env = dict(os.environ, HOME=str(self.state_dir), PYTHONUNBUFFERED="1")
        env.pop("DISPLAY", None)          # headless: no console or map window, whatever is set
        self.started_at = time.monotonic()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, cwd=self.state_dir, env=env,
                                     text=True, bufsize=1, errors="replace",
                                     start_new_session=True)
        self._reader = threading.Thread(target=self._read, name="mavproxy-stdout", daemon=True)
        self._reader.start()
        return self

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append((time.monotonic(), line.rstrip("\r\n")))
                self._cond.notify_all()
        with self._cond:                   # end of output: wake the waiters (process gone)
            self._cond.notify_all()

    def close(self, grace_s: float = 3.0) -> int | None:
        """Ask MAVProxy to quit (end of file on its input), then kill its process group."""
        proc = self.proc
        if proc is None:
            return None
        try:
            if proc.poll() is None:
                try:
                    proc.stdin.close()
                except OSError:
                    pass
                try:
                    proc.wait(timeout=grace_s)
                except subprocess.TimeoutExpired:
                    pass
        finally:
            # Whatever happened above: nothing of it may outlive the test.
            try:
                os.killpg(proc.pid, signal.SIGKILL)       # its own group (start_new_session)
            except (ProcessLookupError, PermissionError):
                pass
            if proc.poll() is None:
                proc.kill()
            proc.wait()
            if self._reader is not None:
                self._reader.join(timeout=2.0)
            for stream in (proc.stdin, proc.stdout):
                try:
                    stream.close()
                except (OSError, ValueError):
                    pass
        return proc.returncode

    def __enter__(self) -> Mavproxy:
        if self.proc is None:
            self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    # -- talking to it ------------------------------------------------------------------------
    def mark(self) -> int:
        """The position of the next line of output: wait for what comes after it."""
        with self._cond:
            return len(self.lines)

    def send(self, line: str) -> int:
        """Type ``line`` at MAVProxy's prompt; returns the mark of the output that follows."""
        mark = self.mark()
        if not self.alive:
            raise MavproxyTimeout(f"MAVProxy exited (code {self.proc.returncode}) before "
                                  f"{line!r}\n{self.tail()}")
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return mark

    def wait_for(self, pattern, timeout_s: float, since: int = 0, what: str | None = None):
        """The first match of ``pattern`` in a line of output from line ``since`` on.

        Raises :class:`MavproxyTimeout` after ``timeout_s`` seconds of wall time, or at once if
        MAVProxy exited; the message names ``what`` (default: the pattern) and shows the output
        since the mark (at least the last 40 lines).
        """
        regex = re.compile(pattern)
        deadline = time.monotonic() + timeout_s
        index = since
        with self._cond:
            while True:
                while index < len(self.lines):
                    found = regex.search(self.lines[index][1])
                    index += 1
                    if found:
                        return found
                if self.proc.poll() is not None and not self._reader.is_alive():
                    reason = f"MAVProxy exited with code {self.proc.returncode}"
                    break
                left = deadline - time.monotonic()
                if left <= 0:
                    reason = f"not within {timeout_s:g} s"
                    break
                self._cond.wait(min(left, 0.5))
        raise MavproxyTimeout(f"MAVProxy: no {what or repr(pattern)} ({reason}); its output:\n"
                              + self.tail(since=since))

    def command(self, line: str, pattern, timeout_s: float, what: str | None = None):
        """:meth:`send` ``line``, then :meth:`wait_for` ``pattern`` in what follows."""
        return self.wait_for(pattern, timeout_s, since=self.send(line), what=what or line)

    def wait_online(self, timeout_s: float = 30.0):
        """MAVProxy saw the autopilot's first heartbeat ("online system N")."""
        return self.wait_for(r"online system (\d+)", timeout_s, what="autopilot heartbeat")

    def output(self, since: int = 0) -> str:
        with self._cond:
            return "\n".join(text for _, text in self.lines[since:])

    def tail(self, since: int | None = None, lines: int = 40, chars: int = 6000) -> str:
        """MAVProxy's output from ``since`` (but at least the last ``lines`` lines), cut to
        ``chars`` characters."""
        with self._cond:
            start = len(self.lines) - lines
            if since is not None:
                start = min(start, since)
            text = "\n".join(f"{t - self.started_at:8.3f} {s}"
                             for t, s in self.lines[max(start, 0):])
        if len(text) > chars:
            text = "...\n" + text[-chars:]
        return text or "(no output)"

    # -- measurements -------------------------------------------------------------------------
    def cpu_seconds(self) -> float:
        """User + system CPU time MAVProxy's process has used so far (all its threads), s."""
        fields = Path(f"/proc/{self.proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def udp_socket_stats(port: int) -> dict | None:
    """The kernel's view of the UDP socket bound to ``port`` on 127.0.0.1 (``/proc/net/udp``):
    bytes waiting in its receive queue and datagrams dropped (receive buffer full)."""
    try:
        rows = Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return None
    for row in rows:
        cols = row.split()
        local, queues = cols[1], cols[4]
        if int(local.split(":")[1], 16) == port:
            return {"rx_queue": int(queues.split(":")[1], 16), "drops": int(cols[-1])}
    return None
