"""A flight's identity and reuse across campaigns (``gcs_tools/campaign/identity.py``,
``reuse.py``; ``docs/campaigns.md``, "Reusing another campaign's flights").

No SITL flies here: identities are computed from real SPECs and scenarios, and the reusing
campaign runs against a scheduler address where nothing listens, so a task that were flown
would fail to connect.
"""
from __future__ import annotations

import io
import json
from pathlib import Path

import pandas as pd
import pytest
import yaml

from dobc_sitl_shared.config import ConfigError, configs_dir, load_yaml
from gcs_tools.campaign import engine, expand, load_spec, run_campaign
from gcs_tools.campaign.identity import flight_id, sitl_configs
from gcs_tools.campaign.spec import _scenario_file

GYRO = "sensors.gyro.noise_density_deg_s_rthz"
NOWHERE = "tcp://127.0.0.1:9"
"""A scheduler address nothing answers: a campaign that tried to fly would fail."""


def _spec(tmp_path: Path, name: str, **keys) -> Path:
    data = {"name": name, "scenarios": ["trajectory"], "observers": ["none", "cdobc"],
            "seeds": 2, "factors": {"sensing": ["imu"]}, **keys}
    path = tmp_path / f"{name}.yaml"
    path.write_text(json.dumps(data))
    return path


def _trajectory_imu() -> dict:
    return {**_scenario_file("trajectory")[1], "sensing": "imu"}


def test_a_key_at_its_default_is_the_same_flight_as_the_key_left_out():
    data, configs = _trajectory_imu(), sitl_configs()
    vehicle = load_yaml(configs_dir() / "vehicle" / "crazyflie2.yaml")["sensors"]
    assert vehicle["gyro"]["noise_density_deg_s_rthz"] == 0.01
    base = flight_id(data, "cdobc", 0, {}, "0.1.0", configs)
    same = [data | {"sensors": {"gyro": {"noise_density_deg_s_rthz": 0.01}}},
            data | {"sensors": {"mocap": {"latency_s": vehicle["mocap"]["latency_s"]}}},
            data | {"estimator": "ekf"},                     # the imu rung's default estimator
            data | {"noise": {**data["noise"], "hold_s": 0.1}},   # the loader's default
            data | {"loop_delay_steps": 0, "disturbance_scale": 1}]
    for variant in same:
        assert flight_id(variant, "cdobc", 0, {}, "0.1.0", configs) == base, variant


def test_every_input_of_a_flight_changes_its_identity():
    data, configs = _trajectory_imu(), sitl_configs()
    base = flight_id(data, "cdobc", 0, {}, "0.1.0", configs)
    changed = {
        "gyro noise": (data | {"sensors": {"gyro": {"noise_density_deg_s_rthz": 0.02}}},
                       "cdobc", 0, {}, "0.1.0", configs),
        "estimator": (data | {"estimator": "complementary"}, "cdobc", 0, {}, "0.1.0", configs),
        "duration": (data | {"duration_s": 139.0}, "cdobc", 0, {}, "0.1.0", configs),
        "observer": (data, "udebc", 0, {}, "0.1.0", configs),
        "seed": (data, "cdobc", 1, {}, "0.1.0", configs),
        "params": (data, "cdobc", 0, {"MPC_XY_CRUISE": 1.0}, "0.1.0", configs),
        "version": (data, "cdobc", 0, {}, "0.1.1", configs),
        "vehicle": (data, "cdobc", 0, {}, "0.1.0",
                    configs | {"vehicle": configs["vehicle"] | {"m": 0.0281}}),
        "controllers": (data, "cdobc", 0, {}, "0.1.0",
                        configs | {"controllers": {**configs["controllers"], "pid": {}}}),
    }
    ids = {what: flight_id(*args) for what, args in changed.items()}
    assert base not in ids.values()
    assert len(set(ids.values())) == len(ids)


