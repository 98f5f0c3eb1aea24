"""A campaign's SPEC file: what to fly (``docs/campaigns.md``), loaded, checked and expanded into
tasks.

A task is one flight: a scenario, an observer, a seed, and one value of every factor. Factors are
crossed as a full grid, or sampled by a seeded Latin hypercube
(:class:`scipy.stats.qmc.LatinHypercube`). Each task is keyed on a hash of everything that decides
its flight (the scenario file's contents with the factors applied, the observer, the seed, the
autopilot parameters, the simulation speed) and the project's version, so a rerun of a campaign
knows which flights it already has; and carries its flight's identity (:mod:`.identity`), which
another campaign's identical flight shares, so that one may reuse the other's row (the SPEC's
``reuse`` key, :mod:`.reuse`).
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np

from dobc_sitl_shared.config import (
    MODEL_ERROR_KEYS,
    POSITION_SOURCES,
    SENSING_RUNGS,
    ConfigError,
    check_aerodynamics,
    check_estimator,
    check_faults,
    check_payload,
    check_wind,
    load_scenario,
    load_yaml,
    require,
)
from dobc_sitl_shared.controllers import CONTROLLERS, CTRL_TYPE
from dobc_sitl_shared.estimators import ESTIMATORS
from dobc_sitl_shared.observers import OBSERVERS

from .identity import flight_id, sitl_configs
from .sequential import MIN_SEEDS_LOWEST, SequentialRule

__all__ = ["CampaignSpec", "Factor", "Task", "load_spec", "expand", "project_version",
           "FACTOR_KINDS", "KEEP_LOGS", "DEFAULT_METRICS"]

KEEP_LOGS = ("all", "failed", "none")
DESIGNS = ("grid", "lhs")
DEFAULT_METRICS = ("rms_position_error_m.norm", "rms_attitude_error_deg.roll",
                   "rms_attitude_error_deg.pitch")
"""Headline metrics of a report when the SPEC names none (columns of the results table)."""

FACTOR_KINDS = {
    **{f"model_error.{k}": "positive" for k in MODEL_ERROR_KEYS},
    "loop_delay_steps": "count",
    "disturbance_scale": "non-negative",
    "noise_scale": "non-negative",
    "noise.var_pos_m2": "non-negative",
    "noise.var_vel_m2_s2": "non-negative",
    "wind.east_m_s": "number",
    "wind.north_m_s": "number",
    "wind.up_m_s": "number",
    "wind.turbulence.w20_m_s": "non-negative",
    "faults.rotor_loss.loss": "non-negative",
    "faults.slow_rotor.time_constant_s": "non-negative",
    "faults.battery_sag.capacity_j": "non-negative",
    "faults.battery_sag.empty_speed_ratio": "non-negative",
    "payload.pick_up.mass_kg": "non-negative",
    "payload.drop.mass_kg": "non-negative",
    "payload.com_offset.x_m": "number",
    "payload.com_offset.y_m": "number",
    **{f"{section}.{kind}.start_s": "non-negative" for section, kind in (
        ("faults", "rotor_loss"), ("faults", "slow_rotor"), ("faults", "battery_sag"),
        ("payload", "pick_up"), ("payload", "drop"), ("payload", "com_offset"))},
    "sensors.gyro.noise_density_deg_s_rthz": "non-negative",
    "sensors.accel.noise_density_ug_rthz": "non-negative",
    "sensors.mocap.latency_s": "non-negative",
    "sensors.position_source": POSITION_SOURCES,
    "sensing": SENSING_RUNGS,
    "estimator": ESTIMATORS,
    "controller": CONTROLLERS,
    "force_observer": "switch",
}
"""The simulator's factors by name, with the values each takes: a kind of number, or the names
a choice takes (``sensing``, ``estimator``: a list of them, no range; an estimator must fit
the scenario's rung, ``dobc_sitl_shared.config.check_estimator``; ``controller``: sets
``CTRL_TYPE``, also given as the SPEC's ``controllers: [...]``; ``force_observer``, a switch
(``[false, true]``; YAML reads ``off``, ``on`` as these): sets ``FOBS_ENABLE``, backstepping
only). Besides these, ``param.NAME`` sets the autopilot parameter
NAME (any number) over MAVLink before arming."""

WIND_MEAN_FACTORS = ("wind.east_m_s", "wind.north_m_s", "wind.up_m_s")
"""The factors setting a component of the scenario's ``wind.mean_enu_m_s`` (E, N, U; the others
stay as the scenario has them, 0 without one). ``wind.turbulence.w20_m_s`` sets the turbulence's
wind at 20 ft. A wind factor needs scenarios with ``aerodynamics`` (``docs/disturbances.md``)."""


SENSOR_FACTORS = ("sensors.gyro.noise_density_deg_s_rthz", "sensors.accel.noise_density_ug_rthz",
                  "sensors.mocap.latency_s", "sensors.position_source")
"""The factors setting a key of the scenario's ``sensors`` overrides (``sensors.PART.KEY``, in
the vehicle file's units: the gyro's and the accelerometer's noise densities, deg/s/sqrt(Hz) and
ug/sqrt(Hz), the motion capture's latency, s; issue 22's finding 2; and
``sensors.position_source``, ``mocap`` or ``flow``, the Flow deck). They act on the imu rung
only: a scenario (or ``sensing`` factor) on the paper rung refuses the SPEC on load."""


ITEM_FACTORS = {
    "faults.rotor_loss.loss": ("faults", "rotor_loss", "loss", {"rotor": 1}),
    "faults.slow_rotor.time_constant_s": ("faults", "slow_rotor", "time_constant_s", {"rotor": 1}),
    "faults.battery_sag.capacity_j": ("faults", "battery_sag", "capacity_j", {}),
    "faults.battery_sag.empty_speed_ratio": ("faults", "battery_sag", "empty_speed_ratio", {}),
    "payload.pick_up.mass_kg": ("payload", "pick_up", "mass_kg", {}),
    "payload.drop.mass_kg": ("payload", "drop", "mass_kg", {}),
    "payload.com_offset.x_m": ("payload", "com_offset", 0, {"offset_m": [0.0, 0.0]}),
    "payload.com_offset.y_m": ("payload", "com_offset", 1, {"offset_m": [0.0, 0.0]}),
    **{name: (*name.split(".")[:2], "start_s", None)
       for name in FACTOR_KINDS if name.endswith(".start_s")},
}
"""The factors setting a key of the first item of a kind in the scenario's ``faults`` or
``payload`` (``LIST.KIND.KEY``; ``com_offset``'s ``x_m``, ``y_m`` are ``offset_m``'s two
components): ``(list, kind, key, the other keys of an item the factor adds when the scenario has
none)``. An added rotor fault is rotor 1's from arming; a mass of 0 removes the payload item
(nothing carried). ``LIST.KIND.start_s`` (scenario time, s from arming: a fault arriving in
flight) adds no item (``None``): it times the one the scenario has or another factor of its kind
adds, is applied after the others, and is refused on load when there is none, or when it is not
before the scenario's ``duration_s``. Each scenario with the factors' first values is checked on
load (``docs/disturbances.md``, "Faults and payloads")."""


def project_version() -> str:
    """The installed project's version (part of every task's key)."""
    try:
        return metadata.version("dobc-sitl")
    except metadata.PackageNotFoundError:     # pragma: no cover - running from a bare checkout
        return "unknown"


@dataclass(frozen=True)
class Factor:
    """One factor of a campaign.

    Attributes
    ----------
    name : str
        As in the SPEC (``model_error.m``, ``loop_delay_steps``, ``param.DOB_TD_R``...): the
        results table's column.
    values : tuple or None
        Explicit values (a list in the SPEC, or a range with ``num``/``step``, expanded).
    low, high : float or None
        A range given as bounds only (``{from: a, to: b}``): sampled designs draw in it.
    integer : bool
        Values are whole numbers (``loop_delay_steps``).
    """

    name: str
    values: tuple | None
    low: float | None = None
    high: float | None = None
    integer: bool = False

    def value_at(self, u: float):
        """The factor's value at the unit-interval coordinate ``u`` of a sampled design."""
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        x = self.low + u * (self.high - self.low)
        return int(round(x)) if self.integer else float(x)


