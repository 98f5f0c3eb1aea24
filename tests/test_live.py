"""The live view (gcs_tools/live.py) and the 3D scene (gcs_tools/scene3d.py).

In process: the thinning of each stream, the scene's messages from known TRUTH and references,
refusals of bad addresses. One SITL flight with ``gcs fly --live``, watched by a Foxglove
WebSocket client (tests/foxglove_client.py) that checks what it receives against the flight's log,
by the protocol's own client library (@foxglove/ws-protocol, run with Node: skipped where Node or
the library is absent; ``npm ci --prefix tests/node`` installs it) and by a misbehaving one
(garbage, unknown channels, a connection dropped mid-flight); the flight's truth is then the same,
to the bit, as that of a flight without ``--live``.
"""
from __future__ import annotations

import base64
import json
import math
import shutil
import socket
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest

pytest.importorskip("foxglove", reason="the live view needs foxglove-sdk (pip install -e '.[live]')")
pytest.importorskip("websockets", reason="the live tests' client needs websockets")

from foxglove import messages as fg  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from dobc_sitl_shared import frames  # noqa: E402
from dobc_sitl_shared.arrays import TRUTH_ARRAY_ID, truth_array  # noqa: E402
from dobc_sitl_shared.config import load_scenario  # noqa: E402
from dobc_sitl_shared.recorder import Recorder  # noqa: E402
from gcs_tools import cli  # noqa: E402
from gcs_tools.live import ANNOUNCED_AHEAD, LiveError, LiveServer  # noqa: E402
from gcs_tools.logreader import debug_array, read_log  # noqa: E402
from gcs_tools.run_flight import fly_once  # noqa: E402
from gcs_tools.scene3d import FlightScene, reference_path  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent))
from foxglove_client import ClientThread  # noqa: E402
from sitl import truth_rows  # noqa: E402

TINY = str(Path(__file__).parent / "scenarios" / "tiny.yaml")
MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def _packed(msg):
    msg.pack(MAV)
    return msg


def _truth(t_s: float, pos=(1.0, 2.0, 3.0), euler=(0.1, -0.2, 0.3), omega=(2000.0,) * 4,
           dist=(1e-4, 0.0, -2e-5, 0.0)):
    state = [*pos, 0.0, 0.0, 0.0, *euler, 0.0, 0.0, 0.0, *omega]
    data = truth_array(state, dist, t_s) + [0.0] * (58 - 21)
    return _packed(mavlink.MAVLink_debug_float_array_message(round(t_s * 1e6), b"TRUTH",
                                                             TRUTH_ARRAY_ID, data))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- in process ---------------------------------------------------------------------------------

def test_each_stream_is_thinned_to_the_rate_and_named_arrays_apart(tmp_path):
    recorder = Recorder(tmp_path / "thinned.mcap")
    with LiveServer("127.0.0.1", 0, rate_hz=20.0) as server:
        server.attach(recorder)
        start = time.monotonic()
        n = 0
        while time.monotonic() - start < 0.5:
            for name, array_id in ((b"TRUTH", 1), (b"DIST_EST", 2)):
                recorder.record(_packed(mavlink.MAVLink_debug_float_array_message(
                    n, name, array_id, [0.0] * 58)))
            n += 1
        elapsed = time.monotonic() - start
    recorder.finish()
    assert n > 200, "too few messages to thin"
    # Each of the two named streams sends at most 20 a second (plus the first, and one period
    # of burst allowance), and each sends some: they are thinned apart, not one starving the other.
    assert 2 * 0.5 * 20 * 0.5 <= server.sent <= 2 * (elapsed * 20 + 2), (server.sent, elapsed)
    assert server.sent + server.dropped == 2 * n