def test_speed_and_names_do_not_change_a_flight(tmp_path):
    renamed = tmp_path / "spiral-copy.yaml"
    renamed.write_text(yaml.safe_dump({**_scenario_file("trajectory")[1], "name": "spiral-copy",
                                       "description": "the same spiral under another name"}))
    a = expand(load_spec(_spec(tmp_path, "first")))
    b = expand(load_spec(_spec(tmp_path, "second", speed=4, scenarios=[str(renamed)],
                               keep_logs="all")))
    assert [t.flight_id for t in a] == [t.flight_id for t in b] and len(a) == 4
    assert not {t.task_id for t in a} & {t.task_id for t in b}      # the speed is in task_id
    assert len({t.flight_id for t in a}) == 4


def _source(tmp_path: Path, **keys) -> tuple[Path, list]:
    """A campaign folder as an older campaign left it: spec.json without params, rows without
    flight_id, one of them failed; a factor at its default (noise_scale 1)."""
    spec = load_spec(_spec(tmp_path, "claims", factors={"sensing": ["imu"], "estimator": ["ekf"],
                                                        "noise_scale": [1.0]}, **keys))
    folder = tmp_path / "results" / "claims"
    (folder / "rows").mkdir(parents=True)
    record = engine._spec_record(spec)
    del record["params"], record["speed"], record["reuse"]
    (folder / "spec.json").write_text(json.dumps(record))
    tasks = expand(spec)
    for i, task in enumerate(tasks):
        engine._save_row(folder, {"task_id": task.task_id, "scenario": task.scenario,
                                  "observer": task.observer, "seed": task.seed, **task.factors,
                                  "completed": True, "diverged": False, "failed": i == 3,
                                  "reason": "", "rms_attitude_error_deg.roll": 0.1 + i,
                                  "controller": "backstepping", "version": "0.1.0"})
    return folder, tasks


def test_an_old_row_whose_inputs_changed_since_gets_no_identity(tmp_path):
    """A row without flight_id is identified from its SPEC and scenario files as they are now,
    and only when they still give its own task_id: else it would be taken for a flight it was
    not (the SPEC's params or the scenario edited after it flew)."""
    from gcs_tools.campaign import reuse
    scenario = tmp_path / "spiral.yaml"
    scenario.write_text(yaml.safe_dump(_scenario_file("trajectory")[1]))
    folder, flown = _source(tmp_path, scenarios=[str(scenario)])
    source = reuse._load(folder, engine.load_rows(folder))
    assert set(source.rows) == {t.flight_id for i, t in enumerate(flown) if i != 3}
    assert source.unidentified == 0
    spec = tmp_path / "claims.yaml"
    data = json.loads(spec.read_text())
    spec.write_text(json.dumps(data | {"params": {"MPC_XY_CRUISE": 1.0}}))
    source = reuse._load(folder, engine.load_rows(folder))
    assert not source.rows and source.unidentified == 3
    spec.write_text(json.dumps(data))
    scenario.write_text(yaml.safe_dump(_scenario_file("trajectory")[1] | {"duration_s": 139.0}))
    source = reuse._load(folder, engine.load_rows(folder))
    assert not source.rows and source.unidentified == 3


def test_a_campaign_takes_identical_flights_rows_instead_of_flying_them(tmp_path):
    source, flown = _source(tmp_path)
    spec = _spec(tmp_path, "gyro", factors={"sensing": ["imu"], GYRO: [0.01]}, reuse=["claims"],
                 seeds=[0, 1])
    out = tmp_path / "results" / "gyro"
    # The dry run says how many, and copies nothing.
    lines = []

    class Lines:
        def write(self, text):
            lines.append(text)

        def flush(self):
            pass
    run_campaign(spec, out, dry_run=True, stream=Lines(), workers=1)
    text = "".join(lines)
    assert f"3 flights would be reused: 3 from {source} (3 identified flights there)" in text
    assert "4 tasks (1 scenario x 1 factor point x 2 observers x 2 seeds), 3 already in" in text
    assert "(3 of them reused), 1 to fly" in text
    assert not out.exists()
    # Seed 1 of 'cdobc' failed there (an error, not a flight): flown again, not copied. The
    # campaign of seed 0 alone has nothing left to fly: it ends without a cluster.
    frame = run_campaign(_spec(tmp_path, "gyro", factors={"sensing": ["imu"], GYRO: [0.01]},
                               reuse=["claims"], seeds=[0]), out, scheduler=NOWHERE,
                         quiet=True, report=False)
    rows = engine.load_rows(out)
    tasks = {t.task_id: t for t in expand(load_spec(spec))}
    assert len(rows) == 2 and len(frame) == 2 and frame["reused_from"].notna().all()
    for task_id, row in rows.items():
        task = tasks[task_id]
        origin = next(t for t in flown if t.flight_id == task.flight_id)
        assert task.task_id != origin.task_id
        assert row["reused_from"] == f"{source}:{origin.task_id}"
        assert (row["scenario"], row["observer"], row["seed"]) == (
            task.scenario, task.observer, task.seed)
        # The source's factors: a column only there is dropped; one the metrics write is kept.
        assert row[GYRO] == 0.01 and row["sensing"] == "imu" and "noise_scale" not in row
        assert row["estimator"] == "ekf"
        assert row["flight_id"] == task.flight_id
        assert row["rms_attitude_error_deg.roll"] == 0.1 + flown.index(origin)
        assert row["controller"] == "backstepping"       # a metric column, kept


