"""``gcs campaign`` with a SPEC's ``sequential`` key: a cell flies its first ``min_seeds`` seeds,
then one more at a time until each metric's 95 % t interval is within ``rel_half_width`` of its
mean (``gcs_tools/campaign/sequential.py``).

No SITL flies here: the rule is checked on rows written by hand, and the engine runs on a real
Dask cluster (an in-process LocalCluster, so that its worker threads fly the stand-in below
instead of a SITL) with a flight whose numbers are set by its cell and seed.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from dobc_sitl_shared.config import ConfigError
from gcs_tools import cli
from gcs_tools.campaign import engine, expand, load_spec, run_campaign
from gcs_tools.campaign import task as task_module
from gcs_tools.campaign.sequential import Plan, SequentialRule, settled

ROLL = "rms_attitude_error_deg.roll"
RULE = SequentialRule(min_seeds=6, metrics=(ROLL,), rel_half_width=0.02)


def _rows(values, outcome="completed"):
    return [{"task_id": str(i), "completed": outcome == "completed",
             "diverged": outcome == "diverged", "failed": outcome == "failed", ROLL: v}
            for i, v in enumerate(values)]


def test_a_cell_with_a_narrow_interval_is_settled_at_min_seeds():
    # CDOBC's spread on the spiral (docs/robustness.md: 0.392 deg [0.390, 0.394] over 30 seeds).
    x = 0.392 + 0.0055 * np.array([-1.0, 0.4, 0.9, -0.3, 0.2, -0.6])
    half = stats.t.ppf(0.975, 5) * np.std(x, ddof=1) / np.sqrt(6)
    assert half / x.mean() == pytest.approx(0.01028, abs=1e-5)
    assert settled(_rows(x), RULE) == (True, "within 2.00% of the mean on every metric")
    assert settled(_rows(x[:5]), RULE) == (False, "5 of its first 6 seeds flown")
    # The same six against a 1 % width: 1.03 % > 1 %.
    ok, why = settled(_rows(x), dataclasses.replace(RULE, rel_half_width=0.01))
    assert not ok and why == f"{ROLL}'s half-width is 1.03% of the mean"


def test_mixed_outcomes_missing_values_and_zero_means():
    x = [1.0, 1.001, 0.999, 1.0, 1.002, 0.998]
    rows = _rows(x)
    rows[3]["diverged"] = True
    assert settled(rows, RULE) == (False, "mixed outcomes (completed 5, diverged 1)")
    # Diverged (or failed) in every flight: settled on the outcome, the metric's spread aside.
    assert settled(_rows([1.0, 30.0, 2.0, 80.0, 5.0, 9.0], "diverged"), RULE) == (
        True, "every flight diverged")
    assert settled(_rows([1.0, 30.0, 2.0, 80.0, 5.0, 9.0]), RULE)[0] is False
    # No finite value in any flight: the metric does not hold the cell back.
    assert settled(_rows([None] * 6), RULE)[0]
    # Finite in some flights only: not settled.
    assert settled(_rows(x[:5] + [None]), RULE) == (False, f"{ROLL} is missing in 1 of 6 flights")
    # All equal (zero too): no width. A zero mean with spread: never within a fraction of it.
    assert settled(_rows([0.0] * 6), RULE)[0]
    assert settled(_rows([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0]), RULE) == (
        False, f"{ROLL}'s half-width is a mean of 0")


SPEC = """
name: seq
scenarios: [short]
observers: [none, cdobc]
seeds: 12
factors:
  disturbance_scale: [1.0, 2.0]
metrics: [rms_attitude_error_deg.roll]
sequential:
  min_seeds: 6
  rel_half_width: 0.02
