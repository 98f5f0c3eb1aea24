"""Seeded garbage for the autopilot's sockets, and a process that sends it at a set rate.

:func:`datagrams` makes a pool of datagrams of eight kinds, every one of which the autopilot must
ignore without a change to the flight:

``random``      random bytes, 1 to 300 of them (some start with a MAVLink magic byte)
``truncated``   a valid MAVLink 2 frame cut short
``bad_crc``     a valid frame with a flipped CRC or payload byte
``mavlink1``    MAVLink 1 frames: intact ones addressed to another system, and broken ones
``unknown_id``  MAVLink 2 frames of message ids no dialect here defines
``other``       intact MAVLink 2 frames for someone else: commands, parameter and mission
                messages addressed to other systems or to another of our components, and other
                vehicles' telemetry (a forced disarm to system 2 among them)
``several``     several of the above in one datagram (a frame for someone else, then garbage)
``hil_state``   (the HIL socket only) an intact HIL_STATE_QUATERNION from a stranger, upside
                down and far in the future

Run as a program it sends a pool to each target in turn, ``--rate`` datagrams a second to each,
and prints what it sent as one JSON line when done (or stopped)::

    python tests/fuzz_frames.py --target 127.0.0.1:18571 --target 127.0.0.1:40000:hil \\
        --rate 10000 --seconds 30 --seed 1
"""
from __future__ import annotations

import argparse
import json
import random
import signal
import socket
import sys
import time
from collections import Counter

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["KINDS", "datagrams", "send"]

M = mavlink
KINDS = ("random", "truncated", "bad_crc", "mavlink1", "unknown_id", "other", "several")
OUR_SYSTEM = 1
STRANGER = (200, 1)             # sender of the frames for someone else


def _pack(msg, sysid: int = STRANGER[0], compid: int = STRANGER[1], v1: bool = False) -> bytes:
    mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if v1:
        mav.WIRE_PROTOCOL_VERSION = "1.0"
        return bytes(msg.pack(mav, force_mavlink1=True))
    return bytes(msg.pack(mav))


