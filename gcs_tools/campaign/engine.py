"""Running a campaign's tasks on Dask (``dask.distributed``), resumably, and collecting the table.

No scheduler of our own: ``local`` starts a :class:`distributed.LocalCluster` (one single-threaded
worker process per core, since one lockstep SITL keeps about one core busy), an address connects
to a running ``dask scheduler`` whose workers may be on other machines. Tasks go out with
``client.submit`` and come back through ``as_completed``; a worker that dies takes only its
running task with it, which the scheduler gives to another worker (``allowed-failures``), and a
task whose function raises is retried (``retries``) -- the task function itself turns a failed
flight into a row, so that is for failures around it.

Every row is written to ``DIR/rows/<task_id>.json`` as it arrives, and the table
(``results.parquet``, ``results.csv``) is rebuilt from those files, so an interrupted campaign
keeps what it flew and a rerun flies only the tasks without a row.

With the SPEC's ``reuse`` key or ``--reuse`` (:mod:`.reuse`), a task whose flight another
campaign's folder already has gets that row, copied into ``rows/`` before anything flies, and is
not flown.

A SPEC with ``sequential`` (:mod:`.sequential`) flies each cell's first ``min_seeds`` seeds and
then, each time a cell's flights are all in and do not settle it, its next seed, added to the
running ``as_completed`` so that no worker waits for a round; a rerun counts the rows already in
``rows/``.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from . import reuse as reuse_rows
from .sequential import Plan, unknown_metrics
from .spec import CampaignSpec, Task, expand, load_spec

__all__ = ["run_campaign", "run_on_cluster", "load_rows", "write_table", "estimate_wall_s", "Progress",
           "SECONDS_PER_SIM_SECOND", "STARTUP_S", "TASK_RETRIES"]

SECONDS_PER_SIM_SECOND = 0.2
"""Wall seconds per simulated second of one flight at ``--speed max`` with one flight per core
(measured on this 2-core machine: the 140 s way-point flight in 27 to 29 s): for ``--dry-run``."""
STARTUP_S = 3.0
"""Wall seconds a flight spends starting its SITL, preparing and analysing its log."""
TASK_RETRIES = 2
"""Dask retries of a task whose function raised (a killed worker is rescheduled regardless)."""


def estimate_wall_s(tasks: list[Task], workers: int) -> float:
    """A rough wall time of ``tasks`` on ``workers`` single-flight workers, s."""
    per = [float(t.scenario_yaml.get("duration_s", 60.0)) * 1.2 * SECONDS_PER_SIM_SECOND
           + STARTUP_S for t in tasks]
    return sum(per) / max(1, min(workers, len(tasks))) if tasks else 0.0


class Progress:
    """Done, failed, remaining and time left: a redrawn bar on a terminal, lines otherwise.

    Parameters
    ----------
    total : int
        Tasks to run in this invocation.
    stream : file, optional
        Default: standard error.
    quiet : bool
    plan : sequential.Plan, optional
        A sequential campaign's plan: the remaining flights are a range, and the line says how
        many cells settled at which seed count.
    """

    def __init__(self, total: int, stream=None, quiet: bool = False, plan: Plan | None = None):
        stream = sys.stderr if stream is None else stream
        self.total, self.stream, self.quiet, self.plan = total, stream, quiet, plan
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.done = self.failed = self.diverged = 0
        self.t0 = time.monotonic()

    def _left(self) -> tuple[int, str, str]:
        """Flights left (the most), the total as text, the remaining as text."""
        if self.plan is None:
            left = self.total - self.done
            return left, str(self.total), f"{left} remaining"
        least, most = (len(b) for b in self.plan.bounds())
        return most, f"{self.done + least}-{self.done + most}", f"{least} to {most} remaining"

    def line(self) -> str:
        """The status text."""
        elapsed = time.monotonic() - self.t0
        left, total, remaining = self._left()
        eta = "-" if not self.done else f"{elapsed / self.done * left:.0f} s"
        bar = "#" * int(30 * self.done / max(1, self.done + left))
        text = (f"campaign [{bar:<30}] {self.done}/{total} done, {self.failed} failed, "
                f"{self.diverged} diverged, {remaining}, {elapsed:.0f} s elapsed, "
                f"about {eta} left" + (" at most" if self.plan is not None else ""))
        return text if self.plan is None else f"{text}; {self.plan.tally()}"

    def update(self, row: dict) -> None:
        """Count one finished row and show the status."""
        self.done += 1
        self.failed += bool(row.get("failed"))
        self.diverged += bool(row.get("diverged"))
        if self.quiet:
            return
        if self.tty:
            self.stream.write("\r" + self.line()[:150].ljust(150))
            if self._left()[0] == 0:            # nothing left, even at most: the last line
                self.stream.write("\n")
        else:
            what = "FAILED: " + str(row.get("reason")) if row.get("failed") else \
                ("diverged" if row.get("diverged") else
                 "completed" if row.get("completed") else f"not completed: {row.get('reason')}")
            self.stream.write(f"[{self.done}/{self._left()[1]}] {row['scenario']} / {row['observer']} "
                              f"/ seed {row['seed']}: {what}  ({self.line()})\n")
        self.stream.flush()


def load_rows(out_dir: str | Path) -> dict[str, dict]:
    """The rows already in a campaign folder, by task id."""
    rows = {}
    folder = Path(out_dir) / "rows"
    if folder.is_dir():
        for f in sorted(folder.glob("*.json")):
            try:
                row = json.loads(f.read_text())
            except (OSError, ValueError):
                continue        # a row cut short by a kill: flown again
            rows[row["task_id"]] = row
    return rows


def _save_row(out_dir: Path, row: dict) -> None:
    folder = out_dir / "rows"
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / f".{row['task_id']}.tmp"
    tmp.write_text(json.dumps(row, sort_keys=True))
    os.replace(tmp, folder / f"{row['task_id']}.json")    # atomic: a row is whole or absent


def write_table(rows: list[dict], out_dir: str | Path, factor_names=()):
    """``results.parquet`` and ``results.csv`` of ``rows``; returns the :class:`pandas.DataFrame`.

    Columns: ``task_id, scenario, observer, seed``, the factors (SPEC order), ``completed,
    diverged, failed, reason``, then the metrics and the rest, sorted.
    """
    import pandas as pd
    frame = pd.DataFrame(rows)
    first = ["task_id", "scenario", "observer", "seed", *factor_names, "completed", "diverged",
             "failed", "reason"]
    first = [c for c in first if c in frame.columns]
    frame = frame[first + sorted(c for c in frame.columns if c not in first)]
    out = Path(out_dir)
    frame.to_parquet(out / "results.parquet", index=False)
    frame.to_csv(out / "results.csv", index=False, float_format="%.17g")
    return frame


def _print_dashboard(client, stream) -> None:
    """The Dask dashboard's address, or why there is none (the scheduler serves it only where
    bokeh is installed: the campaign extra has it)."""
    if "dashboard" in client.scheduler_info().get("services", {}):
        print(f"Dask dashboard at {client.dashboard_link}", file=stream)
    else:
        print("Dask dashboard: not served (the scheduler has no bokeh; pip install -e "
              "'.[campaign]' where the scheduler runs)", file=stream)


def _client(scheduler: str, workers: int | None):
    """A :class:`distributed.Client` and the cluster it started (None for an address)."""
    from distributed import Client, LocalCluster
    if scheduler == "local":
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=40)
        return Client(cluster), cluster
    _check_scheduler(scheduler)
    return Client(scheduler, timeout=10), None


def _check_scheduler(scheduler: str) -> None:
    if scheduler != "local" and not scheduler.startswith(("tcp://", "tls://", "inproc://",
                                                          "ucx://")):
        raise ValueError(f"--scheduler must be 'local' or an address like tcp://HOST:8786, "
                         f"got {scheduler!r}")


def run_campaign(spec: CampaignSpec | str | Path, out_dir: str | Path, scheduler: str = "local",
                 workers: int | None = None, dry_run: bool = False, stream=None,
                 quiet: bool = False, on_row=None, report: bool = True, fly: bool = True,
                 reuse=(), retry_failed: bool = False):
    """Fly a campaign's missing tasks, write the table and the report; return the table.

    Parameters
    ----------
    spec : CampaignSpec or path
    out_dir : path
        The campaign's folder (created; an existing one is resumed).
    scheduler : str
        ``local`` (a LocalCluster of ``workers`` processes, default one per core) or the address
        of a running ``dask scheduler``.
    workers : int, optional
        LocalCluster size; for an address, only the dry run's estimate uses it.
    dry_run : bool
        Print the task count and a wall-time estimate (a sequential SPEC's: the fewest and the
        most flights); fly nothing, return None.
    on_row : callable, optional
        Called with each new row as it arrives, on this process (the tests kill a worker there).
    report : bool
        Write ``report.md`` and its figures at the end.
    fly : bool
        False: fly nothing, write the table and the report of the tasks already in ``out_dir``
        (an interrupted campaign's results so far); nothing is reused.
    reuse : list of str, optional
        Campaign folders to take identical flights' rows from (``--reuse``), after the SPEC's
        ``reuse`` key's (:mod:`.reuse`).
    retry_failed : bool
        Fly again the tasks whose row in ``out_dir`` says ``failed`` (an error around the flight,
        not its result: a SITL that did not start, a lockstep broken on an overloaded machine);
        each new row replaces the failed one. Without it a rerun keeps them, as every row.

    Returns
    -------
    pandas.DataFrame or None
    """
    stream = sys.stderr if stream is None else stream
    _check_scheduler(scheduler)
    if not isinstance(spec, CampaignSpec):
        spec = load_spec(spec)
    tasks = expand(spec)
    out = Path(out_dir)
    done = load_rows(out) if out.exists() else {}
    retried = [k for k, row in done.items() if row.get("failed")] if retry_failed and fly else []
    for key in retried:
        del done[key]           # its row file stays until the new row replaces it
    if retried and not quiet:
        print(f"campaign {spec.name}: {_count(len(retried), 'failed flight')} in {out} to fly "
              "again (--retry-failed)", file=stream)
    found = reuse_rows.sources(spec, out, reuse) if (spec.reuse or reuse) and fly else []
    taken = reuse_rows.take([t for t in tasks if t.task_id not in done], found,
                            [f.name for f in spec.factors]) if found else {}
    if found and not quiet:
        print(f"campaign {spec.name}: {reuse_rows.summary(taken, found, would=dry_run)}",
              file=stream)
    if taken and not dry_run:
        out.mkdir(parents=True, exist_ok=True)
        for row in taken.values():
            _save_row(out, row)
    done.update(taken)
    # Seed by seed: an interrupted campaign leaves every cell with the same seeds flown, and a
    # rerun (or one with more --seeds) completes them in the same order.
    todo = sorted((t for t in tasks if t.task_id not in done), key=lambda t: t.seed)
    plan = Plan(tasks, done, spec.sequential) if spec.sequential is not None else None
    if dry_run and plan is not None:
        _dry_run_sequential(spec, tasks, plan, out, workers, stream, len(taken))
        return None
    if dry_run:
        n = workers or (os.cpu_count() or 1)
        est = estimate_wall_s(todo, n)
        points = len(tasks) // max(1, len(spec.scenarios) * len(spec.observers) * len(spec.seeds))
        print(f"campaign {spec.name}: {_count(len(tasks), 'task')} ("
              f"{_count(len(spec.scenarios), 'scenario')} x {_count(points, 'factor point')} x "
              f"{_count(len(spec.observers), 'observer')} x {_count(len(spec.seeds), 'seed')}), "
              f"{len(tasks) - len(todo)} already in {out}" +
              (f" ({len(taken)} of them reused)" if taken else "") + f", {len(todo)} to fly; about "
              f"{_duration(est)} on {_count(n, 'worker')}", file=stream)
        return None
    if not fly and len(todo) == len(tasks):
        raise ValueError(f"no flight of campaign {spec.name} is in {out} yet: nothing to report "
                         "(run it without --report-only first)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "spec.json").write_text(json.dumps(_spec_record(spec), indent=1))
    first = plan.start() if plan is not None and fly else todo
    if todo and not fly:
        print(f"campaign {spec.name}: reporting {len(tasks) - len(todo)} of {len(tasks)} tasks "
              f"({len(todo)} not flown)", file=stream)
    elif plan is not None and first:
        _fly(first, out, scheduler, workers, stream, quiet, on_row, plan, spec.path)
    elif plan is not None and not quiet:
        print(f"campaign {spec.name}: every cell settled or at its last seed in {out}; nothing "
              f"to fly ({plan.tally()})", file=stream)
    elif todo:
        _fly(todo, out, scheduler, workers, stream, quiet, on_row)
    elif not quiet:
        print(f"campaign {spec.name}: all {len(tasks)} tasks already in {out}; nothing to fly",
              file=stream)
    rows = load_rows(out)
    # Rows flown before rows carried flight_id: their task's (the task id is a hash of the same
    # inputs and the version).
    ordered = [{"flight_id": t.flight_id, **rows[t.task_id]} for t in tasks if t.task_id in rows]
    frame = write_table(ordered, out, [f.name for f in spec.factors])
    if report:
        from .report import write_report
        write_report(frame, spec, out)
    return frame


def _dry_run_sequential(spec: CampaignSpec, tasks: list, plan: Plan, out: Path, workers,
                        stream, reused: int = 0) -> None:
    """A sequential campaign's dry run: the fewest and the most flights still to fly."""
    n = workers or (os.cpu_count() or 1)
    least, most = plan.bounds()
    done = sum(plan.done(key) for key in plan.cells)
    flown = sum(len(rows) for rows in plan.rows.values())
    seeds = max(len(cell) for cell in plan.cells.values())
    print(f"campaign {spec.name}: sequential, {_count(len(plan.cells), 'cell')} "
          f"({_count(len(spec.scenarios), 'scenario')} x "
          f"{_count(len(plan.cells) // max(1, len(spec.scenarios) * len(spec.observers)), 'factor point')}"
          f" x {_count(len(spec.observers), 'observer')}) of {min(spec.sequential.min_seeds, seeds)} "
          f"to {_count(seeds, 'seed')}: {len(tasks)} tasks at most, {flown} already in {out} "
          f"({done} cells done" + (f", {reused} rows reused" if reused else "") + "); "
          f"{len(least)} to {len(most)} flights to fly; about "
          f"{_duration(estimate_wall_s(least, n))} to {_duration(estimate_wall_s(most, n))} on "
          f"{_count(n, 'worker')}", file=stream)


def run_on_cluster(fn, jobs: list, scheduler: str = "local", workers: int | None = None,
                   stream=None, quiet: bool = False, on_result=None, keys=None) -> None:
    """Run ``fn(job)`` for every job on a Dask cluster: the one way this project flies many.

    Parameters
    ----------
    fn : callable
        A module-level function (workers import it), one job -> a result.
    jobs : list
        Picklable arguments, one per task.
    scheduler : str
        ``local`` (a LocalCluster of ``workers`` single-threaded processes, default one per core)
        or a scheduler address.
    workers : int, optional
    stream : file, optional
        Where the start-up lines go (default standard error).
    quiet : bool
    on_result : callable
        ``on_result(index, result_or_exception, client)`` as each task finishes, in the order they
        finish, on this process; a task that raised on every retry gives its exception. It may
        return a list of new jobs: they are appended to ``jobs`` (their indices follow) and
        submitted at once, while the others fly.
    keys : list of str or callable, optional
        Dask keys of the tasks, or a function of a job giving its key (default: Dask's own).
    """
    from distributed import as_completed
    stream = sys.stderr if stream is None else stream
    t_start = time.monotonic()
    client, cluster = _client(scheduler, workers)
    try:
        if not quiet:       # first, so the dashboard can be opened while the workers warm up
            _print_dashboard(client, stream)
        # Each worker imports the flight code now (2 to 3 s here), in the campaign's fixed cost
        # rather than in its first flight.
        client.run(_warm_up, fn)
        if not quiet:
            n = len(client.scheduler_info()["workers"])
            print(f"{len(jobs)} flights on {n} Dask workers at {client.scheduler.address} "
                  f"(cluster ready in {time.monotonic() - t_start:.1f} s)", file=stream)
        index = {}

        def submit(i):
            key = (keys(jobs[i]) if callable(keys) else keys[i]) if keys else None
            future = client.submit(fn, jobs[i], pure=False, retries=TASK_RETRIES,
                                   **({"key": key} if key else {}))
            index[future.key] = i
            return future

        running = as_completed([submit(i) for i in range(len(jobs))])
        for future in running:
            try:
                result = future.result()
            except Exception as exc:       # the task itself failed every retry
                result = exc
            more = on_result(index[future.key], result, client) if on_result is not None else None
            for job in more or ():
                jobs.append(job)
                running.add(submit(len(jobs) - 1))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _warm_up(fn) -> None:
    """On a worker: import what ``fn`` flies with (unpickling ``fn`` imported its module)."""
    import gcs_tools.run_flight  # noqa: F401


def _fly(todo, out: Path, scheduler, workers, stream, quiet, on_row, plan: Plan | None = None,
         spec_path=None):
    """Fly ``todo`` (and, with a sequential ``plan``, each cell's next seed while its flights
    do not settle it), saving each row as it arrives. A flown row without one of the plan's
    metrics stops the campaign (its rows kept), naming the SPEC's ``sequential.metrics``."""
    from functools import partial

    from .task import run_task
    progress = Progress(len(todo), stream, quiet, plan)

    def collect(i, row, client):
        if isinstance(row, Exception):
            task = todo[i]
            row = {"task_id": task.task_id, "scenario": task.scenario,
                   "observer": task.observer, "seed": task.seed, **task.factors,
                   "flight_id": task.flight_id, "completed": False, "diverged": False, "failed": True,
                   "reason": f"task failed on the cluster: {type(row).__name__}: {row}"}
        _save_row(out, row)
        unknown = unknown_metrics(row, plan.rule) if plan is not None else ()
        if unknown:
            from dobc_sitl_shared.config import ConfigError
            raise ConfigError(spec_path, "sequential.metrics", f"{', '.join(unknown)}: not a "
                              f"column of the flights' rows (e.g. rms_attitude_error_deg.roll; "
                              f"docs/metrics.md), so it would settle every cell unmeasured; the "
                              f"rows flown so far are in {out}")
        more = plan.record(row) if plan is not None else None
        progress.update(row)
        if on_row is not None:
            on_row(row, client)
        return more

    run_on_cluster(partial(run_task, out_dir=str(out.resolve())), todo, scheduler, workers,
                   stream, quiet, collect, keys=lambda t: f"flight-{t.task_id}")
    if plan is not None and not quiet:
        print(f"campaign sequential: {plan.tally()}", file=stream)


def _count(n: int, noun: str) -> str:
    """``n`` and its noun, plural unless one.

    >>> _count(1, "scenario"), _count(2, "factor point")
    ('1 scenario', '2 factor points')
    """
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _spec_record(spec: CampaignSpec) -> dict:
    return {"name": spec.name, "path": spec.path, "scenarios": list(spec.scenarios),
            "observers": list(spec.observers), "seeds": list(spec.seeds),
            "factors": {f.name: list(f.values) if f.values is not None else [f.low, f.high]
                        for f in spec.factors},
            "design": spec.design, "samples": spec.samples, "sampling_seed": spec.sampling_seed,
            "metrics": list(spec.metrics), "params": dict(spec.params), "speed": spec.speed,
            "reuse": list(spec.reuse),
            **({"sequential": {"min_seeds": spec.sequential.min_seeds,
                               "metrics": list(spec.sequential.metrics),
                               "rel_half_width": spec.sequential.rel_half_width}}
               if spec.sequential is not None else {})}