def test_sequential_counts_copied_rows_and_own_rows_gain_flight_id(tmp_path):
    source, flown = _source(tmp_path)
    out = tmp_path / "results" / "gyro"
    spec = _spec(tmp_path, "gyro", factors={"sensing": ["imu"], GYRO: [0.01]}, reuse=["claims"],
                 observers=["none"], sequential={"min_seeds": 2, "rel_half_width": 0.5,
                                                 "metrics": ["rms_attitude_error_deg.roll"]})
    # Its own seed 0, flown before rows carried flight_id: the table gets it from the task.
    own = expand(load_spec(spec))[0]
    engine._save_row(out, {"task_id": own.task_id, "scenario": "trajectory", "observer": "none",
                           "seed": 0, GYRO: 0.01, "sensing": "imu", "completed": True,
                           "diverged": False, "failed": False, "rms_attitude_error_deg.roll": 0.1})
    frame = run_campaign(spec, out, scheduler=NOWHERE, quiet=True, report=False)
    assert sorted(frame["seed"]) == [0, 1]      # its own seed 0, seed 1 reused: the cell is done
    assert frame.set_index("seed")["reused_from"].isna().tolist() == [True, False]
    assert frame["flight_id"].notna().all()
    assert set(frame["flight_id"]) == {t.flight_id for t in flown if t.observer == "none"}
    table = pd.read_csv(out / "results.csv")
    assert "flight_id" in table.columns and "reused_from" in table.columns


def test_bad_reuse_entries_are_refused_naming_the_file_and_key(tmp_path):
    for value, key in ((3, "reuse"), ([""], "reuse[0]"), (["a", 4], "reuse[1]"),
                       (["a", "a"], "reuse")):
        path = _spec(tmp_path, "bad", reuse=value)
        with pytest.raises(ConfigError) as err:
            load_spec(path)
        assert err.value.path == str(path) and err.value.key == key
    _source(tmp_path)
    out = tmp_path / "results" / "gyro"
    (tmp_path / "results" / "empty").mkdir()
    for value, why in ((["empty"], r"is not a campaign folder \(no spec.json there\)"),
                       ([f"{tmp_path / 'results' / 'empty'}/"], "is not a campaign folder"),
                       (["claims"], "is this campaign's own folder")):
        path = _spec(tmp_path, "bad", reuse=value)
        where = tmp_path / "results" / ("claims" if value == ["claims"] else "gyro")
        with pytest.raises(ConfigError, match=why) as err:
            run_campaign(path, where if value == ["claims"] else out, dry_run=True, quiet=True)
        assert err.value.path == str(path) and err.value.key == "reuse[0]"
    # A SPEC's folder that is not there at all: nothing to take, said, and the campaign goes on.
    lines = io.StringIO()
    run_campaign(_spec(tmp_path, "later", reuse=["nothere"]), out, dry_run=True, stream=lines)
    assert "0 flights would be reused: 0 from " in lines.getvalue()
    assert "nothere (not there: nothing flown into it yet)" in lines.getvalue(), lines.getvalue()
    with pytest.raises(ConfigError, match="--reuse: elsewhere: "):
        run_campaign(_spec(tmp_path, "ok"), out, dry_run=True, reuse=["elsewhere"])