@dataclass(frozen=True)
class CampaignSpec:
    """A loaded, checked SPEC (see ``docs/campaigns.md`` for the file)."""

    name: str
    path: str
    scenarios: tuple[str, ...]
    observers: tuple[str, ...]
    seeds: tuple[int, ...]
    factors: tuple[Factor, ...]
    design: str = "grid"
    samples: int = 0
    sampling_seed: int = 0
    keep_logs: str = "failed"
    speed: str = "max"
    metrics: tuple[str, ...] = DEFAULT_METRICS
    params: dict = field(default_factory=dict)
    sequential: SequentialRule | None = None
    reuse: tuple[str, ...] = ()
    """Campaign folders whose rows of identical flights this one takes instead of flying them
    (as written in the SPEC: a bare name is a folder beside the campaign's own, ``reuse.py``)."""


@dataclass(frozen=True)
class Task:
    """One flight of a campaign: what a Dask worker receives (plain data, picklable).

    Attributes
    ----------
    task_id : str
        Hash of the inputs and the project version (the resume key).
    scenario : str
        The scenario's name (the table's ``scenario``).
    scenario_yaml : dict
        The scenario file's contents with the simulator factors applied: the worker writes it
        to a file of its own and flies that.
    observer : str
    seed : int
    factors : dict
        Factor name -> value, as in the SPEC (the table's factor columns).
    params : dict
        Autopilot parameters set before arming (the SPEC's ``params`` and ``param.*`` factors).
    speed : str
    keep_logs : str
    flight_id : str
        The flight's identity (:func:`.identity.flight_id`): what the SITL flies, without the
        speed and the names; the same in every campaign that flies this flight.
    """

    task_id: str
    scenario: str
    scenario_yaml: dict
    observer: str
    seed: int
    factors: dict
    params: dict
    speed: str
    keep_logs: str
    flight_id: str = ""