"""


def _flight(task, out_dir=None):
    """A stand-in for ``task.run_task``: observer ``none`` has a 0.1 % spread over seeds,
    ``cdobc`` a 30 % one, and ``cdobc`` at disturbance scale 2 diverges on odd seeds."""
    spread = 0.001 if task.observer == "none" else 0.3
    wobble = ((task.seed * 7919) % 11 - 5) / 5.0
    diverged = task.observer == "cdobc" and task.factors["disturbance_scale"] == 2.0 and \
        task.seed % 2 == 1
    return {"task_id": task.task_id, "scenario": task.scenario, "observer": task.observer,
            "seed": task.seed, **task.factors, "completed": not diverged, "diverged": diverged,
            "failed": False, "reason": "", ROLL: task.factors["disturbance_scale"] *
            (1.0 + spread * wobble)}


def test_plan_flies_each_cell_as_long_as_it_needs():
    spec = load_spec(_spec_file(SPEC))
    tasks = expand(spec)
    plan = Plan(tasks, {}, spec.sequential)
    queue = plan.start()
    # Every cell's first six seeds, seed 0 of all four cells first.
    assert len(queue) == 24 and [t.seed for t in queue[:4]] == [0, 0, 0, 0]
    assert [len(b) for b in plan.bounds()] == [24, 48]
    flown = []
    while queue:
        task = queue.pop(0)
        flown.append(task)
        queue += plan.record(_flight(task))
    count = pd.Series([(t.observer, t.factors["disturbance_scale"]) for t in flown]).value_counts()
    assert count[("none", 1.0)] == count[("none", 2.0)] == 6       # settled at min_seeds
    assert count[("cdobc", 1.0)] == count[("cdobc", 2.0)] == 12     # on to the last seed
    assert plan.tally() == ("4 cells: 2 settled (2 at 6 seeds); 2 not settled at their last seed "
                            "(2 at 12 seeds)")
    assert [len(b) for b in plan.bounds()] == [0, 0]


def _spec_file(text, name="seq.yaml"):
    import tempfile
    from pathlib import Path
    path = Path(tempfile.mkdtemp()) / name
    path.write_text(text)
    return path


FLOWN = []
"""The tasks :func:`_counted` flew (a module's list: Dask pickles the function by reference)."""


def _counted(task, out_dir=None):
    FLOWN.append(task)
    return _flight(task, out_dir)


@pytest.fixture()
def cluster(monkeypatch):
    """A real Dask scheduler and two single-threaded workers in this process, flying
    :func:`_counted` (a worker thread sees the patched ``run_task``; no SITL is spawned)."""
    from distributed import LocalCluster
    monkeypatch.setattr(task_module, "run_task", _counted)
    FLOWN.clear()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as c:
        yield c.scheduler_address, FLOWN


def test_campaign_on_dask_adds_seeds_resumes_and_reports(cluster, tmp_path, capsys):
    address, calls = cluster
    spec = load_spec(_spec_file(SPEC))
    out = tmp_path / "out"
    # First at most 8 seeds a cell (--seeds 8): none's cells stop at 6, cdobc's go to 8.
    run_campaign(dataclasses.replace(spec, seeds=tuple(range(8))), out, scheduler=address,
                 report=False)
    assert len(calls) == 6 + 6 + 8 + 8
    err = capsys.readouterr().err
    assert "campaign sequential: 4 cells: 2 settled (2 at 6 seeds); 2 not settled at their last " \
           "seed (2 at 8 seeds)" in err
    assert "0 to 0 remaining" in err and "6 seeds)" in err
    # The dry run of all 12 counts the rows in DIR: cdobc's cells have 4 more seeds at most.
    assert cli.main(["campaign", str(spec.path), "--out", str(out), "--dry-run",
                     "--workers", "2"]) == 0
    dry = capsys.readouterr().err
    assert "4 cells (1 scenario x 2 factor points x 2 observers) of 6 to 12 seeds: 48 tasks at " \
           "most, 28 already in" in dry and "(2 cells done); 2 to 8 flights to fly" in dry
    # The rerun flies only what is missing and still needed.
    calls.clear()
    frame = run_campaign(spec, out, scheduler=address)
    assert sorted((t.observer, t.seed) for t in calls) == [("cdobc", s) for s in
                                                          (8, 8, 9, 9, 10, 10, 11, 11)]
    assert len(frame) == 36
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary.flights) == [6, 6, 12, 12] and sorted(summary.n) == [6, 6, 12, 12]
    # Paired by the seeds both cells flew: none's six.
    pairs = pd.read_csv(out / "pairwise.csv")
    assert list(pairs.pairs) == [6, 6]
    report = (out / "report.md").read_text()
    assert "Cells by seeds flown (4 cells): 2 at 6, 2 at 12." in report
    assert "(6 seeds)" in report and "(12 seeds) (6/12 diverged)" in report
    # Nothing left: the next rerun starts no cluster.
    calls.clear()
    run_campaign(spec, out, scheduler=address, report=False)
    assert not calls and "nothing to fly (4 cells: 2 settled" in capsys.readouterr().err


