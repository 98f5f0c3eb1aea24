"""Export a recorder log (MCAP) to ``.tlog`` and to CSV.

``.tlog``: each record is an 8-byte big-endian microsecond timestamp followed by the
MAVLink frame exactly as recorded (from ``_raw``), in recording order; pymavlink's
``mavutil.mavlink_connection(path)`` and ``mavlogdump.py`` read it. The timestamp is
Unix wall-clock time by default (what every tlog tool expects) or simulation time
(``time_base="sim"``, dates in 1970). Its two low bits carry the link's index in the
log, as MAVProxy does for multi-link logs (pymavlink exposes it as ``msg._link``).

CSV: one file per (link, message type), ``<out_dir>/<link>/<MESSAGE>.csv``, because
message types share no columns and one wide file would be mostly empty. Columns:
``t_s`` (simulation time, s), ``wall_time_s`` (Unix time, s), then the MAVLink fields
in pymavlink's order, array fields expanded as ``name[0]``, ``name[1]``, ... Floats
are written in Python's shortest exact form; NaN (and infinities, which JSON cannot
hold) as ``nan``.
"""

from __future__ import annotations

import csv
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gcs_tools.logreader import LogError, LogStream

__all__ = ["ExportSummary", "export_tlog", "export_csv"]

_TLOG_TIME = struct.Struct(">Q")
_LINK_BITS = 0b11  # tlog timestamps keep the link index in their two low bits


@dataclass
class ExportSummary:
    """What an export wrote.

    Attributes
    ----------
    paths : list of Path
        Files written.
    messages : int
        Messages written.
    complete : bool
        False when the log was cut (a killed recorder): everything readable was
        exported.
    """

    paths: list[Path] = field(default_factory=list)
    messages: int = 0
    complete: bool = True


def export_tlog(
    mcap_path: str | os.PathLike,
    tlog_path: str | os.PathLike,
    link: str | None = None,
    time_base: str = "wall",
) -> ExportSummary:
    """Write a ``.tlog`` of a recorder log, byte-exact frames in recording order.

    Parameters
    ----------
    mcap_path : path-like
        Recorder log.
    tlog_path : path-like
        Output, overwritten.
    link : str, optional
        Only this link (index 0); default all, indexed in order of appearance (at
        most four: the index has two bits).
    time_base : {"wall", "sim"}
        Timestamp source: Unix wall-clock time at recording, or simulation time.

    Returns
    -------
    ExportSummary

    Raises
    ------
    LogError
        Unreadable log, unknown ``link``, more than four links.
    ValueError
        Unknown ``time_base``.
    """
    if time_base not in ("wall", "sim"):
        raise ValueError(f"time_base must be 'wall' or 'sim', not {time_base!r}")
    stream = LogStream(mcap_path)
    summary = ExportSummary([Path(tlog_path)])
    with open(tlog_path, "wb") as out:
        for msg in stream:
            if link is not None and msg.link != link:
                continue
            index = 0 if link is not None else stream.links.index(msg.link)
            if index > _LINK_BITS:
                raise LogError(f"{mcap_path}: more than four links; export them one at a time")
            time_ns = msg.publish_time_ns if time_base == "wall" else msg.log_time_ns
            out.write(_TLOG_TIME.pack((time_ns // 1000) & ~_LINK_BITS | index))
            out.write(msg.raw)
            summary.messages += 1
    if link is not None and link not in stream.links:
        raise LogError(f"{mcap_path} has no link {link!r} (it has {stream.links})")
    summary.complete = stream.complete
    return summary


def _cell(value: Any) -> str:
    if value is None:
        return "nan"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _header(schema: dict, first: dict[str, Any]) -> list[tuple[str, int]]:
    """(field, array length or 0) in pymavlink's field order."""
    names = [n for n in schema.get("properties", first) if n != "_raw"]
    return [(n, len(first[n]) if isinstance(first[n], list) else 0) for n in names]


def export_csv(mcap_path: str | os.PathLike, out_dir: str | os.PathLike) -> ExportSummary:
    """Write one CSV file per (link, message type) of a recorder log.

    Parameters
    ----------
    mcap_path : path-like
        Recorder log.
    out_dir : path-like
        Directory; ``<out_dir>/<link>/<MESSAGE>.csv`` are created or overwritten.

    Returns
    -------
    ExportSummary

    Raises
    ------
    LogError
        Unreadable log.
    """
    stream = LogStream(mcap_path)
    summary = ExportSummary()
    writers: dict[tuple[str, str], tuple[Any, Any, list[tuple[str, int]]]] = {}
    try:
        for msg in stream:
            key = (msg.link, msg.name)
            if key not in writers:
                path = Path(out_dir) / (msg.link or "_") / f"{msg.name}.csv"
                path.parent.mkdir(parents=True, exist_ok=True)
                f = open(path, "w", newline="", encoding="utf-8")
                columns = _header(stream.schemas.get(msg.name, {}), msg.fields)
                writer = csv.writer(f)
                writer.writerow(
                    ["t_s", "wall_time_s"]
                    + [
                        f"{n}[{i}]" if length else n
                        for n, length in columns
                        for i in range(max(length, 1))
                    ]
                )
                writers[key] = (f, writer, columns)
                summary.paths.append(path)
            _, writer, columns = writers[key]
            row = [repr(msg.log_time_ns / 1e9), repr(msg.publish_time_ns / 1e9)]
            for name, length in columns:
                value = msg.fields.get(name)
                if length:
                    row.extend(_cell(v) for v in value)
                else:
                    row.append(_cell(value))
            writer.writerow(row)
            summary.messages += 1
    finally:
        for f, _, _ in writers.values():
            f.close()
    summary.complete = stream.complete
    return summary