def _err(path, key, message):
    return ConfigError(path, key, message)


def _names(value, known, path, key, what) -> tuple[str, ...]:
    if value == "all" and known is not None:
        return tuple(known)
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items or not all(isinstance(v, str) for v in items):
        raise _err(path, key, f"must be a list of {what} names" + (" or 'all'" if known else ""))
    if known is not None:
        unknown = [v for v in items if v not in known]
        if unknown:
            raise _err(path, key, f"unknown {what} {unknown[0]!r}; choose from "
                       f"{', '.join(known)} or 'all'")
    if len(set(items)) != len(items):
        raise _err(path, key, "lists a name twice")
    return tuple(items)


def _check_value(name: str, value, path, key):
    kind = "number" if name.startswith("param.") else FACTOR_KINDS[name]
    if kind == "switch":
        if not isinstance(value, bool):
            raise _err(path, key, f"must be false or true (off or on), got {value!r}")
        return value
    if isinstance(kind, tuple):
        if value not in kind:
            raise _err(path, key, f"must be one of {', '.join(kind)}, got {value!r}")
        return value
    if kind == "count":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise _err(path, key, f"must be a whole number of steps, 0 or more, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(path, key, f"must be a finite number, got {value!r}")
    if kind == "positive" and value <= 0:
        raise _err(path, key, f"must be a positive scale factor (1 = no error), got {value!r}")
    if kind == "non-negative" and value < 0:
        raise _err(path, key, f"must be 0 or more, got {value!r}")
    return value


def _factor(name: str, raw, path, design: str) -> Factor:
    key = f"factors.{name}"
    if not (name in FACTOR_KINDS or (name.startswith("param.") and len(name) > 6)):
        raise _err(path, key, "unknown factor (known: " + ", ".join(FACTOR_KINDS) +
                   ", or param.NAME for an autopilot parameter)")
    integer = FACTOR_KINDS.get(name) == "count"
    if isinstance(raw, list):
        if not raw:
            raise _err(path, key, "needs at least one value")
        values = tuple(_check_value(name, v, path, f"{key}[{i}]") for i, v in enumerate(raw))
        if len(set(values)) != len(values):
            raise _err(path, key, "lists a value twice")
        return Factor(name, values, integer=integer)
    if isinstance(FACTOR_KINDS.get(name), tuple):
        raise _err(path, key, f"must be a list of values among {', '.join(FACTOR_KINDS[name])}")
    if FACTOR_KINDS.get(name) == "switch":
        raise _err(path, key, "must be a list of false, true (off, on)")
    if not isinstance(raw, dict):
        raise _err(path, key, "must be a list of values or a range {from: A, to: B, num: N} "
                   "(or step: S; a Latin hypercube may leave both out)")
    unknown = sorted(set(raw) - {"from", "to", "num", "step"})
    if unknown:
        raise _err(path, f"{key}.{unknown[0]}", "unknown key (known: from, num, step, to)")
    low = _check_value(name, require(raw, "from", path, int if integer else float, key), path,
                       f"{key}.from")
    high = _check_value(name, require(raw, "to", path, int if integer else float, key), path,
                        f"{key}.to")
    if high <= low:
        raise _err(path, f"{key}.to", f"must be above from ({low})")
    if "num" in raw and "step" in raw:
        raise _err(path, key, "give num or step, not both")
    if "num" in raw:
        num = require(raw, "num", path, int, key)
        if num < 2:
            raise _err(path, f"{key}.num", "must be 2 or more")
        values = np.linspace(low, high, num)
        values = tuple(int(round(v)) for v in values) if integer else tuple(float(v) for v in values)
        if len(set(values)) != len(values):
            raise _err(path, f"{key}.num", "gives repeated whole numbers; use fewer values")
        return Factor(name, values, integer=integer)
    if "step" in raw:
        step = require(raw, "step", path, int if integer else float, key)
        if step <= 0:
            raise _err(path, f"{key}.step", "must be positive")
        n = int(math.floor((high - low) / step + 1e-9))
        values = tuple(low + i * step for i in range(n + 1))
        if not integer:
            values = tuple(float(v) for v in values)
        return Factor(name, values, integer=integer)
    if design == "grid":
        raise _err(path, key, "a range in a grid needs num or step (a Latin hypercube samples "
                   "bounds alone)")
    return Factor(name, None, float(low), float(high), integer)


def load_spec(path: str | Path) -> CampaignSpec:
    """Load and check a SPEC file; every error names the file and the key.

    Scenarios are resolved here (names from ``configs/scenarios``, or paths relative to the
    SPEC's folder, then to the working directory), so a bad one fails before anything flies.
    """
    path = Path(path)
    data = load_yaml(path)
    known = {"name", "description", "scenarios", "observers", "controllers", "seeds", "factors",
             "design",
             "samples", "sampling_seed", "keep_logs", "speed", "metrics", "params", "sequential",
             "reuse"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise _err(path, unknown[0], f"unknown key (known: {', '.join(sorted(known))})")
    name = require(data, "name", path, str, default=path.stem)
    if "scenarios" not in data:
        raise _err(path, "scenarios", "missing key")
    scenarios = []
    for i, item in enumerate(_names(data["scenarios"], None, path, "scenarios", "scenario")):
        scenarios.append(_resolve_scenario(item, path, f"scenarios[{i}]"))
    if "observers" not in data:
        raise _err(path, "observers", "missing key")
    observers = _names(data["observers"], OBSERVERS, path, "observers", "observer")
    seeds_raw = data.get("seeds")
    if seeds_raw is None:
        raise _err(path, "seeds", "missing key (a number of seeds, 0..N-1, or a list of seeds)")
    if isinstance(seeds_raw, list):
        if not seeds_raw or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                    for s in seeds_raw) or len(set(seeds_raw)) != len(seeds_raw):
            raise _err(path, "seeds", "a list of seeds must hold distinct whole numbers >= 0")
        seeds = tuple(seeds_raw)
    else:
        n = require(data, "seeds", path, int)
        if n < 1:
            raise _err(path, "seeds", f"must be 1 or more, got {n}")
        seeds = tuple(range(n))
    design = require(data, "design", path, str, default="grid")
    if design not in DESIGNS:
        raise _err(path, "design", f"must be one of {', '.join(DESIGNS)}, got {design!r}")
    factors_raw = require(data, "factors", path, dict, default={})
    factors = tuple(_factor(str(k), v, path, design) for k, v in factors_raw.items())
    factors = _controllers(data, factors, path, observers)
    _check_wind_factors(factors, scenarios, path)
    _check_item_factors(factors, scenarios, path)
    _check_estimator_factor(factors, scenarios, path)
    _check_sensor_factors(factors, scenarios, path)
    samples = require(data, "samples", path, int, default=0)
    if design == "lhs":
        if samples < 1:
            raise _err(path, "samples", "a Latin hypercube needs samples: N (1 or more)")
        if not factors:
            raise _err(path, "factors", "a Latin hypercube needs at least one factor")
    elif "samples" in data:
        raise _err(path, "samples", "only for design: lhs")
    keep = require(data, "keep_logs", path, str, default="failed")
    if keep not in KEEP_LOGS:
        raise _err(path, "keep_logs", f"must be one of {', '.join(KEEP_LOGS)}, got {keep!r}")
    speed = data.get("speed", "max")
    if speed != "max" and (isinstance(speed, bool) or not isinstance(speed, (int, float))
                           or not speed > 0):
        raise _err(path, "speed", f"must be 'max' or a positive number, got {speed!r}")
    metrics = data.get("metrics", list(DEFAULT_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) for m in metrics):
        raise _err(path, "metrics", "must be a list of metric column names, e.g. "
                   "rms_position_error_m.norm")
    params = require(data, "params", path, dict, default={})
    for pname, value in params.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _err(path, f"params.{pname}", f"must be a number, got {value!r}")
    return CampaignSpec(name=name, path=str(path), scenarios=tuple(scenarios),
                        observers=observers, seeds=seeds, factors=factors, design=design,
                        samples=samples,
                        sampling_seed=require(data, "sampling_seed", path, int, default=0),
                        keep_logs=keep, speed=str(speed), metrics=tuple(metrics),
                        params=dict(params), sequential=_sequential(data, path, seeds, metrics),
                        reuse=_reuse(data, path))


def _reuse(data: dict, path) -> tuple[str, ...]:
    """The SPEC's ``reuse`` key: campaign folders, each a bare name (a folder beside the
    campaign's own) or a path; that each is a campaign folder is checked when the campaign runs
    (``reuse.sources``), where the campaign's folder is known."""
    if "reuse" not in data:
        return ()
    raw = data["reuse"]
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list) or not raw:
        raise _err(path, "reuse", f"must be a list of campaign folders (a name beside this "
                   f"campaign's folder, or a path), got {raw!r}")
    for i, item in enumerate(raw):
        if not isinstance(item, str) or not item.strip():
            raise _err(path, f"reuse[{i}]", f"must be a campaign folder's name or path, got "
                       f"{item!r}")
    if len(set(raw)) != len(raw):
        raise _err(path, "reuse", "lists a folder twice")
    return tuple(raw)


