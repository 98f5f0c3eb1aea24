"""Recorder throughput on the autopilot's traffic mix; and how much a SIGKILL loses.

Usage: ``python benchmarks/recorder_throughput.py [sim_seconds] [kills]``
       ``python benchmarks/recorder_throughput.py --writers [sim_seconds] [rounds]``

One simulated second of traffic, as the autopilot logs it (docs/contracts.md): 1000
HIL_STATE_QUATERNION and 1000 HIL_ACTUATOR_CONTROLS (HIL link), 200
ACTUATOR_OUTPUT_STATUS, 50 each of SIM_STATE, TRUTH, DIST_EST, ATTITUDE_TARGET and
POSITION_TARGET_LOCAL_NED (GCS link): 2450 messages. Values vary with noise so
compression is not flattered. Messages are parsed from bytes first (as the
recorder gets them); only ``Recorder.record`` is timed.

``--writers`` compares three MCAP writers on the records the recorder writes for that traffic
(its JSON text, channels and schemas, taken through ``Recorder.taps``): the project's
``dobc_sitl_shared/mcap_writer.py``, the ``mcap`` package's ``Writer`` and the Foxglove SDK's
(``foxglove.open_mcap`` with ``Channel.log``), each with 64 KiB zstd chunks, the best of
``rounds``; each file is read back with the ``mcap`` package's reader and must hold the same
messages.

The kill test runs a child recording as fast as it can (64 KiB chunks fill every few
ms) and at about 1 kHz (the 0.5 s timed flush is what bounds the loss), SIGKILLs it
after 3 s and reports how much wall time (and how many messages) at the end could
not be read.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from dobc_sitl_shared.recorder import Recorder  # noqa: E402
from gcs_tools.logreader import read_log  # noqa: E402


def traffic(sim_seconds: int, seed: int = 0) -> list[tuple[object, str]]:
    rng = np.random.default_rng(seed)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = mavlink.MAVLink(None)

    def wire(msg: object) -> object:
        return parser.parse_char(bytes(msg.pack(mav)))

    out = []
    for k in range(sim_seconds * 1000):
        t_us = 1000 * k
        r = rng.normal(size=16)
        out.append(
            (
                wire(
                    mavlink.MAVLink_hil_state_quaternion_message(
                        t_us,
                        list(r[:4] * 0.01 + [1, 0, 0, 0]),
                        *r[4:7],
                        473977419 + int(r[7] * 50),
                        85455939 + int(r[8] * 50),
                        500000 + int(r[9] * 100),
                        int(r[10] * 10),
                        int(r[11] * 10),
                        int(r[12] * 10),
                        0,
                        0,
                        0,
                        0,
                        -981,
                    )
                ),
                "hil",
            )
        )
        out.append(
            (
                wire(
                    mavlink.MAVLink_hil_actuator_controls_message(
                        t_us, list(0.5 + 0.01 * r[:4]) + [0.0] * 12, 128, 1
                    )
                ),
                "hil",
            )
        )
        if k % 5 == 0:
            out.append(
                (
                    wire(
                        mavlink.MAVLink_actuator_output_status_message(
                            t_us, 15, list(1500 + 30 * r[:4]) + [0.0] * 28
                        )
                    ),
                    "gcs",
                )
            )
        if k % 20 == 0:
            out.append(
                (
                    wire(
                        mavlink.MAVLink_sim_state_message(
                            *(r[:4] * 0.01 + [1, 0, 0, 0]),
                            *r[4:13],
                            47.39774,
                            8.54559,
                            500.0 + r[13],
                            0,
                            0,
                            *r[13:16],
                            473977419,
                            85455939,
                        )
                    ),
                    "gcs",
                )
            )
            out.append(
                (
                    wire(
                        mavlink.MAVLink_debug_float_array_message(
                            t_us, b"TRUTH", 1, list(r[:14] * 1e-3) + [0.0] * 44
                        )
                    ),
                    "gcs",
                )
            )
            out.append(
                (
                    wire(
                        mavlink.MAVLink_debug_float_array_message(
                            t_us, b"DIST_EST", 2, list(r[:3] * 1e-4) + [0.0] * 55
                        )
                    ),
                    "gcs",
                )
            )
            out.append(
                (
                    wire(
                        mavlink.MAVLink_attitude_target_message(
                            k, 7, list(r[:4] * 0.01 + [1, 0, 0, 0]), 0, 0, 0, 0.5
                        )
                    ),
                    "gcs",
                )
            )
            out.append(
                (
                    wire(
                        mavlink.MAVLink_position_target_local_ned_message(
                            k, 1, 2552, *r[:3], 0, 0, 0, 0, 0, 0, 0, 0
                        )
                    ),
                    "gcs",
                )
            )
    return out


def throughput(sim_seconds: int) -> None:
    msgs = traffic(sim_seconds)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.mcap"
        rec = Recorder(path)
        start = time.perf_counter()
        for msg, link in msgs:
            rec.record(msg, link)
        elapsed = time.perf_counter() - start
        rec.finish()
        size = path.stat().st_size
        start = time.perf_counter()
        read_log(path)
        read_s = time.perf_counter() - start
    rate = len(msgs) / elapsed
    print(
        f"{len(msgs)} messages ({sim_seconds} s of sim traffic): record {rate:,.0f} msg/s "
        f"({rate / 2450:.1f}x real time at 2450 msg/s), {size / len(msgs):.1f} B/msg on disk, "
        f"read_log {len(msgs) / read_s:,.0f} msg/s"
    )


def _records(sim_seconds: int):
    """The (channels, messages) a Recorder writes for :func:`traffic`: {id: ChannelSpec} and
    [(channel id, log time, data)]."""
    msgs = traffic(sim_seconds)
    with tempfile.TemporaryDirectory() as tmp:
        rec = Recorder(Path(tmp) / "taps.mcap")
        out = []
        rec.taps.append(lambda channel_id, log_time, data: out.append((channel_id, log_time,
                                                                        data)))
        for msg, link in msgs:
            rec.record(msg, link)
        rec.finish()
    return rec.channels, out


def _ours(path, channels, records) -> None:
    from dobc_sitl_shared.mcap_writer import ChunkedWriter
    with open(path, "wb") as f:
        writer = ChunkedWriter(f, chunk_size=64 * 1024)
        writer.start()
        ids = {}
        for cid, spec in channels.items():
            schema = writer.register_schema(spec.schema_name, spec.schema_encoding, spec.schema_data)
            ids[cid] = writer.register_channel(spec.topic, spec.message_encoding, schema,
                                               spec.metadata)
        now = time.time_ns()
        for cid, log_time, data in records:
            writer.add_message(ids[cid], log_time, data, now)
        writer.finish()


def _mcap_package(path, channels, records) -> None:
    from mcap.writer import CompressionType, Writer
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=64 * 1024, compression=CompressionType.ZSTD)
        writer.start()
        ids = {}
        for cid, spec in channels.items():
            schema = writer.register_schema(spec.schema_name, spec.schema_encoding, spec.schema_data)
            ids[cid] = writer.register_channel(spec.topic, spec.message_encoding, schema,
                                               spec.metadata)
        now = time.time_ns()
        for cid, log_time, data in records:
            writer.add_message(ids[cid], log_time, data, now)
        writer.finish()


def _foxglove_sdk(path, channels, records) -> None:
    import foxglove
    from foxglove.mcap import MCAPWriteOptions
    context = foxglove.Context()
    writer = foxglove.open_mcap(path, allow_overwrite=True, context=context,
                                writer_options=MCAPWriteOptions(chunk_size=64 * 1024))
    out = {cid: foxglove.Channel(spec.topic, message_encoding=spec.message_encoding,
                                 schema=foxglove.Schema(name=spec.schema_name,
                                                        encoding=spec.schema_encoding,
                                                        data=spec.schema_data),
                                 metadata=spec.metadata, context=context)
           for cid, spec in channels.items()}
    for cid, log_time, data in records:
        out[cid].log(data, log_time=log_time)
    writer.close()


def writers(sim_seconds: int, rounds: int) -> None:
    from mcap.reader import make_reader
    channels, records = _records(sim_seconds)
    expected = sorted((channels[c].topic, t, d) for c, t, d in records)
    with tempfile.TemporaryDirectory() as tmp:
        for name, write in (("project (mcap_writer.py)", _ours), ("mcap package", _mcap_package),
                            ("Foxglove SDK", _foxglove_sdk)):
            path = Path(tmp) / "w.mcap"
            best = min(_timed(write, path, channels, records) for _ in range(rounds))
            with open(path, "rb") as f:
                got = sorted((ch.topic, m.log_time, bytes(m.data))
                             for _, ch, m in make_reader(f).iter_messages())
            same = "same messages" if got == expected else "MESSAGES DIFFER"
            print(f"{name:26s} {best * 1e6 / len(records):5.2f} us a message "
                  f"({len(records) / best:,.0f} msg/s), {path.stat().st_size / len(records):5.1f} "
                  f"B/msg on disk; the mcap reader reads it back: {same}")


def _timed(write, path, channels, records) -> float:
    start = time.perf_counter()
    write(path, channels, records)
    return time.perf_counter() - start


CHILD = """
import sys, time
from pymavlink.dialects.v20 import common as mavlink
from dobc_sitl_shared.recorder import Recorder
rec = Recorder(sys.argv[1])
mav = mavlink.MAVLink(None, 1, 1)
k = 0
while True:
    msg = mavlink.MAVLink_hil_state_quaternion_message(k, [1, 0, 0, 0], *[0] * 14)
    msg.pack(mav)
    rec.record(msg, "hil", log_time_ns=time.monotonic_ns())
    if k == 0:
        print("ready", flush=True)
    k += 1
    if float(sys.argv[2]):
        time.sleep(float(sys.argv[2]))
