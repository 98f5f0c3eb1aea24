"""Taking another campaign's rows of identical flights instead of flying them again.

Campaigns overlap: a factor level that is the default (``sensors.gyro.noise_density_deg_s_rthz:
0.01``, the vehicle file's own) flies exactly the flights of a campaign without that factor. A
SPEC's ``reuse`` key (or ``gcs campaign --reuse DIR``) names campaign folders; before flying, a
task whose flight's identity (:mod:`.identity`) matches a row there gets a copy of that row, with
its task fields set to this campaign's (``task_id``, ``scenario``, the factors), ``flight_id``,
and ``reused_from`` (``FOLDER:TASK_ID`` of the row it copies), and is not flown
(``docs/campaigns.md``, "Reusing another campaign's flights").

A row flown before rows carried ``flight_id`` gets it computed from its folder's ``spec.json``
(the scenarios, the factors in the SPEC's order, the SPEC's ``params``, read from the SPEC file
itself when ``spec.json`` is older than its ``params`` record) and the row's scenario, factors,
observer, seed and ``version``, and is taken only if those inputs with the SPEC's ``speed`` give
the row's own ``task_id`` back (a hash of the same scenario contents, parameters and version): a
row flown before its scenario file or its SPEC's ``params`` changed is not given the identity of
a flight it was not. A failed row (an error, not a flight) is never taken.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from dobc_sitl_shared.config import ConfigError, load_yaml

from .identity import flight_id, sitl_configs

__all__ = ["Source", "sources", "take", "summary", "METRIC_COLUMNS"]

METRIC_COLUMNS = ("controller", "estimator", "sensing")
"""Columns the metrics write for every flight (what the autopilot reports it flew) that a SPEC
may also have as factors: a copied row keeps them even where the source's factor of that name is
not one of this campaign's."""


@dataclass
class Source:
    """One campaign folder to take rows from, its rows indexed by flight identity.

    Attributes
    ----------
    folder : Path
        As named (a bare name resolved beside the campaign's folder).
    rows : dict
        ``flight_id`` -> row, for its rows that are flights (not failed) with an identity.
    factors : tuple of str
        The folder's factor names (its ``spec.json``): columns a copied row drops when they are
        not this campaign's factors.
    unidentified : int
        Rows whose identity could not be computed (no ``version``, a scenario or SPEC no longer
        there): never taken.
    missing : bool
        A SPEC's ``reuse`` folder that does not exist (yet): nothing to take, said in the summary.
    """

    folder: Path
    rows: dict = field(default_factory=dict)
    factors: tuple = ()
    unidentified: int = 0
    missing: bool = False


def sources(spec, out: Path, extra=()) -> list[Source]:
    """The campaign folders of the SPEC's ``reuse`` key and of ``--reuse`` (``extra``), loaded.

    A bare name is a folder beside ``out``; anything with a ``/`` is a path (relative to the
    working directory). Each must be a campaign folder (its ``spec.json``) other than ``out``;
    an error names the SPEC file and the key (``reuse[i]``), or ``--reuse``. A SPEC's folder that
    does not exist at all is not an error (the campaign it names has not been flown into that
    place yet, e.g. a user's own ``--out``): it is a :class:`Source` with ``missing`` set, and the
    summary line says nothing was taken from it. A ``--reuse`` folder must exist.
    """
    from .engine import load_rows
    found, seen = [], set()
    entries = [(e, spec.path, f"reuse[{i}]") for i, e in enumerate(spec.reuse)]
    entries += [(e, "--reuse", e) for e in extra]
    for entry, where, key in entries:
        folder = out.parent / entry if "/" not in entry and entry not in (".", "..") \
            else Path(entry)
        if where != "--reuse" and not folder.exists():
            found.append(Source(folder, missing=True))
            continue
        if not (folder / "spec.json").is_file():
            raise ConfigError(where, key, f"{folder} is not a campaign folder (no spec.json "
                              f"there); a bare name is a folder beside {out}, else a path")
        if folder.resolve() == out.resolve():
            raise ConfigError(where, key, f"{folder} is this campaign's own folder")
        if folder.resolve() in seen:
            continue
        seen.add(folder.resolve())
        found.append(_load(folder, load_rows(folder)))
    return found