def _sequential(data: dict, path, seeds: tuple, metrics: list) -> SequentialRule | None:
    """The SPEC's ``sequential`` key (:mod:`.sequential`; ``docs/campaigns.md``, "Seeds where the
    seed matters"), or None when it has none (every cell flies every seed)."""
    if "sequential" not in data:
        return None
    raw = require(data, "sequential", path, dict)
    known = ("metrics", "min_seeds", "rel_half_width")
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise _err(path, f"sequential.{unknown[0]}", f"unknown key (known: {', '.join(known)})")
    least = require(raw, "min_seeds", path, int, "sequential", default=6)
    if least < MIN_SEEDS_LOWEST:
        raise _err(path, "sequential.min_seeds", f"must be {MIN_SEEDS_LOWEST} or more (a t "
                   f"interval needs two flights; 6 lets a paired Wilcoxon test reach p < 0.05), "
                   f"got {least}")
    if least > len(seeds):
        raise _err(path, "sequential.min_seeds", f"must be at most the SPEC's seeds "
                   f"({len(seeds)}), got {least}")
    chosen = raw.get("metrics", list(metrics))
    if not isinstance(chosen, list) or not chosen or not all(isinstance(m, str) for m in chosen):
        raise _err(path, "sequential.metrics", "must be a list of metric column names, e.g. "
                   "rms_attitude_error_deg.roll")
    if len(set(chosen)) != len(chosen):
        raise _err(path, "sequential.metrics", "lists a metric twice")
    if "rel_half_width" not in raw:
        raise _err(path, "sequential.rel_half_width", "missing key (the largest half-width of "
                   "each metric's 95 % interval, a fraction of its mean: e.g. 0.02)")
    width = require(raw, "rel_half_width", path, float, "sequential")
    if not 0 < width < 1:
        raise _err(path, "sequential.rel_half_width", f"must be above 0 and below 1 (a fraction "
                   f"of the mean), got {width!r}")
    return SequentialRule(least, tuple(chosen), width)


