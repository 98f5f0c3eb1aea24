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


def test_pump_records_and_tracks_exactly_what_recv_would(tmp_path):
    """pump() records the frames it needs no object for from their unpacked fields: the log and
    the link's state must be the ones recv() gives, over every common message with random
    contents, the simulator's TRUTH (arming instant), STATUSTEXT and a stray garbage datagram."""
    import random

    from mavlink_samples import random_value
    from mcap.reader import make_reader

    from dobc_sitl_shared.recorder import Recorder

    rng = random.Random(41)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = []
    for cls in mavlink.mavlink_map.values():
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
        for _ in range(3):
            args = [random_value(rng, t, lengths[f], odd=True)
                    for f, t in zip(cls.fieldnames, cls.fieldtypes)]
            frames.append(bytes(cls(*args).pack(mav)))
    truth = [0.0] * 58
    truth[20] = 1.25                                   # scenario time: armed 1.25 s before
    frames.insert(100, bytes(mav.debug_float_array_encode(7_000_000, b"TRUTH", 1, truth).pack(mav)))
    frames.insert(200, b"\x00garbage")
    frames.insert(300, bytes(mav.statustext_encode(6, b"Armed").pack(mav)))

    def run(take, name):
        port = _free_port()
        path = tmp_path / f"{name}.mcap"
        with Recorder(path) as rec:
            link = GcsLink(f"udpin:127.0.0.1:{port}", recorder=rec)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
                for i in range(0, len(frames), 50):   # within the socket's buffer
                    for data in frames[i:i + 50]:
                        tx.sendto(data, ("127.0.0.1", port))
                    time.sleep(0.01)
                    take(link)
            link.close()
        with open(path, "rb") as f:
            logged = [(c.topic, c.metadata["link"], m.log_time, m.data)
                      for _, c, m in make_reader(f).iter_messages(log_time_order=False)]
        return logged, (link.sim_time_us, link.armed_at_sim_s, link.texts)

    def by_recv(link):
        while link.recv(timeout=0.0) is not None or link._pending:
            pass

    def by_pump(link):
        assert link.pump(timeout=0.0) > 0

    logged_recv, state_recv = run(by_recv, "recv")
    logged_pump, state_pump = run(by_pump, "pump")
    assert len(logged_recv) >= len(frames) - 1          # all but the garbage
    assert logged_pump == logged_recv
    assert state_pump == state_recv
    assert state_pump[1] == 5.75 and "Armed" in state_pump[2] and len(state_pump[2]) == 4


def test_a_burst_a_fast_sitl_sends_while_the_station_is_away_is_not_lost():
    """3000 datagrams (half a second of a SITL at 20x) arrive while nobody reads: all are kept,
    where the kernel's default buffer (208 KiB) keeps about 200."""
    from pathlib import Path

    rmem_max = int(Path("/proc/sys/net/core/rmem_max").read_text())
    port = _free_port()
    link = GcsLink(f"udpin:127.0.0.1:{port}")
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    n = 3000 if rmem_max >= 4 << 20 else 150   # a machine with a small cap keeps what fits
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for i in range(n):
            tx.sendto(mav.attitude_encode(i, 0.1, -0.2, 0.3, 0.01, 0.02, 0.03).pack(mav),
                      ("127.0.0.1", port))
        got = _receive_all(link, n, wall_s=10.0)
    link.close()
    assert [m.time_boot_ms for m in got] == list(range(n))


def test_a_long_statustext_arrives_whole_from_its_chunks():
    """The autopilot's STATUSTEXT splitter's chunks, over UDP with a short text between them: the
    link keeps each long text whole, and ``gcs fly`` names the newest failsafe from it."""
    from autopilot.services.statustext import StatusText
    from gcs_tools.fly import _failsafe_text

    failsafe = "Failsafe: " + "estimator diverged (NIS 270 over 50 updates) " * 3   # 3 chunks
    exact = "x" * 100                                   # a multiple of 50: an empty last chunk
    sent = []
    say = StatusText(sent.append)
    say(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe: an older one")
    say(mavlink.MAV_SEVERITY_CRITICAL, failsafe)
    say(mavlink.MAV_SEVERITY_INFO, exact)
    assert [m.chunk_seq for m in sent] == [0, 0, 1, 2, 0, 1, 2]
    sent.insert(3, mavlink.MAVLink_statustext_message(6, b"Armed", 0, 0))   # between two chunks
    port = _free_port()
    link = GcsLink(f"udpin:127.0.0.1:{port}")
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for msg in sent:
            tx.sendto(msg.pack(mav), ("127.0.0.1", port))
    got = _receive_all(link, len(sent))
    link.close()
    assert len(got) == len(sent)
    assert len(failsafe) == 145 and link.texts == ["Failsafe: an older one", failsafe, "Armed", exact]
    assert _failsafe_text(link) == link.texts[1]