"""


def kill_loss(runs: int, pause_s: float) -> None:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs):
            path = Path(tmp) / f"killed{run}.mcap"
            child = subprocess.Popen(
                [sys.executable, "-c", CHILD, str(path), str(pause_s)],
                stdout=subprocess.PIPE,
                env=env,
            )
            child.stdout.readline()
            time.sleep(3.0)
            kill_ns = time.monotonic_ns()
            child.send_signal(signal.SIGKILL)
            child.wait()
            log = read_log(path)
            table = log.tables_for("hil")["HIL_STATE_QUATERNION"]
            kept = len(table["t_s"])
            rate = kept / (table["t_s"][-1] - table["t_s"][0])
            lost_s = (kill_ns - table["t_s"][-1] * 1e9) / 1e9
            print(
                f"SIGKILL after 3 s: {kept} messages readable, "
                f"last one {lost_s:.3f} s before the kill "
                f"(about {lost_s * rate:.0f} messages lost at {rate:,.0f} msg/s); "
                f"{log.bytes_read}/{log.bytes_total} bytes readable"
            )


if __name__ == "__main__":
    if sys.argv[1:2] == ["--writers"]:
        writers(int(sys.argv[2]) if len(sys.argv) > 2 else 10,
                int(sys.argv[3]) if len(sys.argv) > 3 else 5)
        sys.exit(0)
    throughput(int(sys.argv[1]) if len(sys.argv) > 1 else 10)
    for pause_s in (0.0, 0.001):  # as fast as possible (chunks fill), and ~1 kHz (timed flushes)
        kill_loss(int(sys.argv[2]) if len(sys.argv) > 2 else 3, pause_s)
