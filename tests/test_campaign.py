"""``gcs campaign`` (issue 13): SPEC validation, task expansion, and real campaigns on Dask.

The campaigns fly real SITLs (a simulator and an autopilot process per flight, spawned by the Dask
worker on kernel-chosen ports) on a 3 s test scenario: a LocalCluster, then a ``dask scheduler``
and two ``dask worker`` processes started here on loopback, one of them killed mid-campaign.
"""
from __future__ import annotations

import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from dobc_sitl_shared.config import ConfigError
from dobc_sitl_shared.observers import OBSERVERS
from gcs_tools import cli
from gcs_tools.campaign import expand, load_spec, run_campaign
from gcs_tools.campaign.spec import project_version

TINY = str(Path(__file__).parent / "scenarios" / "tiny.yaml")
# The rotor HF RMS needs 2 s of window and tiny.yaml's is 1 s: a metric no flight has.
METRICS = ["rms_attitude_error_deg.roll", "rms_position_error_m.z", "actuator_hf_rms"]
TINY_HF_REASON = ("the analysis window holds 1.01 s of rotor commands, shorter than the 2 s "
                  "high-frequency window (10 periods of the 5 Hz cut-off)")
# Inputs that decide a flight and everything a flight measures, less what depends on the wall
# clock and the machine: the wall times, and sim_time_s, the simulation time at which the ground
# station noticed the end (the metrics' window is exact; when the disarming was seen is not).
NOT_COMPARED = {"wall_time_s", "flight_wall_time_s", "task_wall_time_s", "sim_time_s", "host",
                "log"}


