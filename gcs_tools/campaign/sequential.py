"""Fly each cell only as many seeds as its numbers need: a fixed-width sequential stopping rule.

A cell is one scenario, factor point (controllers included) and observer; its flights differ only
in the seed. With a SPEC's ``sequential`` key (``docs/campaigns.md``, "Seeds where the seed
matters") a cell flies its first ``min_seeds`` seeds, then one seed more at a time, until it is
*settled* or has flown every seed of the SPEC (``seeds``, or ``--seeds N``). A cell is settled
when it has at least ``min_seeds`` flights, all with the same outcome (completed, not completed,
diverged, failed), and for each of the rule's metrics the 95 % confidence interval of the mean,
Student's t (:func:`scipy.stats.t.interval` with :func:`scipy.stats.sem`), has a half-width of
at most ``rel_half_width`` times the mean's magnitude: Chow and Robbins' fixed-width sequential
interval (1965), with the width relative to the mean and the minimum sample in place of their
``1/n`` term.

A metric is judged on the flights where it is a finite number. Cases the width cannot decide:

- the outcome is ``diverged`` or ``failed`` in every flight: settled on the outcome alone (the
  metrics of a flight that tumbled measure the tumble, and more seeds of a cell that always
  diverges or fails add nothing the report uses);
- a metric with no finite value in any flight of the cell (a window too short for it, a flight
  that never reached the window): it does not hold the cell back (the report's "Missing values"
  says why it has none);
- a metric finite in some flights and not in others: not settled (the flights differ in what
  they measured);
- every value equal (zero included): the interval has no width: settled on that metric;
- a mean of zero with values that differ: no interval is within a fraction of zero: not settled,
  the cell goes on to the last seed.
"""
from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import dataclass

import numpy as np

__all__ = ["SequentialRule", "Plan", "settled", "outcome", "cell_key", "unknown_metrics",
           "CONFIDENCE", "MIN_SEEDS_LOWEST"]

CONFIDENCE = 0.95
"""Coverage of the interval whose width the rule bounds (the report's level, ``report.CONFIDENCE``)."""
MIN_SEEDS_LOWEST = 2
"""The fewest ``min_seeds`` a SPEC may give: a t interval needs two values. Six is the fewest with
which a paired two-sided Wilcoxon test between two cells can reach p < 0.05 (2/64 = 0.031)."""


@dataclass(frozen=True)
class SequentialRule:
    """A SPEC's ``sequential`` key, checked (``spec.load_spec``).

    Attributes
    ----------
    min_seeds : int
        Seeds every cell flies before the rule is asked.
    metrics : tuple of str
        Columns of the results table whose intervals must be narrow (default: the SPEC's
        ``metrics``).
    rel_half_width : float
        The largest half-width of a metric's interval, as a fraction of its mean's magnitude.
    """

    min_seeds: int
    metrics: tuple[str, ...]
    rel_half_width: float


def outcome(row: dict) -> str:
    """``failed``, ``diverged``, ``completed`` or ``not completed``: what a flight's row says."""
    if row.get("failed"):
        return "failed"
    if row.get("diverged"):
        return "diverged"
    return "completed" if row.get("completed") else "not completed"


def _number(value) -> float:
    if value is None or isinstance(value, (bool, str)):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def settled(rows: list[dict], rule: SequentialRule) -> tuple[bool, str]:
    """Whether a cell's flights settle it under ``rule``, and why (or why not).

    Parameters
    ----------
    rows : list of dict
        The cell's rows of the results table.
    rule : SequentialRule

    Returns
    -------
    (bool, str)
    """
    from scipy.stats import sem, t
    n = len(rows)
    if n < rule.min_seeds:
        return False, f"{n} of its first {rule.min_seeds} seeds flown"
    outcomes = Counter(outcome(r) for r in rows)
    if len(outcomes) > 1:
        return False, "mixed outcomes (" + ", ".join(f"{k} {v}" for k, v in sorted(
            outcomes.items())) + ")"
    only = next(iter(outcomes))
    if only in ("diverged", "failed"):
        return True, f"every flight {only}"
    for metric in rule.metrics:
        x = np.array([_number(r.get(metric)) for r in rows])
        finite = x[np.isfinite(x)]
        if not len(finite):
            continue
        if len(finite) < n:
            return False, f"{metric} is missing in {n - len(finite)} of {n} flights"
        mean = float(np.mean(finite))
        if np.all(finite == finite[0]):
            continue
        low, high = t.interval(CONFIDENCE, n - 1, loc=mean, scale=sem(finite))
        half = (high - low) / 2
        if not half <= rule.rel_half_width * abs(mean):
            rel = f"{half / abs(mean):.2%} of the mean" if mean else "a mean of 0"
            return False, f"{metric}'s half-width is {rel}"
    return True, f"within {rule.rel_half_width:.2%} of the mean on every metric"


