"""Reporting messages the ground-station links rejected for their signature (``--signing-key``).

Each rejection is counted; the count travels in SYS_STATUS ``errors_count1`` (an
"autopilot-specific" error counter that QGroundControl's MAVLink inspector and MAVProxy's
``status`` show; 0 while signing is off, as before), and a STATUSTEXT says what was rejected, at
most once a second of **wall time**: the limit protects the link and the person reading it, who
both live in wall time (at ``--speed max`` a simulated second can be a twentieth of one), and it
must work while no simulator runs and simulation time stands still.
"""
from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["SigningReport", "TEXT_INTERVAL_S"]

TEXT_INTERVAL_S = 1.0
"""Shortest wall-time interval between two STATUSTEXTs about rejected messages."""


class SigningReport:
    """Counts rejected messages and tells the ground station about them.

    Attributes
    ----------
    total : int
        Messages rejected since start, every link.
    statustext : callable
        ``statustext(severity, text)``; the router sets it to its :class:`StatusText`.
    """

    def __init__(self, statustext: Callable[[int, str], None] | None = None):
        self.total = 0
        self.statustext = statustext
        self._unreported = 0
        self._last_what = ""
        self._last_text_s = -math.inf

    def rejected(self, count: int, what: str, now_wall_s: float) -> None:
        """``count`` messages were rejected; ``what`` names the last one (its message name)."""
        self.total += count
        self._unreported += count
        self._last_what = what
        self.poll(now_wall_s)

    def poll(self, now_wall_s: float) -> None:
        """Send the STATUSTEXT of rejections not yet reported, if a second has passed."""
        if not self._unreported or now_wall_s - self._last_text_s < TEXT_INTERVAL_S \
                or self.statustext is None:
            return
        # One chunk (50 characters) for the common messages: a ground station that does not
        # join chunks still shows it whole.
        self.statustext(mavlink.MAV_SEVERITY_WARNING,
                        f"Signing: rejected {self._unreported} ({self.total} in all), last "
                        f"{self._last_what}")
        self._unreported = 0
        self._last_text_s = now_wall_s

    def counted(self, build):
        """The SYS_STATUS builder ``build`` with ``errors_count1`` set to :attr:`total`."""
        def sys_status(now_sim_us: int):
            msg = build(now_sim_us)
            if msg is not None:
                msg.errors_count1 = min(self.total, 0xFFFF)
            return msg
        return sys_status
