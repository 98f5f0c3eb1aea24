"""A Foxglove WebSocket protocol client on the ``websockets`` package, as the tests of the live view
speak it: the server's advertisements, subscriptions by topic, and binary message-data frames
(opcode 1: subscription id uint32, log time uint64 ns, payload; little-endian), as the protocol's
specification (foxglove/ws-protocol, docs/spec.md) lays out.

It offers both names of the protocol: ``foxglove.websocket.v1``, the specification's, and
``foxglove.sdk.v1``, the same protocol under the name the Foxglove SDK's server (0.30) accepts
alone (it answers HTTP 400 to the old name; docs/logs.md, "Watching a flight live")."""
from __future__ import annotations

import asyncio
import json
import struct
import threading
import time

import websockets

SUBPROTOCOLS = ("foxglove.websocket.v1", "foxglove.sdk.v1")
MESSAGE_DATA = 0x01


async def _connect(url: str, wall_timeout_s: float):
    """Connect, retrying while the server is not up yet (wall clock)."""
    deadline = time.monotonic() + wall_timeout_s
    while True:
        try:
            return await websockets.connect(url, subprotocols=list(SUBPROTOCOLS), max_size=None,
                                            open_timeout=5)
        except (OSError, websockets.exceptions.InvalidHandshake):
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)


async def collect(url: str, topics: set[str], wall_timeout_s: float = 60.0,
                  misbehave: bool = False, abort_after: int | None = None,
                  connected: threading.Event | None = None) -> dict:
    """Subscribe to ``topics`` as they are advertised and take every message until the server
    closes the connection (or, with ``abort_after``, drop the connection without a close frame
    once that many messages arrived). ``misbehave``: send garbage first (text that is not JSON,
    JSON that is no operation, a binary frame of an unknown opcode) and subscribe to channels
    that do not exist. ``connected``: set once connected. Returns {"subprotocol", "channels"
    (id -> advertisement), "messages" [(topic, log_time_ns, payload)], "server_info"}."""
    ws = await _connect(url, wall_timeout_s)
    if connected is not None:
        connected.set()
    out = {"subprotocol": ws.subprotocol, "channels": {}, "messages": [], "server_info": None,
           "events": []}
    subscriptions: dict[int, str] = {}
    if misbehave:
        await ws.send("this is not JSON {")
        await ws.send(json.dumps({"op": "no-such-op", "x": [1, 2]}))
        await ws.send(b"\xfe\x00\x01garbage")
        await ws.send(json.dumps({"op": "subscribe",
                                  "subscriptions": [{"id": 900, "channelId": 987654}]}))
        await ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [12345]}))
    deadline = time.monotonic() + wall_timeout_s
    try:
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "serverInfo":
                    out["server_info"] = msg
                elif msg.get("op") in ("unadvertise", "status"):
                    out["events"].append(msg)
                elif msg.get("op") == "advertise":
                    out["events"].append({"op": "advertise",
                                          "ids": [c["id"] for c in msg["channels"]]})
                    new = []
                    for channel in msg["channels"]:
                        out["channels"][channel["id"]] = channel
                        if channel["topic"] in topics:
                            sub_id = len(subscriptions) + 1
                            subscriptions[sub_id] = channel["topic"]
                            new.append({"id": sub_id, "channelId": channel["id"]})
                    if new:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                continue
            if frame[0] != MESSAGE_DATA:
                continue
            sub_id, log_time_ns = struct.unpack_from("<IQ", frame, 1)
            out["messages"].append((subscriptions[sub_id], log_time_ns, bytes(frame[13:])))
            if abort_after is not None and len(out["messages"]) >= abort_after:
                ws.transport.abort()       # gone, mid-flight, without a close handshake
                return out
    except websockets.exceptions.ConnectionClosed:
        pass
    await ws.close()
    return out


class ClientThread(threading.Thread):
    """:func:`collect` in a thread of its own, for a test that runs a flight meanwhile."""

    def __init__(self, url: str, topics: set[str], **kwargs):
        super().__init__(daemon=True)
        self.connected = threading.Event()
        self.args, self.kwargs = (url, topics), kwargs | {"connected": self.connected}
        self.result = None
        self.error = None

    def run(self) -> None:
        try:
            self.result = asyncio.run(collect(*self.args, **self.kwargs))
        except BaseException as exc:      # re-raised in the test by result_or_raise
            self.error = exc

    def result_or_raise(self, wall_timeout_s: float) -> dict:
        self.join(wall_timeout_s)
        if self.is_alive():
            raise AssertionError(f"the client did not finish within {wall_timeout_s} s")
        if self.error is not None:
            raise self.error
        return self.result