def test_dry_run_of_a_fresh_sequential_campaign_gives_the_range(tmp_path, capsys):
    spec = _spec_file(SPEC)
    assert cli.main(["campaign", str(spec), "--out", str(tmp_path / "o"), "--dry-run",
                     "--workers", "2", "--seeds", "30"]) == 0
    err = capsys.readouterr().err
    assert "of 6 to 30 seeds: 120 tasks at most, 0 already in" in err
    assert "24 to 120 flights to fly" in err and not (tmp_path / "o").exists()


@pytest.mark.parametrize("block, key, message", [
    ("sequential: yes\n", "sequential", "must be"),
    ("sequential: {rel_half_width: 0.02, min_seed: 6}\n", "sequential.min_seed", "unknown key"),
    ("sequential: {rel_half_width: 0.02, min_seeds: 1}\n", "sequential.min_seeds",
     "must be 2 or more"),
    ("sequential: {rel_half_width: 0.02, min_seeds: 13}\n", "sequential.min_seeds",
     "at most the SPEC's seeds (12)"),
    ("sequential: {rel_half_width: 0.02, min_seeds: 6.5}\n", "sequential.min_seeds",
     "must be an integer"),
    ("sequential: {min_seeds: 6}\n", "sequential.rel_half_width", "missing key"),
    ("sequential: {rel_half_width: 0}\n", "sequential.rel_half_width", "above 0 and below 1"),
    ("sequential: {rel_half_width: 0.02, metrics: []}\n", "sequential.metrics",
     "list of metric column names"),
    ("sequential: {rel_half_width: 0.02, metrics: [a, a]}\n", "sequential.metrics",
     "lists a metric twice"),
])
def test_bad_sequential_keys_are_refused(block, key, message):
    text = SPEC.split("sequential:")[0] + block
    path = _spec_file(text)
    with pytest.raises(ConfigError) as err:
        load_spec(path)
    assert err.value.path == str(path) and err.value.key == key and message in str(err.value)


def test_a_spec_without_the_key_flies_every_seed_and_the_metrics_default_to_the_specs():
    spec = load_spec(_spec_file(SPEC.split("sequential:")[0]))
    assert spec.sequential is None and len(expand(spec)) == 48
    assert "sequential" not in engine._spec_record(spec)
    spec = load_spec(_spec_file(SPEC.replace("metrics: [rms_attitude_error_deg.roll]",
                                             "metrics: [a.b, c]")))
    assert spec.sequential == SequentialRule(6, ("a.b", "c"), 0.02)


def test_a_misspelt_metric_stops_the_campaign_instead_of_settling_every_cell(cluster, tmp_path):
    """A name no flight writes has no finite value in any flight, so it never holds a cell back:
    the first row flown without it stops the campaign, its rows kept. Beside a real metric that
    keeps both CDOBC cells flying to seed 12 (36 flights), no flight past the first 24 (every
    cell's first six seeds, queued at the start) is queued: the check raises before any row is
    recorded in the plan, however fast the flights come back."""
    from gcs_tools.campaign.sequential import unknown_metrics
    rule = dataclasses.replace(RULE, metrics=(ROLL, "estimation_error.position_rms_m", "rms_x"))
    flown = {"failed": False, ROLL: None, "estimation_error": None}   # the paper rung's: empty
    assert unknown_metrics(flown, rule) == ["rms_x"]
    assert unknown_metrics({"failed": True}, rule) == []              # no metrics: says nothing
    assert unknown_metrics({"failed": False, "estimation_error.other": 1.0}, rule) == [
        ROLL, "estimation_error.position_rms_m", "rms_x"]
    address, calls = cluster
    path = _spec_file(SPEC.replace("metrics: [rms_attitude_error_deg.roll]",
                                   "metrics: [rms_attitude_error_deg.roll, rms_attitude_error_deg.rol]"))
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as err:
        run_campaign(path, out, scheduler=address, report=False, quiet=True)
    assert err.value.path == str(path) and err.value.key == "sequential.metrics"
    assert "rms_attitude_error_deg.rol: not a column" in str(err.value)
    assert 1 <= len(engine.load_rows(out)) <= len(calls) <= 24