def _for_others(rng: random.Random) -> list:
    """Intact messages that are not for us (another system, another component) or that only
    tell us about another vehicle."""
    other = rng.choice([0x02, 0x03, 0x2A, 0xFE])
    comp = rng.choice([0x32, 0x64, 0xC8])
    return [
        M.MAVLink_command_long_message(other, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196,
                                       0, 0, 0, 0, 0),
        M.MAVLink_command_long_message(OUR_SYSTEM, comp, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0,
                                       21196, 0, 0, 0, 0, 0),
        M.MAVLink_command_long_message(other, 0, M.MAV_CMD_NAV_LAND, 0, 0, 0, 0, 0, 0, 0, 0),
        M.MAVLink_param_set_message(other, 1, b"MAV_0_RATE", 1.0, M.MAV_PARAM_TYPE_INT32),
        M.MAVLink_param_set_message(OUR_SYSTEM, comp, b"POS_KP_X", 9.0, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_mission_count_message(other, 1, 3, 0),
        M.MAVLink_mission_clear_all_message(other, 1, 0),
        M.MAVLink_set_mode_message(other, 1, 0x5A000000),
        M.MAVLink_heartbeat_message(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4, 0x81, 0, 4, 3),
        M.MAVLink_attitude_message(rng.randrange(1 << 31), 3.0, -1.0, 0.5, 0, 0, 0),
    ]


def _frame(rng: random.Random) -> bytes:
    """One intact MAVLink 2 frame for someone else."""
    return _pack(rng.choice(_for_others(rng)), sysid=rng.choice([200, 42, 7, 255]))


def _one(kind: str, rng: random.Random) -> bytes:
    if kind == "random":
        data = bytearray(rng.randbytes(rng.randint(1, 300)))
        if rng.random() < 0.5:
            data[0] = rng.choice([0xFD, 0xFE])
        return bytes(data)
    if kind == "truncated":
        frame = _frame(rng)
        return frame[:rng.randint(1, len(frame) - 1)]
    if kind == "bad_crc":
        frame = bytearray(_frame(rng))
        where = rng.choice([len(frame) - 1, len(frame) - 2, rng.randint(10, len(frame) - 3)])
        frame[where] ^= rng.randint(1, 255)
        return bytes(frame)
    if kind == "mavlink1":
        frame = _pack(rng.choice(_for_others(rng)), sysid=rng.choice([200, 42]), v1=True)
        if rng.random() < 0.5:
            return frame
        broken = bytearray(frame)
        broken[-1] ^= 0xFF
        return bytes(broken[:rng.randint(1, len(broken))])
    if kind == "unknown_id":
        payload = rng.randbytes(rng.randint(0, 40))
        msgid = rng.choice([4242, 60000, 1 << 20, (1 << 24) - 1])
        head = bytes([0xFD, len(payload), 0, 0, rng.randrange(256), 200, 1,
                      msgid & 0xFF, (msgid >> 8) & 0xFF, msgid >> 16])
        return head + payload + rng.randbytes(2)
    if kind == "several":
        return _frame(rng) + _one(rng.choice(["random", "truncated", "bad_crc"]), rng)
    if kind == "other":
        return _frame(rng)
    if kind == "hil_state":
        return _pack(M.MAVLink_hil_state_quaternion_message(
            10**10 + rng.randrange(10**6), [0.0, 1.0, 0.0, 0.0], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
            0, 0, 0, 0), sysid=1, compid=51)
    raise ValueError(f"no fuzz kind {kind!r}")


def datagrams(rng: random.Random, n: int, hil: bool = False) -> list:
    """``n`` datagrams ``(kind, bytes)`` of the kinds above in random order (``hil``: with
    ``hil_state`` too)."""
    kinds = KINDS + (("hil_state",) if hil else ())
    out = []
    for _ in range(n):
        kind = rng.choice(kinds)
        out.append((kind, _one(kind, rng)))
    return out


def send(targets, rate_per_target: float, seconds: float, seed: int, pool: int = 2000,
         stop=lambda: False) -> dict:
    """Send pools of fuzz to ``targets`` ``[(host, port, is_hil)]`` for ``seconds`` of wall
    time at ``rate_per_target`` datagrams a second each; what was sent, by target and kind."""
    rng = random.Random(seed)
    pools = [datagrams(rng, pool, hil) for _, _, hil in targets]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    sent = [Counter() for _ in targets]
    refused = 0
    start = time.monotonic()
    k = 0
    while not stop():
        now = time.monotonic()
        if now - start >= seconds:
            break
        # At most 5 ms' worth a round, so ``stop`` is seen even by a sender slower
        # than the rate (it then sends flat out); the pools go out in order either way.
        due = min(int((now - start) * rate_per_target) + 1,
                  k + max(1, int(rate_per_target * 5e-3)))
        while k < due:
            for i, (host, port, _) in enumerate(targets):
                kind, data = pools[i][k % pool]
                try:
                    sock.sendto(data, (host, port))
                    sent[i][kind] += 1
                except BlockingIOError:
                    refused += 1          # our own send buffer full: not sent, not counted
                except OSError:
                    refused += 1          # an ICMP refusal from an earlier datagram
            k += 1
        try:
            while True:
                sock.recv(65536)          # telemetry to us (we are a peer now): thrown away
        except OSError:
            pass
        time.sleep(0.001)
    sock.close()
    return {"targets": [f"{h}:{p}" + (":hil" if hil else "") for h, p, hil in targets],
            "sent": [dict(c) for c in sent], "total": sum(sum(c.values()) for c in sent),
            "not_sent": refused, "seconds": round(time.monotonic() - start, 3)}


def _target(text: str):
    parts = text.split(":")
    if len(parts) not in (2, 3) or not parts[1].isdigit() or parts[2:] not in ([], ["hil"]):
        raise argparse.ArgumentTypeError(f"HOST:PORT or HOST:PORT:hil expected, not {text!r}")
    return (parts[0], int(parts[1]), parts[2:] == ["hil"])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Send seeded garbage to UDP ports.")
    parser.add_argument("--target", type=_target, action="append", required=True,
                        metavar="HOST:PORT[:hil]")
    parser.add_argument("--rate", type=float, default=1000.0, help="datagrams/s to each target")
    parser.add_argument("--seconds", type=float, default=10.0, help="wall time")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    stopped = []
    signal.signal(signal.SIGTERM, lambda *_: stopped.append(1))
    print("fuzzing", flush=True)
    report = send(args.target, args.rate, args.seconds, args.seed, stop=lambda: bool(stopped))
    print(json.dumps(report), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