def test_scene_from_a_known_truth_and_references(tmp_path):
    recorder = Recorder(tmp_path / "scene.mcap")
    recorder.taps.append(FlightScene(recorder, load_scenario(TINY)))
    q_ned = frames.quat_enu_flu_to_ned_frd(*frames.euler_to_quat(0.05, 0.1, 0.2))
    recorder.record(_packed(mavlink.MAVLink_attitude_target_message(1000, 0, list(q_ned), 0, 0, 0,
                                                                   0.5)))
    recorder.record(_packed(mavlink.MAVLink_position_target_local_ned_message(
        1000, 1, 0, 2.5, 0.5, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)))       # NED: x N, y E, z down
    for k in range(60):
        recorder.record(_truth(1.0 + 0.02 * k))
    recorder.finish()
    by_topic = defaultdict(list)
    with open(tmp_path / "scene.mcap", "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            by_topic[channel.topic].append((schema, channel, message))
    # The log keeps reading as before: the new channels are not MAVLink, and are skipped.
    assert set(read_log(tmp_path / "scene.mcap").tables_for("gcs")) == {
        "ATTITUDE_TARGET", "POSITION_TARGET_LOCAL_NED", "DEBUG_FLOAT_ARRAY"}
    tf = by_topic["/tf"]
    assert len(tf) == 30 and tf[0][0].name == "foxglove.FrameTransform"   # every other TRUTH
    assert tf[0][1].message_encoding == "protobuf"
    # The pose is TRUTH's (the float32 values it travelled as), world ENU to body FLU.
    t = _truth(1.0)
    pos, euler = [float(v) for v in t.data[8:11]], [float(v) for v in t.data[14:17]]
    q = frames.euler_to_quat(*euler)
    expected = fg.FrameTransform(timestamp=fg.Timestamp(sec=1, nsec=0), parent_frame_id="world",
                                 child_frame_id="body",
                                 translation=fg.Vector3(x=pos[0], y=pos[1], z=pos[2]),
                                 rotation=fg.Quaternion(w=q[0], x=q[1], y=q[2], z=q[3])).encode()
    assert tf[0][2].data == expected and tf[0][2].log_time == 1_000_000_000
    # Vehicle with the first pose 0.1 s or more after the last (every 0.12 s at 25 Hz), flown
    # path every 1 s, reference at the first sample and every 5 s.
    assert len(by_topic["/scene/vehicle"]) == 10
    assert len(by_topic["/scene/flown"]) == 2 and len(by_topic["/scene/reference"]) == 1
    figures = [json.loads(m.data) for _, _, m in by_topic["/figures"]]
    assert len(figures) == 30
    first = figures[0]
    assert first["t_s"] == 1.0
    for axis, value in zip(("roll", "pitch", "yaw"), (0.05, 0.1, 0.2)):
        assert first["attitude_reference_deg"][axis] == pytest.approx(math.degrees(value),
                                                                      abs=1e-4)
        assert first["attitude_deg"][axis] == pytest.approx(
            math.degrees({"roll": 0.1, "pitch": -0.2, "yaw": 0.3}[axis]), abs=1e-5)
    assert first["position_reference_m"] == pytest.approx({"x": 0.5, "y": 2.5, "z": 2.0})
    assert first["position_error_m"] == pytest.approx(
        {"x": 0.5, "y": -0.5, "z": 1.0, "norm": math.sqrt(1.5)})
    assert first["rotor_speed_rad_s"] == [2000.0] * 4
    assert first["rotor_command_rad_s"] == [None] * 4       # none recorded yet: null, not 0
    assert first["disturbance_Nm"]["roll"] == pytest.approx(1e-4)


def test_reference_path_of_each_kind():
    path, points = reference_path(load_scenario("trajectory"))
    assert points == [] and len(path) == 561
    assert path[0] == pytest.approx((0.0, 0.0, 0.0)) and path[-1] == pytest.approx((0.0, 0.0, 0.0))
    assert max(math.hypot(x, y) for x, y, _ in path) == pytest.approx(30.0, abs=0.1)  # eq. 27
    path, points = reference_path(load_scenario(TINY))
    assert path == [(0.0, 0.0, 0.0), (0.0, 0.0, 1.0)] and points == [(0.0, 0.0, 1.0)]


def test_bad_live_addresses_are_refused_before_anything_flies(capsys):
    assert cli.main(["fly", TINY, "--spawn", "--live", "localhost:http"]) == 1
    assert "--live takes [HOST:]PORT with PORT a number 0 to 65535" in capsys.readouterr().err
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(LiveError, match=f"cannot serve live on 127.0.0.1:{port}"):
            LiveServer("127.0.0.1", port)
        assert cli.main(["fly", TINY, "--spawn", "--live", f"127.0.0.1:{port}"]) == 1
        assert "Address already in use" in capsys.readouterr().err
    assert cli.main(["fly", TINY, "--spawn", "--live", "8765", "--live-rate", "0"]) == 1
    assert "the live rate must be positive" in capsys.readouterr().err


def test_gcs_live_serves_what_an_autopilot_sends(tmp_path):
    """``gcs live`` on a link where a stand-in autopilot (a UDP sender here) sends heartbeats and
    TRUTH: the client gets them and the pose made from them; ``--log`` keeps what was served."""
    ws_port, udp_port = _free_port(), _free_port()
    stop = threading.Event()

    def autopilot():
        # Silent until the viewer is connected: gcs live waits for the first heartbeat, so its
        # two seconds of serving start with a viewer there, however loaded the machine.
        client.connected.wait(30.0)
        mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            k = 0
            while not stop.is_set():
                msgs = [_truth(0.02 * k, pos=(0.01 * k, 0.0, 1.0))]
                if k % 10 == 0:
                    msgs.append(mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))
                for msg in msgs:
                    sock.sendto(msg.pack(mav), ("127.0.0.1", udp_port))
                k += 1
                time.sleep(0.02)

    client = ClientThread(f"ws://127.0.0.1:{ws_port}", {"/tf", "/mavlink/HEARTBEAT"},
                          wall_timeout_s=40.0)
    sender = threading.Thread(target=autopilot, daemon=True)
    sender.start()
    client.start()
    try:
        assert cli.main(["live", f"127.0.0.1:{ws_port}", "--connect",
                         f"udpin:127.0.0.1:{udp_port}", "--duration", "2", "--timeout", "30",
                         "--log", str(tmp_path / "served.mcap")]) == 0
    finally:
        stop.set()
    got = client.result_or_raise(20.0)
    topics = [m[0] for m in got["messages"]]
    assert topics.count("/tf") >= 5 and topics.count("/mavlink/HEARTBEAT") >= 2
    logged = read_log(tmp_path / "served.mcap").tables_for("gcs")
    assert len(logged["DEBUG_FLOAT_ARRAY"]["t_s"]) >= topics.count("/tf")