def _controllers(data: dict, factors: tuple, path, observers=()) -> tuple:
    """The SPEC's ``controllers: [...]`` as the first factor ``controller`` (the results table's
    column), each name checked against the autopilot's implemented controllers on load, and
    against the observers (a controller that takes none, INDI, refuses any but ``none``)."""
    if "controllers" in data:
        if any(f.name == "controller" for f in factors):
            raise _err(path, "controllers", "give controllers or factors.controller, not both")
        names = _names(data["controllers"], CONTROLLERS, path, "controllers", "controller")
        factors = (Factor("controller", names), *factors)
    from autopilot.control.registry import IMPLEMENTED, check
    from autopilot.parameters import ParamError
    for factor in factors:
        if factor.name == "controller":
            key = "controllers" if "controllers" in data else "factors.controller"
            for name in factor.values:
                try:
                    check(name)
                except ParamError as exc:
                    raise _err(path, key, exc.reason) from None
                refusal = getattr(IMPLEMENTED[name], "observer_refusal", "")
                flown = [o for o in observers if o != "none"]
                if refusal and flown:
                    raise _err(path, key, f"controller {name} takes no observer ({flown[0]} is "
                               f"listed): {refusal}; fly it in a SPEC whose observers are [none]")
    force = [f for f in factors if f.name == "force_observer" and True in f.values]
    others = [n for f in factors if f.name == "controller" for n in f.values
              if n != "backstepping"]
    if force and others:
        raise _err(path, "factors.force_observer", "the force observer compensates the paper's "
                   f"position loop only; controller {others[0]} cannot fly it on")
    return factors


