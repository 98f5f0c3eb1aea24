"""The HIL link over TCP, as PX4 SITL runs it (``autopilot --sim-tcp``).

PX4's simulator interface is a TCP stream: the simulator serves port 4560 (+ N for instance N),
PX4 connects to it, and MAVLink frames flow back to back both ways (HIL_SENSOR, ODOMETRY,
HIL_STATE_QUATERNION in; HIL_ACTUATOR_CONTROLS and HEARTBEAT out; ``docs/protocol.md``, "HIL
link over TCP"). Our own simulator speaks UDP datagrams, one batch a datagram; :class:`TcpHil`
lets the daemon serve a simulator written for PX4 without knowing the difference: it offers the
calls the daemon makes on its UDP socket (``recvfrom`` returning one frame, ``sendto``,
``fileno`` for ``select``, ``close``) over the stream, cutting the stream into frames by
MAVLink's own lengths (v2: 12 + payload + 13 when signed; v1: 8 + payload).
"""
from __future__ import annotations

import socket
import time

__all__ = ["TcpHil", "connect"]

_V2, _V1 = 0xFD, 0xFE


class TcpHil:
    """A connected TCP HIL link, read a frame at a time.

    Parameters
    ----------
    sock : socket.socket
        Connected to the simulator.
    addr : (str, int)
        The simulator's address: what :meth:`recvfrom` says every frame came from.
    """

    def __init__(self, sock: socket.socket, addr: tuple[str, int]):
        self._sock = sock
        self.addr = addr
        self._buf = bytearray()
        self.closed_by_peer = False
        sock.setblocking(True)          # sends block (small frames); reads never do
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def fileno(self) -> int:
        return self._sock.fileno()

    def setblocking(self, flag: bool) -> None:
        """Accepted for the UDP socket's sake; reads never block, sends always may."""

    def sendto(self, data: bytes, addr=None) -> int:
        self._sock.sendall(data)
        return len(data)

    def recvfrom(self, bufsize: int = 2048) -> tuple[bytes, tuple[str, int]]:
        """The next whole frame and :attr:`addr`; BlockingIOError when none is complete yet,
        ConnectionResetError once the simulator has closed the link."""
        frame = self._frame()
        if frame is None:
            if self.closed_by_peer:
                raise ConnectionResetError("the simulator closed the TCP HIL link")
            data = self._sock.recv(65536, socket.MSG_DONTWAIT)   # BlockingIOError if none
            if not data:
                self.closed_by_peer = True
                raise ConnectionResetError("the simulator closed the TCP HIL link")
            self._buf += data
            frame = self._frame()
            if frame is None:
                raise BlockingIOError("no whole frame yet")
        return frame, self.addr

    def _frame(self) -> bytes | None:
        buf = self._buf
        start = 0
        while start < len(buf) and buf[start] not in (_V2, _V1):
            start += 1           # not a frame's start: garbage on the stream, skipped
        if start:
            del buf[:start]
        if len(buf) < 3:
            return None
        n = 12 + buf[1] + (13 if buf[2] & 1 else 0) if buf[0] == _V2 else 8 + buf[1]
        if len(buf) < n:
            return None
        frame = bytes(buf[:n])
        del buf[:n]
        return frame

    def close(self) -> None:
        self._sock.close()


def connect(host: str, port: int, timeout_s: float = 30.0) -> TcpHil:
    """Connect to a simulator's TCP server, retrying every 0.1 s for ``timeout_s`` as PX4 waits
    for its simulator ("Waiting for simulator to accept connection on TCP port 4560").

    Raises
    ------
    OSError
        No simulator accepted within ``timeout_s``, with the address in the message.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            sock = socket.create_connection((host, port), timeout=1.0)
            return TcpHil(sock, (host, port))
        except OSError as exc:
            if time.monotonic() >= deadline:
                raise OSError(f"no simulator accepted a TCP connection on {host}:{port} within "
                              f"{timeout_s:g} s ({exc.strerror or exc})") from None
            time.sleep(0.1)
