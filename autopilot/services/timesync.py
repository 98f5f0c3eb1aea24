"""TIMESYNC: a ground station asks for our clock, which is simulation time.

The MAVLink guide's time synchronisation: a request carries ``tc1 = 0`` and the sender's own time
in ``ts1`` (ns); the answer echoes ``ts1`` and puts our time in ``tc1`` (ns). PX4 answers with its
boot time; ours is the simulation time of the last state answered, so a ground station reads
exactly which step the autopilot has reached (while the offboard lockstep holds a state, the
step before it). Answers (``tc1 != 0``) are not requests and are ignored.
"""
from __future__ import annotations

from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["TimeSync"]


class TimeSync:
    """Answers TIMESYNC requests with the simulation time.

    Parameters
    ----------
    send : callable
        ``send(msg)`` with a pymavlink message object.
    """

    HANDLED = frozenset({"TIMESYNC"})
    """Message types :meth:`handle` takes."""

    def __init__(self, send: Callable[[mavlink.MAVLink_message], None]):
        self._send = send

    def handle(self, msg: mavlink.MAVLink_message, now_sim_us: int, now_wall_s: float) -> None:
        """Answer one request; ``now_sim_us`` is the time of the last state answered, us."""
        if msg.tc1 == 0:
            self._send(mavlink.MAVLink_timesync_message(now_sim_us * 1000, msg.ts1))