def _resolve_scenario(item: str, spec_path: Path, key: str) -> str:
    """A scenario name, or a path made absolute (relative to the SPEC, else to the cwd)."""
    if not item.endswith((".yaml", ".yml")):
        try:
            load_scenario(item)
        except ConfigError as exc:
            raise _err(spec_path, key, str(exc)) from None
        return item
    for base in (spec_path.parent, Path.cwd()):
        candidate = (base / item).resolve()
        if candidate.exists():
            try:
                load_scenario(candidate)
            except ConfigError as exc:
                raise _err(spec_path, key, str(exc)) from None
            return str(candidate)
    raise _err(spec_path, key, f"no scenario file {item!r} (relative to the SPEC's folder or "
               "the working directory)")


def _scenario_file(scenario: str) -> tuple[str, dict]:
    """``(name, contents)`` of a scenario given as a name or a path."""
    loaded = load_scenario(scenario)
    return loaded.name, load_yaml(loaded.path)


def _apply(data: dict, factors: dict) -> tuple[dict, dict]:
    """The scenario contents with the simulator factors set, and the autopilot parameters."""
    data = copy.deepcopy(data)
    params = {}
    # An item's start_s after the factor that adds the item (stable: the others keep their order).
    for name, value in sorted(factors.items(), key=lambda kv: kv[0].endswith(".start_s")):
        if name.startswith("param."):
            params[name[6:]] = value
        elif name == "controller":
            params[CTRL_TYPE] = CONTROLLERS.index(value)
        elif name == "force_observer":
            params["FOBS_ENABLE"] = int(value)
        elif name.startswith("model_error."):
            data.setdefault("model_error", {})[name.split(".", 1)[1]] = value
        elif name.startswith("noise."):
            noise = data.setdefault("noise", {"enabled": True})
            noise[name.split(".", 1)[1]] = value
            noise["enabled"] = True
        elif name in WIND_MEAN_FACTORS:
            wind = data.setdefault("wind", {})
            mean = list(wind.get("mean_enu_m_s", [0.0, 0.0, 0.0]))
            mean[WIND_MEAN_FACTORS.index(name)] = value
            wind["mean_enu_m_s"] = mean
        elif name == "wind.turbulence.w20_m_s":
            data.setdefault("wind", {}).setdefault("turbulence", {})["w20_m_s"] = value
        elif name in ITEM_FACTORS:
            _set_item(data, *ITEM_FACTORS[name], value)
        elif name == "sensors.position_source":
            sensors = data.setdefault("sensors", {})
            if isinstance(sensors, dict):   # else the scenario's own mistake: its check names it
                sensors["position_source"] = value
        elif name in SENSOR_FACTORS:
            _, part, key = name.split(".")
            sensors = data.setdefault("sensors", {})
            if isinstance(sensors, dict) and isinstance(sensors.setdefault(part, {}), dict):
                sensors[part][key] = value      # else the scenario's own mistake: its check names it
        else:
            data[name] = value
    return data, params


