"""gcs_tools/run_flight.py's wait for a spawned autopilot's first heartbeat, without processes."""
import time

import pytest

from gcs_tools.link import LinkError
from gcs_tools.run_flight import _first_heartbeat


class _SilentLink:
    url = "udpin:127.0.0.1:1"

    def wait_heartbeat(self, timeout):
        time.sleep(timeout)
        raise LinkError(f"no autopilot heartbeat on {self.url} within {timeout:.0f} s; is the "
                        "autopilot running (and on this --instance)?")


class _Running:
    checks = 0

    def check(self):
        self.checks += 1


def test_no_first_heartbeat_names_the_whole_wait():
    """Waited a second at a time (checking the processes between), the timeout names the whole
    wait, not the last slice of it ('within 0 s')."""
    sitl = _Running()
    with pytest.raises(LinkError) as err:
        _first_heartbeat(_SilentLink(), sitl, 2.5)
    assert "within 2 s" not in str(err.value) and "within 0 s" not in str(err.value)
    assert "within 2.5 s" in str(err.value), err.value
    assert sitl.checks >= 3
