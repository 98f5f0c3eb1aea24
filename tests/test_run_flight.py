"""gcs_tools/run_flight.py's wait for a spawned autopilot's first heartbeat: a real SITL pair
running, a real ground-station link on a port the autopilot does not send to."""
import time

import pytest

from gcs_tools.link import GcsLink, LinkError
from gcs_tools.run_flight import _first_heartbeat
from gcs_tools.spawn import Sitl


def test_no_first_heartbeat_names_the_whole_wait():
    """Waited a second at a time (checking the processes between), the timeout names the whole
    wait, not the last slice of it ('within 0 s'), and says both processes are running."""
    sitl = Sitl("short", "none", 0, "max")
    silent = GcsLink("udpin:127.0.0.1:0")          # bound to a free port nobody sends to
    try:
        t0 = time.monotonic()
        with pytest.raises(LinkError) as err:
            _first_heartbeat(silent, sitl, 2.5)
        waited = time.monotonic() - t0
        sitl.check()                                # still running: the wait did not stop them
    finally:
        silent.close()
        sitl.stop()
    text = str(err.value)
    assert "within 2 s" not in text and "within 0 s" not in text
    assert "within 2.5 s, though it and the simulator are running" in text, text
    assert 2.5 <= waited < 6.0, waited