def _set_item(data: dict, section: str, kind: str, key, defaults: dict, value) -> None:
    """Set ``key`` of the first ``kind`` item of ``data[section]`` (see :data:`ITEM_FACTORS`)."""
    items = data.setdefault(section, [])
    if not isinstance(items, list):
        return          # the scenario's own mistake: its check names it
    item = next((i for i in items if isinstance(i, dict) and i.get("kind") == kind), None)
    if item is None and defaults is None:
        return          # a start_s with no item to time: a mass of 0 removed it (else refused)
    if item is None:
        item = {"kind": kind, **copy.deepcopy(defaults)}
        items.append(item)
    if key == "mass_kg" and value == 0:
        items.remove(item)
    elif isinstance(key, int):
        offset = list(item.get("offset_m", [0.0, 0.0]))
        offset[key] = value
        item["offset_m"] = offset
    else:
        item[key] = value


def _check_item_factors(factors: tuple, scenarios: list, path) -> None:
    """Fault and payload factors must give each scenario valid ``faults`` and ``payload`` (a
    loss of at most 1, a battery with all its keys...): each value of each (a range's two ends)
    checked with the others' first values, before anything flies."""
    items = [f for f in factors if f.name in ITEM_FACTORS]
    first = {f.name: f.values[0] if f.values is not None else f.low for f in items}
    for scenario in scenarios if items else ():
        name, contents = _scenario_file(scenario)
        for factor in (f for f in items if f.name.endswith(".start_s")):
            _check_start_factor(factor, items, name, contents, path)
        for factor in items:
            for value in factor.values if factor.values is not None else (factor.low,
                                                                             factor.high):
                data, _ = _apply(contents, {**first, factor.name: value})
                try:
                    check_faults(data.get("faults", []), name)
                    check_payload(data.get("payload", []), name)
                except ConfigError as exc:
                    raise _err(path, f"factors.{factor.name}", f"scenario {name} with "
                               f"{value!r}: {exc}") from None


def _check_start_factor(factor: Factor, items: list, name: str, contents: dict, path) -> None:
    """A ``LIST.KIND.start_s`` factor times an item that is there (the scenario's, or one another
    factor of its kind adds) and that starts within the flight: else it would change nothing."""
    section, kind, _ = factor.name.split(".")
    listed = contents.get(section)
    has = isinstance(listed, list) and any(isinstance(i, dict) and i.get("kind") == kind
                                           for i in listed)
    adders = [f.name for f in items if f.name.startswith(f"{section}.{kind}.")
              and f.name != factor.name]
    if not has and not adders:
        others = [n for n in ITEM_FACTORS if n.startswith(f"{section}.{kind}.")
                  and n != factor.name]
        raise _err(path, f"factors.{factor.name}", f"times the scenario's first {kind}, but "
                   f"scenario {name} has no {section} item of kind {kind}: give it one, or add "
                   f"the factor {' or '.join(others)}")
    duration = contents.get("duration_s")
    latest = max(factor.values) if factor.values is not None else factor.high
    if isinstance(duration, (int, float)) and latest >= duration:
        raise _err(path, f"factors.{factor.name}", f"{latest!r} s is not before scenario {name}'s "
                   f"duration_s ({duration:g} s): the {kind} would never act")