def unknown_metrics(row: dict, rule: SequentialRule) -> list[str]:
    """The rule's metrics that a row flown now is without: not metrics at all (a misspelt name).

    A flight's row has a column for every metric, empty where it has none (a metric object
    that is empty as a whole, ``estimation_error`` on the paper rung, is one empty column), so a
    name it lacks would count as "no finite value in any flight" and settle every cell at
    ``min_seeds`` unasked. A failed row (no metrics) says nothing; nor does a row flown before a
    metric was added, which is why only the rows of the running campaign's own flights are asked.
    """
    if row.get("failed"):
        return []
    return [m for m in rule.metrics
            if m not in row and row.get(m.split(".", 1)[0], 0) is not None]


def cell_key(scenario: str, factors: dict, observer: str) -> tuple:
    """The cell of a task or a row: its scenario, factor point and observer."""
    return scenario, json.dumps(factors, sort_keys=True, default=str), observer


class Plan:
    """Which flights of a sequential campaign to fly next, cell by cell.

    Parameters
    ----------
    tasks : list of Task
        Every task of the campaign (``spec.expand``): each cell's seeds, the most it may fly.
    rows : dict
        Rows already flown, by task id (``engine.load_rows``): a resumed campaign counts them.
    rule : SequentialRule
    """

    def __init__(self, tasks: list, rows: dict, rule: SequentialRule):
        self.rule = rule
        self.cells: dict[tuple, list] = {}
        for task in tasks:
            self.cells.setdefault(cell_key(task.scenario, task.factors, task.observer),
                                  []).append(task)
        for cell in self.cells.values():
            cell.sort(key=lambda task: task.seed)
        self.rows = {key: [rows[t.task_id] for t in cell if t.task_id in rows]
                     for key, cell in self.cells.items()}
        self.pending: dict[tuple, set] = {key: set() for key in self.cells}
        self.key_of = {t.task_id: key for key, cell in self.cells.items() for t in cell}
        self._verdicts: dict[tuple, tuple[bool, str]] = {}

    def verdict(self, key) -> tuple[bool, str]:
        """:func:`settled` of the cell's rows so far (kept until its next row)."""
        if key not in self._verdicts:
            self._verdicts[key] = settled(self.rows[key], self.rule)
        return self._verdicts[key]

    def _unflown(self, key) -> list:
        have = {r["task_id"] for r in self.rows[key]} | self.pending[key]
        return [t for t in self.cells[key] if t.task_id not in have]

    def _least(self, key) -> int:
        return min(self.rule.min_seeds, len(self.cells[key]))

    def done(self, key) -> bool:
        """The cell is settled, or has flown every seed it may (and none is in the air)."""
        if self.pending[key]:
            return False
        return not self._unflown(key) or self.verdict(key)[0]

    def _next(self, key) -> list:
        if self.pending[key] or self.done(key):
            return []
        batch = self._unflown(key)[:max(1, self._least(key) - len(self.rows[key]))]
        self.pending[key].update(t.task_id for t in batch)
        return batch

    def start(self) -> list:
        """The tasks to fly first: each unsettled cell's missing seeds up to ``min_seeds`` (or
        its next one), every cell's lowest seed before any cell's next."""
        batch = [t for key in self.cells for t in self._next(key)]
        return sorted(batch, key=lambda t: t.seed)

    def record(self, row: dict) -> list:
        """Count a flown row; returns the tasks its cell flies next (none while some are still
        in the air, or once it is done)."""
        key = self.key_of[row["task_id"]]
        self.rows[key].append(row)
        self._verdicts.pop(key, None)
        self.pending[key].discard(row["task_id"])
        return self._next(key)

    def bounds(self) -> tuple[list, list]:
        """The fewest and the most tasks still to fly (in the air included), as lists."""
        least, most = [], []
        for key, cell in self.cells.items():
            if self.done(key):
                continue
            ahead = [t for t in cell if t.task_id in self.pending[key]] + self._unflown(key)
            least += ahead[:max(1, self._least(key) - len(self.rows[key]))]
            most += ahead
        return least, most

    def tally(self) -> str:
        """How many cells settled at which seed count, how many went to the last seed
        unsettled, how many are going on: ``12 cells: 9 settled (7 at 6 seeds, 2 at 7), ...``."""
        at, unsettled, going = Counter(), Counter(), 0
        for key in self.cells:
            if not self.done(key):
                going += 1
            elif self.verdict(key)[0]:
                at[len(self.rows[key])] += 1
            else:
                unsettled[len(self.rows[key])] += 1
        parts = []
        if at:
            parts.append(f"{sum(at.values())} settled (" + ", ".join(
                f"{k} at {n} seeds" for n, k in sorted(at.items())) + ")")
        if unsettled:
            parts.append(f"{sum(unsettled.values())} not settled at their last seed (" +
                         ", ".join(f"{k} at {n} seeds" for n, k in sorted(unsettled.items())) + ")")
        if going:
            parts.append(f"{going} going on")
        return f"{len(self.cells)} cells: " + "; ".join(parts)