def _load(folder: Path, rows: dict) -> Source:
    record = json.loads((folder / "spec.json").read_text())
    source = Source(folder, factors=tuple(record.get("factors", {})))
    identify = _identifier(record)
    for row in rows.values():
        if row.get("failed"):
            continue
        fid = row.get("flight_id") or identify(row)
        if fid:
            source.rows.setdefault(fid, row)
        else:
            source.unidentified += 1
    return source


def _identifier(record: dict):
    """A function of a row of the campaign ``record`` (its ``spec.json``) giving its flight's
    identity, or None where the row or its SPEC no longer says enough."""
    from .spec import _apply, _scenario_file, _task_id
    configs, resolved, contents = sitl_configs(), {}, {}
    for entry in record.get("scenarios", []):
        try:
            name, data = _scenario_file(entry)
        except ConfigError:
            continue          # a scenario file gone since: its rows are not identified
        contents.setdefault(name, data)
    params, speed = record.get("params"), record.get("speed")
    if params is None or speed is None:   # a spec.json older than these records: the SPEC's own
        try:
            own = load_yaml(record["path"])
            params = own.get("params", {}) if params is None else params
            speed = str(own.get("speed", "max")) if speed is None else speed
        except (ConfigError, KeyError, OSError):
            params = None
    names = list(record.get("factors", {}))

    def identify(row: dict) -> str | None:
        if params is None or row.get("scenario") not in contents or "version" not in row \
                or any(n not in row for n in names):
            return None
        factors = {n: row[n] for n in names}
        try:
            scenario_yaml, factor_params = _apply(contents[row["scenario"]], factors)
            inputs = (scenario_yaml, row["observer"], row["seed"], {**params, **factor_params})
            # The inputs as they are now must be the row's own (its task_id hashes them).
            if _task_id(*inputs, speed, row["version"]) != row.get("task_id"):
                return None
            return flight_id(*inputs, row["version"], configs, resolved)
        except (ConfigError, KeyError, TypeError):
            return None
    return identify


def take(tasks: list, found: list[Source], factor_names) -> dict[str, dict]:
    """Copies of the rows of ``found`` whose flights are among ``tasks``, by task id.

    Each copy has the task's ``task_id``, ``scenario``, ``observer``, ``seed`` and factor
    columns, its ``flight_id``, and ``reused_from`` naming the folder and the task id it copies;
    the source's factor columns that are not among ``factor_names`` are dropped (but for
    :data:`METRIC_COLUMNS`). The first folder with the flight gives it.
    """
    taken = {}
    for task in tasks:
        if not task.flight_id:
            continue
        for source in found:
            row = source.rows.get(task.flight_id)
            if row is None:
                continue
            drop = {n for n in source.factors if n not in factor_names and n not in METRIC_COLUMNS}
            copy = {k: v for k, v in row.items() if k not in drop}
            copy.update(task_id=task.task_id, scenario=task.scenario, observer=task.observer,
                        seed=task.seed, **task.factors, flight_id=task.flight_id,
                        reused_from=f"{source.folder}:{row['task_id']}")
            taken[task.task_id] = copy
            break
    return taken


def _count_by_folder(taken: dict) -> dict[str, int]:
    counts: dict[str, int] = {}
    for row in taken.values():
        folder = row["reused_from"].rsplit(":", 1)[0]
        counts[folder] = counts.get(folder, 0) + 1
    return counts


def summary(taken: dict, found: list[Source], would: bool = False) -> str:
    """``12 flights reused from a (40 rows there), 0 from b (...)``: one line for the campaign."""
    counts = _count_by_folder(taken)
    parts = []
    for source in found:
        if source.missing:
            parts.append(f"0 from {source.folder} (not there: nothing flown into it yet)")
            continue
        extra = f", {source.unidentified} without an identity" if source.unidentified else ""
        parts.append(f"{counts.get(str(source.folder), 0)} from {source.folder} "
                     f"({len(source.rows)} identified flights there{extra})")
    verb = "would be reused" if would else "reused"
    return f"{len(taken)} flights {verb}: " + "; ".join(parts)
