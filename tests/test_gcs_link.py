"""GcsLink's receive path over real UDP: one frame a datagram decoded directly, anything else parsed."""
import socket
import time

from pymavlink.dialects.v20 import common as mavlink

from gcs_tools.link import GcsLink


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _receive_all(link, n, wall_s=2.0):
    got, deadline = [], time.monotonic() + wall_s
    while len(got) < n and time.monotonic() < deadline:
        msg = link.recv(timeout=0.01)
        if msg is not None:
            got.append(msg)
    return got


def test_direct_decoding_matches_the_parser_and_odd_datagrams_still_parse():
    port = _free_port()
    link = GcsLink(f"udpin:127.0.0.1:{port}")
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = [mav.attitude_encode(1234, 0.1, -0.2, 0.3, 0.01, 0.02, 0.03).pack(mav),
              mav.debug_float_array_encode(5_000_000, b"TRUTH", 1,
                                           [0.5 * i for i in range(58)]).pack(mav),
              mav.statustext_encode(6, b"Landed: disarmed").pack(mav),
              mav.heartbeat_encode(2, 12, 129, 0, 4).pack(mav)]
    damaged = bytearray(frames[0])
    damaged[12] ^= 0x40                                        # CRC fails
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for data in (frames[0], bytes(damaged), frames[1] + frames[2], b"\x00garbage", frames[3]):
            tx.sendto(data, ("127.0.0.1", port))
        got = _receive_all(link, 4)
        # The sender became the link's peer: what the ground station sends goes back to it.
        link.conn.mav.ping_send(1, 0, 0, 0)
        tx.settimeout(2.0)
        answer = tx.recv(512)
    link.close()
    assert [m.get_type() for m in got] == ["ATTITUDE", "DEBUG_FLOAT_ARRAY", "STATUSTEXT",
                                           "HEARTBEAT"]
    parser = mavlink.MAVLink(None)
    for msg, frame in zip(got, frames):
        reference = parser.parse_char(frame)
        assert msg.to_dict() == reference.to_dict()
        assert bytes(msg.get_msgbuf()) == frame and msg.get_srcSystem() == 1
    assert got[1].data[57] == 28.5 and got[2].text == "Landed: disarmed"
    assert mavlink.MAVLink(None).parse_char(answer).get_type() == "PING"