# -- a flight -----------------------------------------------------------------------------------

WATCHED = {"/mavlink/ATTITUDE", "/mavlink/DEBUG_FLOAT_ARRAY", "/tf", "/figures"}
NODE_CLIENT = Path(__file__).parent / "node" / "watch.js"


def _node_missing() -> str | None:
    """Why the Node client cannot run here, or None."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not (NODE_CLIENT.parent / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        return "@foxglove/ws-protocol is not installed: npm ci --prefix tests/node"
    return None


@pytest.fixture(scope="module")
def live_flight(tmp_path_factory):
    """``gcs fly tiny --spawn --live``, watched by the Python client, a misbehaving one and (where
    Node and the library are installed) @foxglove/ws-protocol's client, all at once."""
    tmp = tmp_path_factory.mktemp("live")
    port = _free_port()
    url = f"ws://127.0.0.1:{port}"
    good = ClientThread(url, WATCHED, wall_timeout_s=120.0)
    bad = ClientThread(url, {"/mavlink/DEBUG_FLOAT_ARRAY", "/tf"}, wall_timeout_s=120.0,
                       misbehave=True, abort_after=30)
    node = None
    if _node_missing() is None:
        node = subprocess.Popen(["node", str(NODE_CLIENT), url, *sorted(WATCHED)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = tmp / "live.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "gcs_tools.cli", "fly", TINY, "--spawn",
                             "--quiet", "--live", f"127.0.0.1:{port}", "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    good.start()
    bad.start()
    out, err = proc.communicate(timeout=180)
    assert proc.returncode == 0, err[-2000:]
    node_out = None
    if node is not None:
        node_out, node_err = node.communicate(timeout=30)
        assert node.returncode == 0, node_err[-2000:]
        node_out = (node_out, node_err)
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        logged = defaultdict(set)
        for _, channel, message in reader.iter_messages():
            logged[(channel.topic, message.log_time)].add(bytes(message.data))
    return {"log": log, "tmp": tmp, "good": good.result_or_raise(30.0),
            "bad": bad.result_or_raise(30.0), "node": node_out, "summary": summary,
            "logged": logged}


def _check_against_log(messages, logged) -> dict:
    """Every message received is the log's message of that topic and time, byte for byte;
    returns the count per topic (per array name for DEBUG_FLOAT_ARRAY)."""
    counts = defaultdict(int)
    for topic, log_time_ns, payload in messages:
        assert payload in logged[(topic, log_time_ns)], (topic, log_time_ns)
        if topic == "/mavlink/DEBUG_FLOAT_ARRAY":
            topic = json.loads(payload)["name"]
        counts[topic] += 1
    # Thinned to 20 a second of wall time each: a fast flight of a second or two sends tens.
    assert all(counts[k] >= 5 for k in ("TRUTH", "DIST_EST", "/mavlink/ATTITUDE", "/tf",
                                         "/figures")), counts
    return counts


def test_live_flight_serves_the_logs_messages_and_bad_clients_change_nothing(live_flight,
                                                                               tmp_path):
    watched, dropped = live_flight["good"], live_flight["bad"]
    assert watched["subprotocol"] in ("foxglove.websocket.v1", "foxglove.sdk.v1")
    assert watched["server_info"]["name"] == "dobc-sitl"
    assert len(dropped["messages"]) == 30          # it got its messages, then vanished
    # Every channel is announced as the log has it: topic, encodings, schema.
    summary = live_flight["summary"]
    schemas = {c.topic: (c.message_encoding, summary.schemas[c.schema_id])
               for c in summary.channels.values()}
    ahead = {"/mavlink/" + name for name in ANNOUNCED_AHEAD}
    for channel in watched["channels"].values():
        if channel["topic"] not in schemas:      # announced ahead, never flown: no messages
            assert channel["topic"] in ahead, channel["topic"]
            continue
        encoding, schema = schemas[channel["topic"]]
        assert channel["encoding"] == encoding and channel["schemaName"] == schema.name
        text = channel["schema"]
        got = base64.b64decode(text) if schema.encoding == "protobuf" else text.encode()
        assert got == schema.data, channel["topic"]
    _check_against_log(watched["messages"], live_flight["logged"])

    # The same flight without --live: the same truth, to the bit.
    fly_once(TINY, "cdobc", 0, "max", str(tmp_path / "plain.mcap"), quiet=True)
    live_truth, plain_truth = (_truth_rows(p) for p in (live_flight["log"],
                                                        tmp_path / "plain.mcap"))
    common = set(live_truth) & set(plain_truth)
    # Both logs start at arming; each ends with the last batch the ground station took after the
    # landing (a batch can hold a fraction of a second at full speed): the shorter one is the
    # longer one's beginning.
    assert len(common) >= 150 and len(common) == min(len(live_truth), len(plain_truth))
    differ = sorted(k for k in common if live_truth[k] != plain_truth[k])
    assert not differ, f"{len(differ)} of {len(common)} truth samples differ, first at {differ[0]} ms"


def test_foxglove_ws_protocol_client_gets_the_logs_messages(live_flight):
    """The protocol's own client library from npm, run with Node, watching the same flight."""
    if live_flight["node"] is None:
        pytest.skip(_node_missing())
    out, err = live_flight["node"]
    assert "subprotocol foxglove.sdk.v1" in err
    messages = [(m["topic"], int(m["logTimeNs"]), base64.b64decode(m["data"]))
                for m in map(json.loads, out.splitlines())]
    _check_against_log(messages, live_flight["logged"])


def _truth_rows(path) -> dict:
    """What tests/sitl.py's truth_rows keys by scenario step, from a log's TRUTH arrays."""
    t_s, data = debug_array(read_log(path).tables_for("gcs"), "TRUTH")

    class Row:
        def __init__(self, row):
            self.data = [float(v) for v in row]

    return truth_rows(Row(row) for row in data)


def test_a_failing_tap_is_removed_and_the_recording_goes_on(tmp_path, capsys):
    recorder = Recorder(tmp_path / "tap.mcap")
    seen = []

    def broken(channel_id, log_time_ns, data):
        raise RuntimeError("viewer gone")

    recorder.taps += [broken, lambda *record: seen.append(record)]
    for k in range(5):
        recorder.record(_truth(0.02 * k))
    recorder.finish()
    assert recorder.taps[0] is not broken and len(seen) == 5
    assert "failed (RuntimeError: viewer gone)" in capsys.readouterr().err
    assert len(read_log(tmp_path / "tap.mcap").tables_for("gcs")["DEBUG_FLOAT_ARRAY"]["t_s"]) == 5