def _check_wind_factors(factors: tuple, scenarios: list, path) -> None:
    """Wind factors need scenarios the wind can act on (``aerodynamics`` with a drag term) and
    whose wind they complete (turbulence from ``altitude_m``): each scenario with the factors'
    first values is checked as the simulator will check it, before anything flies."""
    wind = [f for f in factors if f.name.startswith("wind.")]
    if not wind:
        return
    point = {f.name: f.values[0] if f.values is not None else f.low for f in wind}
    for scenario in scenarios:
        name, contents = _scenario_file(scenario)
        data, _ = _apply(contents, point)
        try:
            aerodynamics = (check_aerodynamics(data["aerodynamics"], name)
                            if "aerodynamics" in data else None)
            check_wind(data["wind"], name, aerodynamics)
        except ConfigError as exc:
            raise _err(path, f"factors.{wind[0].name}", f"scenario {name} with this factor: "
                       f"{exc}") from None


def _check_estimator_factor(factors: tuple, scenarios: list, path) -> None:
    """An ``estimator`` factor's values must fly on each scenario's rung (the ``sensing``
    factor's rungs when there is one): checked before anything flies."""
    by_name = {f.name: f.values for f in factors}
    if "estimator" not in by_name:
        return
    for scenario in scenarios:
        name, contents = _scenario_file(scenario)
        for sensing in by_name.get("sensing") or [contents.get("sensing", "paper")]:
            for estimator in by_name["estimator"]:
                try:
                    check_estimator(estimator, sensing, name)
                except ConfigError as exc:
                    raise _err(path, "factors.estimator", str(exc)) from None


def _check_sensor_factors(factors: tuple, scenarios: list, path) -> None:
    """A ``sensors.*`` factor changes the imu rung's sensors: every scenario must fly that rung
    (its ``sensing``, or the ``sensing`` factor's values), else the factor would change
    nothing and the SPEC is refused before anything flies."""
    sensor = next((f for f in factors if f.name in SENSOR_FACTORS), None)
    if sensor is None:
        return
    by_name = {f.name: f.values for f in factors}
    for scenario in scenarios:
        name, contents = _scenario_file(scenario)
        rungs = by_name.get("sensing") or [contents.get("sensing", "paper")]
        if "paper" in rungs:
            raise _err(path, f"factors.{sensor.name}", f"scenario {name} flies the paper rung, "
                       f"where the imu rung's sensors do not exist: add the factor sensing: [imu] "
                       f"or give the scenario sensing: imu")


def _points(spec: CampaignSpec) -> list[dict]:
    """The factor combinations: the full grid, or the Latin hypercube's samples."""
    if not spec.factors:
        return [{}]
    if spec.design == "grid":
        return [dict(zip((f.name for f in spec.factors), combo))
                for combo in itertools.product(*(f.values for f in spec.factors))]
    from scipy.stats import qmc
    sampler = qmc.LatinHypercube(d=len(spec.factors), seed=spec.sampling_seed)
    return [{f.name: f.value_at(float(u)) for f, u in zip(spec.factors, row)}
            for row in sampler.random(spec.samples)]


def _task_id(scenario_yaml: dict, observer: str, seed: int, params: dict, speed: str,
             version: str) -> str:
    text = json.dumps({"scenario": scenario_yaml, "observer": observer, "seed": seed,
                       "params": params, "speed": speed, "version": version},
                      sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _identity(*args) -> str:
    """:func:`.identity.flight_id`, or ``""`` (no identity: never reused, nor reusable) for a
    scenario the loader refuses once the factors are set; its flight fails with that error."""
    try:
        return flight_id(*args)
    except ConfigError:
        return ""


def expand(spec: CampaignSpec) -> list[Task]:
    """Every task of the campaign, in a stable order: scenario, factor point, observer, seed."""
    version = project_version()
    configs, resolved = sitl_configs(), {}
    tasks = []
    for scenario in spec.scenarios:
        name, contents = _scenario_file(scenario)
        for point in _points(spec):
            scenario_yaml, factor_params = _apply(contents, point)
            params = {**spec.params, **factor_params}
            for observer in spec.observers:
                for seed in spec.seeds:
                    tasks.append(Task(_task_id(scenario_yaml, observer, seed, params, spec.speed,
                                               version), name, scenario_yaml, observer, seed,
                                      dict(point), params, spec.speed, spec.keep_logs,
                                      _identity(scenario_yaml, observer, seed, params, version,
                                                configs, resolved)))
    # A sampled design can draw the same point twice (a whole-number factor): fly it once.
    unique = {}
    for t in tasks:
        unique.setdefault(t.task_id, t)
    return list(unique.values())
