"""A flight's identity: a hash of everything that decides what the SITL flies, and nothing else.

Two tasks of two campaigns with the same ``flight_id`` are the same flight, so one campaign may
take the other's row instead of flying it again (:mod:`.reuse`; ``docs/campaigns.md``, "Reusing
another campaign's flights"). The identity hashes, as canonical JSON:

- the scenario as the simulator and the autopilot resolve it: the YAML the worker writes
  (:func:`scenario_text`), read back with the project's loader
  (:func:`dobc_sitl_shared.config.load_scenario`), so a key left out and the same key at its
  default give one identity; its ``sensors`` overrides merged into the vehicle file's sensors
  (:func:`dobc_sitl_shared.config.load_sensors`); without its ``name``, ``description`` and
  file path, which no flight reads;
- the observer, the seed, and the autopilot parameters set before arming (the SPEC's ``params``
  and ``param.*``, ``controller`` and ``force_observer`` factors), as given;
- the project's version;
- the configuration files both programs read at start-up, parsed: the vehicle
  (``configs/vehicle/crazyflie2.yaml``), the controllers (``configs/controllers``), the
  autopilot's settings (``configs/autopilot.yaml``) and the estimators'
  (``configs/estimation.yaml``). A row is valid only for the numbers it was flown with.

Not the speed (``--speed max`` flies the same lockstep steps as ``--speed 1``), the scenario's
file name, the campaign's name, ``keep_logs``: none changes a flight.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import tempfile
from pathlib import Path

import yaml

from dobc_sitl_shared.config import (
    configs_dir,
    load_controller,
    load_scenario,
    load_sensors,
    load_vehicle,
    load_yaml,
)

__all__ = ["flight_id", "resolved_scenario", "scenario_text", "sitl_configs",
           "SCENARIO_FIELDS_IGNORED"]

SCENARIO_FIELDS_IGNORED = ("name", "description", "path")
"""Fields of a loaded :class:`~dobc_sitl_shared.config.Scenario` that no flight reads (the
table's ``scenario`` column is a name, not an input)."""


def scenario_text(scenario_yaml: dict) -> str:
    """The scenario file a worker writes for a task (``task.run_task``) and flies."""
    return yaml.safe_dump(scenario_yaml, sort_keys=False)


def _canonical(value):
    """Plain JSON values: tuples as lists, dataclasses as dicts."""
    if dataclasses.is_dataclass(value):
        value = dataclasses.asdict(value)
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def resolved_scenario(scenario_yaml: dict) -> dict:
    """The scenario as the SITL resolves it: written as the worker writes it, loaded with
    :func:`~dobc_sitl_shared.config.load_scenario` (defaults filled in, values checked and
    converted), the ``sensors`` overrides merged into the vehicle file's sensors."""
    with tempfile.TemporaryDirectory(prefix="flight-id-") as folder:
        path = Path(folder) / "scenario.yaml"
        path.write_text(scenario_text(scenario_yaml))
        scenario = load_scenario(path)
    out = _canonical(scenario)
    for key in SCENARIO_FIELDS_IGNORED:
        out.pop(key)
    out["sensors"] = _canonical(load_sensors(overrides=scenario.sensors))
    return out


def sitl_configs() -> dict:
    """The configuration files the simulator and the autopilot read at start-up, parsed."""
    return _canonical({"vehicle": load_vehicle(), "controllers": load_controller(),
                       "autopilot": load_yaml(configs_dir() / "autopilot.yaml"),
                       "estimation": load_yaml(configs_dir() / "estimation.yaml")})


def flight_id(scenario_yaml: dict, observer: str, seed: int, params: dict, version: str,
              configs: dict | None = None, cache: dict | None = None) -> str:
    """The flight's identity (16 hexadecimal digits of a SHA-256).

    Parameters
    ----------
    scenario_yaml : dict
        The scenario's contents with the simulator factors applied (``Task.scenario_yaml``).
    observer : str
    seed : int
    params : dict
        Autopilot parameters set before arming (``Task.params``).
    version : str
        The project version the flight is (or was) flown with.
    configs : dict, optional
        :func:`sitl_configs` (read now when not given).
    cache : dict, optional
        Resolved scenarios by their JSON, for callers identifying many tasks.

    Examples
    --------
    >>> from gcs_tools.campaign.spec import _scenario_file
    >>> data = _scenario_file("trajectory")[1] | {"sensing": "imu"}
    >>> a = flight_id(data, "cdobc", 0, {}, "0.1.0")
    >>> a == flight_id(data | {"estimator": "ekf"}, "cdobc", 0, {}, "0.1.0")   # the default
    True
    >>> a == flight_id(data, "cdobc", 1, {}, "0.1.0")
    False
    """
    key = json.dumps(scenario_yaml, sort_keys=True, default=str)
    if cache is not None and key in cache:
        scenario = cache[key]
    else:
        scenario = resolved_scenario(scenario_yaml)
        if cache is not None:
            cache[key] = scenario
    text = json.dumps({"scenario": scenario, "observer": observer, "seed": seed,
                       "params": _canonical(params), "version": version,
                       "configs": sitl_configs() if configs is None else configs},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
