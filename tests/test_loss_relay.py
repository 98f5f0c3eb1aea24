"""The loss relay on its own: real sockets on loopback, the relay polled in this process."""
import socket
import subprocess
import sys
import time

import pytest
from sitl import ROOT

from gcs_tools.loss_relay import LossRelay


def _pair():
    """A 'client' socket (sends to the relay's port) and a 'server' socket (the relay's --to)."""
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.bind(("127.0.0.1", 0))
    for s in (client, server):
        s.setblocking(False)
    return client, server


def _drain(sock):
    got = []
    while True:
        try:
            got.append(sock.recvfrom(65536))
        except BlockingIOError:
            return got


def _run(loss_out, loss_back, seed, n=2000, delay_s=0.0):
    """n datagrams each way through a relay; what arrived at each end, in order."""
    client, server = _pair()
    relay = LossRelay(0, server.getsockname(), loss_out, loss_back, seed, delay_s)
    at_server, at_client = [], []
    try:
        for k in range(n):
            client.sendto(b"out %d" % k, relay.listen_address)
            relay.poll(0.01)
            at_server += _drain(server)
            # The server answers the relay's upstream socket (whoever wrote to it).
            server.sendto(b"back %d" % k, relay.upstream.getsockname())
            relay.poll(0.01)
            at_client += _drain(client)
        end = time.monotonic() + max(0.2, 3 * delay_s)
        while time.monotonic() < end:
            relay.poll(0.01)
            at_server += _drain(server)
            at_client += _drain(client)
        return ([d for d, _ in at_server], [d for d, a in at_client if a == relay.listen_address],
                relay)
    finally:
        relay.close()
        client.close()
        server.close()


def test_each_direction_loses_its_share_and_the_seed_fixes_which():
    out, back, relay = _run(0.2, 0.05, seed=3)
    assert relay.passed[0] + relay.dropped[0] == 2000 and relay.passed[1] + relay.dropped[1] == 2000
    assert 0.17 < relay.dropped[0] / 2000 < 0.23 and 0.03 < relay.dropped[1] / 2000 < 0.07
    assert len(out) == relay.passed[0] and len(back) == relay.passed[1]
    assert out == sorted(out, key=lambda d: int(d.split()[1]))       # order kept
    again, again_back, _ = _run(0.2, 0.05, seed=3)
    assert again == out and again_back == back
    other, _, _ = _run(0.2, 0.05, seed=4)
    assert other != out
    assert "out: " in relay.report() and "(" in relay.report()


def test_no_loss_passes_everything_and_delay_holds_it():
    out, back, relay = _run(0.0, 0.0, seed=0, n=50, delay_s=0.05)
    assert len(out) == 50 and len(back) == 50 and relay.dropped == [0, 0]


def test_a_bad_probability_is_refused():
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        LossRelay(0, ("127.0.0.1", 9), loss_out=1.5)
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.loss_relay", "--listen", "0", "--to",
                           "127.0.0.1:9", "--loss", "2"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 2 and "a probability is in [0, 1], not 2" in proc.stderr
    proc = subprocess.run([sys.executable, "-m", "gcs_tools.loss_relay", "--help"], cwd=ROOT,
                          capture_output=True, text=True)
    assert proc.returncode == 0 and "--loss-out" in proc.stdout
