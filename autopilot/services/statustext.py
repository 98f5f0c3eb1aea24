"""STATUSTEXT: human-readable notices to the ground station, split into 50-character chunks.

Short texts go out as one message with ``id = 0``. Longer ones are split into chunks that share
a non-zero ``id`` and count ``chunk_seq`` from 0, as the MAVLink guide describes; the receiver
knows the text is complete at the chunk that holds a NUL, so a text whose length is an exact
multiple of 50 gets an extra, empty chunk. Texts are ASCII on the wire (pymavlink decodes the
field as ASCII); other characters become ``?``.
"""
from __future__ import annotations

from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["StatusText", "TEXT_LEN", "MAX_CHUNKS"]

TEXT_LEN = 50
"""Characters per STATUSTEXT."""
MAX_CHUNKS = 10
"""Longest text sent, in chunks (499 characters and the NUL); longer ones are cut, ending '...'."""


class StatusText:
    """Sends STATUSTEXT messages through ``send``.

    Parameters
    ----------
    send : callable
        ``send(msg)`` with a pymavlink message object; the daemon packs and transmits it.

    Examples
    --------
    >>> sent = []
    >>> StatusText(sent.append)(mavlink.MAV_SEVERITY_WARNING, "Arming denied: no HIL data")
    >>> sent[0].text, sent[0].id
    ('Arming denied: no HIL data', 0)
    """

    def __init__(self, send: Callable[[mavlink.MAVLink_message], None]):
        self._send = send
        self._last_id = 0

    def __call__(self, severity: int, text: str) -> None:
        """Send ``text`` with ``MAV_SEVERITY`` ``severity``."""
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= TEXT_LEN:
            self._send(mavlink.MAVLink_statustext_message(severity, raw, 0, 0))
            return
        if len(raw) >= TEXT_LEN * MAX_CHUNKS:
            raw = raw[:TEXT_LEN * MAX_CHUNKS - 4] + b"..."   # one byte left for the NUL
        self._last_id = self._last_id % 0xFFFF + 1          # 1..65535: 0 means "not chunked"
        chunks = [raw[i:i + TEXT_LEN] for i in range(0, len(raw), TEXT_LEN)]
        if len(chunks[-1]) == TEXT_LEN:
            chunks.append(b"")                              # carries the terminating NUL
        for seq, chunk in enumerate(chunks):
            self._send(mavlink.MAVLink_statustext_message(severity, chunk, self._last_id, seq))
