"""``autopilot --log``: both links, both directions, at full rate, in MCAP that Foxglove can open."""
import json
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from sitl import free_instance

from gcs_tools.fly import wait_ready
from gcs_tools.link import GcsLink, connect_url


def test_autopilot_log_has_both_links_at_full_rate(tmp_path):
    instance = free_instance(start=90)
    log = tmp_path / "ap.mcap"
    sim = subprocess.Popen([sys.executable, "-m", "simulator.cli", "--scenario", "waypoint",
                            "--speed", "max", "--instance", str(instance), "--duration", "4",
                            "--quiet"])
    ap = subprocess.Popen([sys.executable, "-m", "autopilot.cli", "--instance", str(instance),
                           "--log", str(log), "--quiet"])
    try:
        link = GcsLink(connect_url(None, instance))
        try:
            wait_ready(link, 30.0)
            link.param_get("DOB_OBSERVER")       # one request in, one answer out on the GCS link
        finally:
            link.close()
        sim.wait(timeout=120)                   # the simulator stops itself after 4 s simulated
        time.sleep(0.5)
    finally:
        ap.send_signal(signal.SIGTERM)
        ap.wait(timeout=30)
        if sim.poll() is None:
            sim.kill()
    assert ap.returncode == 0
    with open(log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.id: c for c in summary.channels.values()}
        schemas = summary.schemas
        counts = {}
        for _schema, channel, message in reader.iter_messages():
            key = (channel.topic, channel.metadata.get("link"))
            counts[key] = counts.get(key, 0) + 1
            if channel.topic == "/mavlink/HIL_ACTUATOR_CONTROLS" and counts[key] == 1:
                payload = json.loads(message.data)
                assert len(payload["controls"]) == 16 and payload["flags"] == 1
    steps = counts[("/mavlink/HIL_STATE_QUATERNION", "hil")]
    # Full rate: every one of the 4000 steps in, and one answer out per state.
    assert 3990 <= steps <= 4100
    assert abs(counts[("/mavlink/HIL_ACTUATOR_CONTROLS", "hil")] - steps) <= 5
    assert counts[("/mavlink/DEBUG_FLOAT_ARRAY", "hil")] >= 4000 // 20 - 5     # truth at 50 Hz
    assert counts[("/mavlink/PARAM_REQUEST_READ", "gcs")] >= 1                # GCS link, in
    assert counts[("/mavlink/PARAM_VALUE", "gcs")] >= 1                       # GCS link, out
    assert counts[("/mavlink/ATTITUDE", "gcs")] >= 150                        # telemetry, out
    assert all(schemas[c.schema_id].encoding == "jsonschema" for c in channels.values())
    assert all(c.message_encoding == "json" for c in channels.values())