def _spec(tmp_path, text: str, name: str = "c.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


SMALL = f"""
name: small
scenarios: [{TINY}]
observers: [none, tddobc]
seeds: 2
factors:
  disturbance_scale: [1.0, 2.0]
keep_logs: none
metrics: {json.dumps(METRICS)}
"""


# -- SPEC ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, key, message", [
    ("observers: [none]\nseeds: 1\n", "scenarios", "missing key"),
    ("scenarios: [nowhere]\nobservers: [none]\nseeds: 1\n", "scenarios[0]", "no scenario named"),
    ("scenarios: [short]\nobservers: [kalman]\nseeds: 1\n", "observers", "unknown observer"),
    ("scenarios: [short]\nobservers: all\nseeds: 0\n", "seeds", "must be 1 or more"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {mass: [1]}\n", "factors.mass",
     "unknown factor"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {model_error.m: [0, 1]}\n",
     "factors.model_error.m[0]", "must be a positive scale factor"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {loop_delay_steps: [0.5]}\n",
     "factors.loop_delay_steps[0]", "whole number"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {noise_scale: {from: 0, to: 2}}\n",
     "factors.noise_scale", "needs num or step"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\ndesign: lhs\nfactors: {noise_scale: [1]}\n",
     "samples", "needs samples"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nkeep_logs: some\n", "keep_logs",
     "must be one of all, failed, none"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nsped: max\n", "sped", "unknown key"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {sensing: [paper, gps]}\n",
     "factors.sensing[1]", "must be one of paper, imu, got 'gps'"),
    ("scenarios: [short]\nobservers: all\nseeds: 1\nfactors: {sensing: {from: 0, to: 1}}\n",
     "factors.sensing", "must be a list of values among paper, imu"),
])
def test_bad_spec_names_file_and_key(tmp_path, text, key, message):
    path = _spec(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_spec(path)
    assert err.value.path == str(path) and err.value.key == key and message in str(err.value)


def test_grid_expands_to_every_combination_with_stable_ids(tmp_path):
    spec = load_spec(_spec(tmp_path, """
scenarios: [short]
observers: [none, cdobc, udebc]
seeds: [3, 7]
factors:
  model_error.m: {from: 0.5, to: 2.0, num: 4}
  loop_delay_steps: {from: 0, to: 4, step: 2}
  param.DOB_OBSERVER: [1]
"""))
    tasks = expand(spec)
    assert len(tasks) == 3 * 2 * 4 * 3
    assert spec.factors[0].values == (0.5, 1.0, 1.5, 2.0)
    assert spec.factors[1].values == (0, 2, 4)
    assert len({t.task_id for t in tasks}) == len(tasks)
    assert [t.task_id for t in expand(spec)] == [t.task_id for t in tasks]
    t = next(t for t in tasks if t.factors == {"model_error.m": 1.5, "loop_delay_steps": 2,
                                               "param.DOB_OBSERVER": 1} and t.seed == 7)
    assert t.scenario_yaml["model_error"] == {"m": 1.5}
    assert t.scenario_yaml["loop_delay_steps"] == 2
    assert t.params == {"DOB_OBSERVER": 1}
    assert t.scenario == "short" and t.speed == "max"


def test_sensing_is_a_factor_that_sets_the_scenarios_rung(tmp_path):
    spec = load_spec(_spec(tmp_path, """
scenarios: [short]
observers: [none]
seeds: 2
factors:
  sensing: [paper, imu]
"""))
    tasks = expand(spec)
    assert len(tasks) == 4 and len({t.task_id for t in tasks}) == 4
    assert sorted(t.scenario_yaml["sensing"] for t in tasks) == ["imu", "imu", "paper", "paper"]
    assert all(t.scenario_yaml["sensing"] == t.factors["sensing"] for t in tasks)


def test_sensor_factors_set_the_scenarios_sensor_overrides_on_the_imu_rung_only(tmp_path):
    spec = load_spec(_spec(tmp_path, """
scenarios: [short]
observers: [none]
seeds: 1
factors:
  sensing: [imu]
  sensors.gyro.noise_density_deg_s_rthz: [0.005, 0.04]
  sensors.mocap.latency_s: [0.0, 0.04]
"""))
    tasks = expand(spec)
    assert len(tasks) == 4 and len({t.task_id for t in tasks}) == 4
    by_point = {(t.factors["sensors.gyro.noise_density_deg_s_rthz"],
                 t.factors["sensors.mocap.latency_s"]): t.scenario_yaml["sensors"] for t in tasks}
    assert by_point[(0.04, 0.0)] == {"gyro": {"noise_density_deg_s_rthz": 0.04},
                                     "mocap": {"latency_s": 0.0}}
    # What the simulator makes of it: the scenario's overrides on the vehicle file's sensors.
    from dobc_sitl_shared.config import check_sensor_overrides, load_sensors
    sensors = load_sensors(overrides=check_sensor_overrides(by_point[(0.005, 0.04)], "t"))
    assert sensors.mocap.latency_s == 0.04
    assert sensors.gyro.noise_density == pytest.approx(math.radians(0.005))
    # On the paper rung the factor would change nothing: refused, naming what to add.
    with pytest.raises(ConfigError) as err:
        load_spec(_spec(tmp_path, "scenarios: [short]\nobservers: [none]\nseeds: 1\nfactors:\n"
                        "  sensors.mocap.latency_s: [0.0, 0.02]\n", "p.yaml"))
    assert err.value.key == "factors.sensors.mocap.latency_s"
    assert "flies the paper rung" in str(err.value) and "sensing: [imu]" in str(err.value)
    with pytest.raises(ConfigError, match="must be 0 or more"):
        load_spec(_spec(tmp_path, "scenarios: [short]\nobservers: [none]\nseeds: 1\nfactors:\n"
                        "  sensing: [imu]\n  sensors.mocap.latency_s: [-0.01]\n", "n.yaml"))


def test_the_position_source_factor_flies_the_flow_deck_on_the_imu_rung_only(tmp_path):
    spec = load_spec(_spec(tmp_path, "scenarios: [short]\nobservers: [none]\nseeds: 1\nfactors:\n"
                           "  sensing: [imu]\n  sensors.position_source: [mocap, flow]\n"))
    tasks = expand(spec)
    assert [t.scenario_yaml["sensors"] for t in tasks] == [{"position_source": "mocap"},
                                                           {"position_source": "flow"}]
    from dobc_sitl_shared.config import check_sensor_overrides, load_sensors
    sensors = load_sensors(overrides=check_sensor_overrides(tasks[1].scenario_yaml["sensors"], "t"))
    assert sensors.position_source == "flow"
    with pytest.raises(ConfigError) as err:
        load_spec(_spec(tmp_path, "scenarios: [short]\nobservers: [none]\nseeds: 1\nfactors:\n"
                        "  sensing: [imu]\n  sensors.position_source: [gps]\n", "g.yaml"))
    assert err.value.key == "factors.sensors.position_source[0]" and "mocap, flow" in str(err.value)
    with pytest.raises(ConfigError, match="flies the paper rung"):
        load_spec(_spec(tmp_path, "scenarios: [short]\nobservers: [none]\nseeds: 1\nfactors:\n"
                        "  sensors.position_source: [flow]\n", "p2.yaml"))


def test_latin_hypercube_is_seeded_and_stratified(tmp_path):
    text = """
scenarios: [short]
observers: [none]
seeds: 1
design: lhs
samples: 10
sampling_seed: {seed}
factors:
  model_error.ix: {{from: 0.5, to: 2.0}}
  noise_scale: {{from: 0, to: 4}}
"""
    a = expand(load_spec(_spec(tmp_path, text.format(seed=1), "a.yaml")))
    b = expand(load_spec(_spec(tmp_path, text.format(seed=1), "b.yaml")))
    c = expand(load_spec(_spec(tmp_path, text.format(seed=2), "c.yaml")))
    assert [t.factors for t in a] == [t.factors for t in b] != [t.factors for t in c]
    assert len(a) == 10
    # One sample in each tenth of every factor's range: a Latin hypercube.
    ix = sorted(t.factors["model_error.ix"] for t in a)
    assert [int((v - 0.5) / 0.15) for v in ix] == list(range(10))
    assert sorted(int(t.factors["noise_scale"] / 0.4) for t in a) == list(range(10))


def test_dry_run_counts_and_flies_nothing(tmp_path, capsys):
    spec = _spec(tmp_path, SMALL)
    assert cli.main(["campaign", str(spec), "--out", str(tmp_path / "out"), "--dry-run",
                     "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert "8 tasks (1 scenario x 2 factor points x 2 observers x 2 seeds)" in err
    assert "8 to fly" in err and "on 2 workers" in err
    assert not (tmp_path / "out").exists()


def test_bad_scheduler_address_is_refused(tmp_path, capsys):
    spec = _spec(tmp_path, SMALL)
    assert cli.main(["campaign", str(spec), "--out", str(tmp_path / "o"), "--scheduler",
                     "localhost:8786"]) == 1
    assert "must be 'local' or an address like tcp://" in capsys.readouterr().err


# -- real campaigns --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory):
    """The small campaign flown on a LocalCluster of two workers."""
    d = tmp_path_factory.mktemp("local")
    spec = _spec(d, SMALL)
    out = d / "out"
    frame = run_campaign(spec, out, scheduler="local", workers=2, quiet=True)
    return spec, out, frame


def test_local_campaign_table_has_one_row_per_flight(local_campaign):
    _, out, frame = local_campaign
    table = pd.read_parquet(out / "results.parquet")
    csv = pd.read_csv(out / "results.csv")
    assert len(table) == len(csv) == 8
    assert list(table.columns[:9]) == ["task_id", "scenario", "observer", "seed",
                                       "disturbance_scale", "completed", "diverged", "failed",
                                       "reason"]
    assert sorted(zip(table.observer, table.seed, table.disturbance_scale)) == sorted(
        (o, s, k) for o in ("none", "tddobc") for s in (0, 1) for k in (1.0, 2.0))
    assert table.completed.all() and not table.diverged.any() and not table.failed.any(), \
        list(table.reason)
    assert (table.scenario == "tiny").all() and (table.version == project_version()).all()
    # The CSV carries the floats to the last digit.
    assert np.array_equal(csv[METRICS[0]].to_numpy(), table[METRICS[0]].to_numpy())
    # The factor did what it says: twice the disturbance, a larger roll error without observer.
    none = table[table.observer == "none"].set_index(["seed", "disturbance_scale"])[METRICS[0]]
    assert all(none[(s, 2.0)] > 1.5 * none[(s, 1.0)] for s in (0, 1))
    tdd = table[table.observer == "tddobc"][METRICS[0]]
    assert tdd.max() < none.min()
    assert not (out / "logs").exists()            # keep_logs: none


def test_local_campaign_statistics_match_a_hand_computation(local_campaign):
    _, out, _ = local_campaign
    table = pd.read_csv(out / "results.csv")
    summary = pd.read_csv(out / "summary.csv")
    pairs = pd.read_csv(out / "pairwise.csv")
    metric = METRICS[0]
    for observer in ("none", "tddobc"):
        for k in (1.0, 2.0):
            x = [float(v) for v in table[(table.observer == observer) &
                                         (table.disturbance_scale == k)][metric]]
            assert len(x) == 2
            mean = (x[0] + x[1]) / 2
            std = math.sqrt(((x[0] - mean) ** 2 + (x[1] - mean) ** 2) / (2 - 1))
            row = summary[(summary.observer == observer) & (summary.disturbance_scale == k) &
                          (summary.metric == metric)].iloc[0]
            assert row["n"] == 2 and row["flights"] == 2
            assert row["mean"] == pytest.approx(mean, rel=1e-12)
            assert row["std"] == pytest.approx(std, rel=1e-12)
            # The bootstrap mean of two values can only be x0, their mean, or x1: the 95 %
            # percentile interval is [min, max].
            assert row["ci_low"] == pytest.approx(min(x), rel=1e-12)
            assert row["ci_high"] == pytest.approx(max(x), rel=1e-12)
            # Paired by seed: with 2 pairs, the exact two-sided p-value is 0.5 if both
            # differences have the same sign, else 1.
            if observer == "none":
                a = table[(table.observer == "none") & (table.disturbance_scale == k)] \
                    .set_index("seed")[metric]
                b = table[(table.observer == "tddobc") & (table.disturbance_scale == k)] \
                    .set_index("seed")[metric]
                d = [a[s] - b[s] for s in (0, 1)]
                p = pairs[(pairs.disturbance_scale == k) & (pairs.metric == metric)].iloc[0]
                assert (p["a"], p["b"], p["pairs"]) == ("none", "tddobc", 2)
                assert p["median_a_minus_b"] == pytest.approx((d[0] + d[1]) / 2, rel=1e-12)
                assert p["p_value"] == (0.5 if d[0] * d[1] > 0 else 1.0)
                assert p["lower"] == ("tddobc" if d[0] + d[1] > 0 else "none")
    report = (out / "report.md").read_text()
    assert "Wilcoxon" in report and "bootstrap" in report
    assert f"{summary['mean'].iloc[0]:.4g}" in report
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "box-tiny-rms_attitude_error_deg_roll.png" in figures
    assert "line-tiny-rms_attitude_error_deg_roll.png" in figures


def test_a_metric_no_flight_could_compute_is_a_missing_value_with_its_reason(local_campaign):
    _, out, _ = local_campaign
    table = pd.read_parquet(out / "results.parquet")
    assert table["actuator_hf_rms"].isna().all()
    assert (table["missing.actuator_hf_rms"] == TINY_HF_REASON).all()
    summary = pd.read_csv(out / "summary.csv")
    hf = summary[summary.metric == "actuator_hf_rms"]
    assert len(hf) == 4 and (hf["n"] == 0).all() and (hf["flights"] == 2).all()
    assert hf["mean"].isna().all() and hf["ci_low"].isna().all()
    pairs = pd.read_csv(out / "pairwise.csv")
    assert not (pairs.metric == "actuator_hf_rms").any()        # no pair to compare
    assert (pairs.metric == METRICS[0]).sum() == 2               # the others are there
    report = (out / "report.md").read_text()
    side = report.split("### actuator_hf_rms\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert side[2:] == ["| tiny | 1 | - | - |", "| tiny | 2 | - | - |"]
    missing = report.split("## Missing values\n\n", 1)[1].split("\n\n")[1].splitlines()
    assert missing[0] == "| scenario | disturbance_scale | observer | metric | flights | reason |"
    assert sorted(missing[2:]) == sorted(f"| tiny | {k} | {o} | actuator_hf_rms | 2 | "
                                         f"{TINY_HF_REASON} |"
                                         for o in ("none", "tddobc") for k in (1, 2))
    assert "line-tiny-actuator_hf_rms.png" in {p.name for p in (out / "figures").glob("*.png")}


def test_rerun_of_a_completed_campaign_flies_nothing(local_campaign, capsys):
    spec, out, frame = local_campaign
    before = {p.name: p.stat().st_mtime_ns for p in (out / "rows").glob("*.json")}
    assert cli.main(["campaign", str(spec), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    # No cluster started (it would print its address), no flight (no row rewritten).
    assert "all 8 tasks already in" in err and "nothing to fly" in err
    assert "Dask workers at" not in err
    assert {p.name: p.stat().st_mtime_ns for p in (out / "rows").glob("*.json")} == before
    again = pd.read_parquet(out / "results.parquet")
    pd.testing.assert_frame_equal(again, frame.reset_index(drop=True), check_dtype=False)


def test_retry_failed_flies_the_failed_rows_again_and_only_them(local_campaign, tmp_path, capsys):
    """A row that says failed (as a lockstep broken on an overloaded machine leaves one) stays
    on a plain rerun; ``--retry-failed`` flies that task again, replaces its row with the
    flight's (the same metrics as the first time: the flight is the seed's), and flies nothing
    else."""
    spec, source, frame = local_campaign
    out = tmp_path / "out"
    shutil.copytree(source, out)
    rows = sorted((out / "rows").glob("*.json"))
    victim = rows[3]
    first = json.loads(victim.read_text())
    broken = {k: v for k, v in first.items() if k in ("task_id", "flight_id", "scenario",
                                                      "observer", "seed", "disturbance_scale")}
    broken.update(completed=False, diverged=False, failed=True,
                  reason="LinkError: the autopilot ran past t = 3.000 s (at 3.001 s)")
    victim.write_text(json.dumps(broken, sort_keys=True))
    others = {p.name: p.stat().st_mtime_ns for p in rows if p != victim}

    assert cli.main(["campaign", str(spec), "--out", str(out)]) == 0
    assert json.loads(victim.read_text())["failed"] is True          # kept without the flag
    assert "1 failed" in capsys.readouterr().out

    assert cli.main(["campaign", str(spec), "--out", str(out), "--retry-failed"]) == 0
    captured = capsys.readouterr()
    assert "1 failed flight in" in captured.err and "(0 failed)" in captured.out
    again = json.loads(victim.read_text())
    assert again["failed"] is False and again["completed"] is True
    assert {k: v for k, v in again.items() if k not in NOT_COMPARED} == \
        {k: v for k, v in first.items() if k not in NOT_COMPARED}
    assert {p.name: p.stat().st_mtime_ns for p in rows if p != victim} == others
    table = pd.read_parquet(out / "results.parquet")
    assert len(table) == 8 and not table.failed.any()
def _flight_columns(frame) -> pd.DataFrame:
    keep = [c for c in frame.columns if c not in NOT_COMPARED]
    return frame[keep].sort_values("task_id").reset_index(drop=True)


def _start(cmd, log):
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)


def test_scheduler_and_workers_as_processes_same_metrics_and_a_killed_worker(local_campaign,
                                                                            tmp_path):
    """A ``dask scheduler`` and two ``dask worker`` processes on loopback; one worker is killed
    (SIGKILL) while it flies. The campaign still completes with every row, and every metric
    equals the LocalCluster's to the last digit."""
    spec, _, local = local_campaign
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.txt", "w")
    procs = [_start(dask + ["--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                            "--scheduler-file", str(sched_file)], log)]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(0.5)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = [_start([sys.executable, "-m", "distributed.cli.dask_worker", address,
                           "--nthreads", "1", "--no-nanny", "--no-dashboard",
                           "--host", "127.0.0.1"], log) for _ in range(2)]
        procs += workers
        killed = []

        def kill_a_busy_worker(row, client):
            if killed:
                return
            by_pid = {pid: addr for addr, pid in client.run(os.getpid).items()}
            busy = {addr for addr, keys in client.processing().items() if keys}
            for proc in workers:
                if by_pid.get(proc.pid) in busy:
                    proc.send_signal(signal.SIGKILL)
                    killed.append(proc.pid)
                    return

        from distributed import Client
        with Client(address, timeout=10) as c:
            c.wait_for_workers(2, timeout=30)
        frame = run_campaign(spec, tmp_path / "out", scheduler=address, quiet=True,
                             on_row=kill_a_busy_worker)
        assert len(killed) == 1 and workers[[p.pid for p in workers].index(killed[0])].wait(5)
        assert len(frame) == 8 and frame.completed.all() and not frame.failed.any()
        pd.testing.assert_frame_equal(_flight_columns(frame), _flight_columns(local),
                                      check_exact=True, check_dtype=False)
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        log.close()


def test_report_of_a_two_factor_grid_marks_divergence(tmp_path):
    """The report's statistics and figures from a table written here (no flight): a 2 x 3 grid,
    3 seeds, where one observer diverges at the largest delay."""
    spec = load_spec(_spec(tmp_path, """
scenarios: [short]
observers: [none, udebc]
seeds: 3
factors:
  model_error.m: [1.0, 1.5]
  loop_delay_steps: [0, 2, 4]
metrics: [rms_position_error_m.norm]
"""))
    rows = []
    for m, delay, observer, seed in itertools.product((1.0, 1.5), (0, 2, 4), ("none", "udebc"),
                                                       range(3)):
        diverged = observer == "udebc" and delay == 4
        value = (10.0 + seed) if diverged else m + 0.1 * delay + 0.01 * seed + \
            (0.5 if observer == "none" else 0.0)
        rows.append({"task_id": f"{m}-{delay}-{observer}-{seed}", "scenario": "short",
                     "observer": observer, "seed": seed, "model_error.m": m,
                     "loop_delay_steps": delay, "completed": not diverged, "diverged": diverged,
                     "failed": False, "reason": "", "rms_position_error_m.norm": value})
    from gcs_tools.campaign.engine import write_table
    from gcs_tools.campaign.report import summarise, write_report
    frame = write_table(rows, tmp_path, ["model_error.m", "loop_delay_steps"])
    write_report(frame, spec, tmp_path)
    summary = summarise(frame, spec)
    row = summary[(summary.observer == "none") & (summary["model_error.m"] == 1.5) &
                  (summary.loop_delay_steps == 2)].iloc[0]
    assert row["mean"] == pytest.approx(1.5 + 0.2 + 0.01 + 0.5, rel=1e-12)
    assert row["std"] == pytest.approx(0.01, rel=1e-9)
    assert row["ci_low"] >= 2.2 - 1e-12 and row["ci_high"] <= 2.22 + 1e-12
    div = summary[(summary.observer == "udebc") & (summary.loop_delay_steps == 4)]
    assert list(div["diverged"]) == [3, 3]
    pairs = pd.read_csv(tmp_path / "pairwise.csv")
    # none is 0.5 above udebc in every seed where udebc holds: exact p with 3 pairs is 0.25.
    held = pairs[pairs.loop_delay_steps < 4]
    assert len(held) == 4 and (held.p_value == 0.25).all() and (held.lower == "udebc").all()
    assert ((pairs[pairs.loop_delay_steps == 4].lower) == "none").all()
    from gcs_tools.campaign.report import side_by_side
    table = side_by_side(summary, "rms_position_error_m.norm",
                         ["scenario", "model_error.m", "loop_delay_steps"]).splitlines()
    assert table[0] == "| scenario | model_error.m | loop_delay_steps | none | udebc |"
    assert len(table) == 2 + 6
    cells = {tuple(c.strip() for c in line.strip("|").split("|")[:3]): line for line in table[2:]}
    assert f"| {2.21:.4g} [" in cells[("short", "1.5", "2")]
    assert cells[("short", "1.5", "4")].endswith("(3/3 diverged) |")
    assert "diverged" not in cells[("short", "1.5", "2")]
    assert "## Observers side by side" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "figures" / "heat-short-rms_position_error_m_norm.png").stat().st_size > 0
    assert "heat-short-rms_position_error_m_norm.png" in (tmp_path / "report.md").read_text()


def test_report_of_a_choice_factor_has_no_line_over_it(tmp_path):
    """A factor of names (``sensing``) gets the box plot and the tables, not a line plot."""
    spec = load_spec(_spec(tmp_path, """
scenarios: [short]
observers: [none]
seeds: 2
factors:
  sensing: [paper, imu]
metrics: [rms_position_error_m.norm]
"""))
    rows = [{"task_id": f"{rung}-{seed}", "scenario": "short", "observer": "none", "seed": seed,
             "sensing": rung, "completed": True, "diverged": False, "failed": False,
             "reason": "", "rms_position_error_m.norm": 0.1 + seed + (rung == "imu")}
            for rung in ("paper", "imu") for seed in range(2)]
    from gcs_tools.campaign.engine import write_table
    from gcs_tools.campaign.report import summarise, write_report
    frame = write_table(rows, tmp_path, ["sensing"])
    write_report(frame, spec, tmp_path)
    summary = summarise(frame, spec)
    assert summary[summary.sensing == "imu"]["mean"].iloc[0] == pytest.approx(1.6)
    figures = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figures == ["box-short-rms_position_error_m_norm.png"]


_CAMPAIGNS = Path(__file__).parent.parent / "configs" / "campaigns"
SHIPPED = {
    "baselines-cruise-com-offset": 720, "baselines-cruise-gust": 180,
    "baselines-cruise-rotor-loss": 720, "baselines-cruise-wind": 540,
    "baselines-delay": 600, "baselines-delay-waypoint": 300, "baselines-faults-com-offset": 240,
    "baselines-faults-com-offset-in-flight": 300, "baselines-faults-rotor-loss": 240,
    "baselines-faults-rotor-loss-in-flight": 300, "baselines-gust": 60, "baselines-imu": 120,
    "baselines-imu-waypoint": 60, "baselines-model-error-inertia": 480,
    "baselines-model-error-inertia-waypoint": 240, "baselines-model-error-kf": 480,
    "baselines-model-error-kf-waypoint": 240, "baselines-model-error-mass": 720,
    "baselines-model-error-mass-waypoint": 360, "baselines-paper": 1620,
    "baselines-paper-indi": 90, "baselines-wind": 360, "baselines-wind-waypoint": 180,
    "delay": 900, "faults-com-offset": 720, "faults-com-offset-in-flight": 900,
    "faults-rotor-loss": 720, "faults-rotor-loss-in-flight": 900, "ground-effect-landing": 360,
    "gust": 360, "model-error-inertia": 600, "model-error-kf": 600, "model-error-mass": 900,
    "paper-claims": 360, "sensing-claims": 720, "sensing-delay": 540, "sensing-gyro-noise": 720,
    "sensing-mocap-latency": 720, "sensing-model-error-inertia": 540, "sensing-model-error-mass": 540,
    "smoke": 8,
    "wind-force-observer": 1080, "wind-force-observer-spiral": 1080,
    "wind-force-observer-spiral-turbulence": 1440, "wind-force-observer-turbulence": 1440,
}
"""Every SPEC in configs/campaigns/ and the flights it expands to (at its own ``seeds``)."""


def test_every_shipped_spec_is_listed():
    """A SPEC added to configs/campaigns/ (or renamed, or removed) without its line in
    :data:`SHIPPED` fails here, so none goes untested by the check below."""
    names = {p.stem for p in _CAMPAIGNS.glob("*.yaml")}
    assert not names - set(SHIPPED), f"SPECs not in SHIPPED: {sorted(names - set(SHIPPED))}"
    assert not set(SHIPPED) - names, f"SHIPPED names no SPEC: {sorted(set(SHIPPED) - names)}"


@pytest.mark.parametrize("path", sorted(_CAMPAIGNS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_specs_load_and_expand(path):
    """Each shipped SPEC loads (every check of ``load_spec``: names, factors, scenario files,
    controller and observer pairs) and expands to one task a cell and seed: the product of its
    own lists, counted here from the YAML, and the number :data:`SHIPPED` holds for it."""
    tasks = expand(load_spec(path))
    raw = yaml.safe_load(path.read_text())
    observers = raw.get("observers", "all")
    cells = (len(raw["scenarios"]) * math.prod(len(v) for v in (raw.get("factors") or {}).values())
             * len(raw.get("controllers", [None]))
             * len(OBSERVERS if observers == "all" else observers))
    seeds = raw["seeds"]
    assert len(tasks) == cells * (seeds if isinstance(seeds, int) else len(seeds))
    assert len({t.task_id for t in tasks}) == len(tasks)
    assert len(tasks) == SHIPPED.get(path.stem), f"add {path.stem} to SHIPPED"


def test_tasks_are_flown_seed_by_seed(tmp_path, monkeypatch):
    """run_campaign hands the cluster every cell's seed 0 before any seed 1: an interrupted
    campaign leaves the cells with the same seeds, and a rerun flies the rest in that order."""
    from gcs_tools.campaign import engine
    spec = _spec(tmp_path, "scenarios: [short]\nobservers: [none, cdobc]\nseeds: 3\nfactors:\n"
                           "  disturbance_scale: [1.0, 1.2]\n")
    flown = []

    class Handed(Exception):
        pass

    def fly(todo, *args):
        flown.extend(todo)
        raise Handed
    monkeypatch.setattr(engine, "_fly", fly)
    with pytest.raises(Handed):
        run_campaign(spec, tmp_path / "out", quiet=True, report=False)
    assert len(flown) == 12 and [t.seed for t in flown] == sorted(t.seed for t in flown)
    assert [t.seed for t in expand(load_spec(spec))] != [t.seed for t in flown]   # not as expanded
