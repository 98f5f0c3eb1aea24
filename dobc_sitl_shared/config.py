"""Loading and checking the YAML files in ``configs/``.

A leaf module shared by the three packages (simulator, autopilot, gcs_tools): it imports nothing
else of the project. Every error names the file and the key, so a user sees what to fix instead of a
traceback from deep inside the code that first used the value.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from .estimators import ESTIMATORS
from .range_noise import tof_std_m

__all__ = [
    "ConfigError",
    "VehicleParams",
    "Scenario",
    "configs_dir",
    "load_yaml",
    "require",
    "load_vehicle",
    "load_controller",
    "load_scenario",
    "check_estimator",
    "scenario_names",
    "AERO_KEYS",
    "AERO_TERMS",
    "check_aerodynamics",
    "check_wind",
    "FAULT_KINDS",
    "PAYLOAD_KINDS",
    "check_faults",
    "check_payload",
    "MODEL_ERROR_KEYS",
    "apply_model_error",
    "check_model_error",
    "SENSING_RUNGS",
    "G0_M_S2",
    "InertialSensorParams",
    "BarometerParams",
    "MagnetometerParams",
    "MocapParams",
    "FlowParams",
    "TofParams",
    "POSITION_SOURCES",
    "SensorParams",
    "check_sensor_overrides",
    "load_sensors",
]


class ConfigError(ValueError):
    """A configuration file is missing, malformed, or has a missing or mistyped key.

    Parameters
    ----------
    path : str or Path
        The file at fault.
    key : str or None
        The dotted key at fault (``None`` when the whole file is).
    message : str
        What is wrong and, where it helps, what to do.
    """

    def __init__(self, path: str | Path, key: str | None, message: str):
        self.path = str(path)
        self.key = key
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(f"{where}: {message}")


def configs_dir() -> Path:
    """The ``configs/`` folder: ``$DOBC_CONFIGS`` if set, else the one beside the packages."""
    env = os.environ.get("DOBC_CONFIGS")
    path = Path(env) if env else Path(__file__).resolve().parent.parent / "configs"
    if not path.is_dir():
        raise ConfigError(path, None, "configs folder not found; set DOBC_CONFIGS or install the "
                          "project with 'pip install -e .' from its checkout")
    return path


def load_yaml(path: str | Path) -> dict:
    """Read a YAML file whose top level is a mapping."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(path, None, f"cannot read: {exc.strerror or exc}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(path, None, f"not valid YAML{line}") from None
    if not isinstance(data, dict):
        raise ConfigError(path, None, "top level must be a mapping of keys to values")
    return data


def require(mapping: Any, key: str, path: str | Path, kind: type = float, prefix: str = "",
            default: Any = ...) -> Any:
    """Return ``mapping[key]`` converted to ``kind``, or raise a :class:`ConfigError`.

    ``prefix`` is the dotted path of ``mapping`` inside the file, used in the message. A
    ``default`` makes the key optional.
    """
    dotted = f"{prefix}.{key}" if prefix else key
    if not isinstance(mapping, dict):
        raise ConfigError(path, prefix or None, "must be a mapping")
    if key not in mapping:
        if default is not ...:
            return default
        raise ConfigError(path, dotted, "missing key")
    value = mapping[key]
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(path, dotted, f"must be a number, got {value!r}"
                              + _numeric_text_hint(value))
        value = float(value)
        if not math.isfinite(value):
            raise ConfigError(path, dotted, f"must be finite, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(path, dotted, f"must be an integer, got {value!r}")
        return value
    if not isinstance(value, kind):
        raise ConfigError(path, dotted, f"must be a {kind.__name__}, got {value!r}")
    return value


def _numeric_text_hint(value: Any) -> str:
    """For text that reads as a number: how to write it as one. PyYAML follows YAML 1.1, which
    takes ``1e9`` and ``8e-05`` (no decimal point) for text, not a float."""
    if not isinstance(value, str):
        return ""
    try:
        number = float(value)
    except ValueError:
        return ""
    if not math.isfinite(number):
        return ""
    mantissa, e, exponent = value.strip().lower().partition("e")
    if not e:
        return f" (text, not a number: write {mantissa} unquoted)"
    if "." not in mantissa:
        mantissa += ".0"
    if exponent[:1] not in ("+", "-"):
        exponent = "+" + exponent
    return (f" (text, not a number: write {mantissa}e{exponent}, unquoted; YAML's floats need a "
            "decimal point and a signed exponent)")


def _reject_unknown(mapping: dict, known: set[str], path: str | Path, prefix: str = "") -> None:
    unknown = sorted(set(mapping) - known)
    if unknown:
        dotted = f"{prefix}.{unknown[0]}" if prefix else unknown[0]
        raise ConfigError(path, dotted, f"unknown key (known: {', '.join(sorted(known))})")


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters of the quadrotor (Table A1), SI units."""

    m: float
    l: float  # noqa: E741 - the paper's symbol for the arm length
    k_f: float
    kappa: float
    ix: float
    iy: float
    iz: float
    g: float
    j: float
    t_rot: float
    omega_min: float
    omega_max: float
    u1_min: float
    u1_max: float
    tau_min: float
    tau_max: float
    # Aerodynamics (simulator only; simulator/aerodynamics.py, docs/disturbances.md): optional in
    # a vehicle file, 0 when left out, which with a scenario's terms off is the paper's plant.
    k_d: float = 0.0      # rotor drag in the rotor plane, N / (rad/s * m/s)
    k_z: float = 0.0      # rotor drag along the rotor axis (induced inflow), N / (rad/s * m/s)
    k_flap: float = 0.0   # rotor flapping moment, N m / (rad/s * m/s)
    c_dx: float = 0.0     # parasitic body drag along body x, y, z, N / (m/s)^2
    c_dy: float = 0.0
    c_dz: float = 0.0
    r_rotor: float = 0.0  # rotor radius, m (ground effect)
    h_rotor: float = 0.0  # height of the rotor plane above the ground when resting on it, m


AERO_KEYS = ("k_d", "k_z", "k_flap", "c_dx", "c_dy", "c_dz", "r_rotor", "h_rotor")
"""The :class:`VehicleParams` of the plant's aerodynamics: optional in a vehicle file (0 if left
out), each 0 or more. The autopilot never reads them."""


def load_vehicle(path: str | Path | None = None) -> VehicleParams:
    """Load vehicle parameters; the default is ``configs/vehicle/crazyflie2.yaml``."""
    path = Path(path) if path else configs_dir() / "vehicle" / "crazyflie2.yaml"
    data = load_yaml(path)
    names = {f.name for f in fields(VehicleParams)}
    _reject_unknown(data, names | {"sensors"}, path)    # sensors: load_sensors()
    values = {name: require(data, name, path, default=0.0 if name in AERO_KEYS else ...)
              for name in names}
    params = VehicleParams(**values)
    for name in AERO_KEYS:
        if getattr(params, name) < 0.0:
            raise ConfigError(path, name, f"must be 0 or more, got {getattr(params, name)!r}")
    for name in ("m", "l", "k_f", "kappa", "ix", "iy", "iz", "g", "t_rot", "omega_max"):
        if getattr(params, name) <= 0.0:
            raise ConfigError(path, name, "must be positive")
    for low, high in (("omega_min", "omega_max"), ("u1_min", "u1_max"), ("tau_min", "tau_max")):
        if getattr(params, low) >= getattr(params, high):
            raise ConfigError(path, low, f"must be below {high}")
    return params


def load_controller(path: str | Path | None = None) -> dict:
    """Load controller gains: one file, or every ``*.yaml`` of ``configs/controllers``.

    A folder gives ``{file stem: contents}``; a single file gives its contents. The flight
    controller checks the keys it needs (it knows them; this loader does not).
    """
    path = Path(path) if path else configs_dir() / "controllers"
    if path.is_dir():
        files = sorted(path.glob("*.yaml"))
        if not files:
            raise ConfigError(path, None, "no *.yaml controller files in this folder")
        return {f.stem: load_yaml(f) | {"__file__": str(f)} for f in files}
    return load_yaml(path) | {"__file__": str(path)}


SCENARIO_KINDS = ("attitude", "waypoint", "trajectory")

MODEL_ERROR_KEYS = ("m", "ix", "iy", "iz", "k_f", "kappa", "t_rot", "l")
"""The :class:`VehicleParams` a scenario's ``model_error`` (and ``simulator --model-error``) may
scale: mass, the three inertias, thrust coefficient K_F, drag coefficient kappa, rotor time
constant T_rot and arm length."""


def check_model_error(scales: Any, path: str | Path, key: str = "model_error") -> dict:
    """Validate a ``{name: scale}`` mapping of :data:`MODEL_ERROR_KEYS` to positive numbers."""
    if not isinstance(scales, dict):
        raise ConfigError(path, key, f"must be a mapping of {', '.join(MODEL_ERROR_KEYS)} to "
                          f"scale factors, got {scales!r}")
    _reject_unknown(scales, set(MODEL_ERROR_KEYS), path, key)
    out = {}
    for name in MODEL_ERROR_KEYS:
        if name in scales:
            value = require(scales, name, path, float, key)
            if value <= 0.0:
                raise ConfigError(path, f"{key}.{name}", f"must be a positive scale factor "
                                  f"(1 = no error), got {value!r}")
            out[name] = value
    return out


def apply_model_error(vehicle: VehicleParams, scales: dict) -> VehicleParams:
    """``vehicle`` with each parameter named in ``scales`` multiplied by its factor.

    An empty mapping returns ``vehicle`` itself (no arithmetic at all, so a flight without model
    error is the same to the bit).

    Examples
    --------
    >>> v = load_vehicle()
    >>> round(apply_model_error(v, {"m": 1.2}).m / v.m, 12), apply_model_error(v, {}) is v
    (1.2, True)
    """
    if not scales:
        return vehicle
    return replace(vehicle, **{name: getattr(vehicle, name) * float(scale)
                               for name, scale in scales.items()})


# -- aerodynamics and wind (a scenario's ``aerodynamics`` and ``wind``; docs/disturbances.md) ---

AERO_TERMS = ("rotor_drag", "rotor_flapping", "body_drag", "ground_effect")
"""The plant's aerodynamic terms a scenario's ``aerodynamics`` turns on (each off unless given
``true``); their coefficients come from the vehicle file (:data:`AERO_KEYS`)."""

DRAG_TERMS = ("rotor_drag", "rotor_flapping", "body_drag")
"""The terms through which the wind acts (ground effect does not see it)."""

MIN_AIRSPEED_M_S = 0.1
"""Below this mean wind speed a scenario with turbulence or gusts must give ``airspeed_m_s``."""


def check_aerodynamics(section: Any, path: str | Path, key: str = "aerodynamics") -> dict:
    """Validate a scenario's ``aerodynamics``: ``{term: true/false}`` over :data:`AERO_TERMS`.

    Returns every term with its value (False where not given).

    Examples
    --------
    >>> check_aerodynamics({"rotor_drag": True}, "s.yaml")["ground_effect"]
    False
    """
    if not isinstance(section, dict):
        raise ConfigError(path, key, f"must be a mapping of {', '.join(AERO_TERMS)} to true or "
                          f"false, got {section!r}")
    _reject_unknown(section, set(AERO_TERMS), path, key)
    return {term: require(section, term, path, bool, key, False) for term in AERO_TERMS}


def _number(mapping: dict, name: str, path, prefix: str, minimum: float | None = None,
            strict: bool = False, default: Any = ...) -> Any:
    """``mapping[name]`` as a finite float, at least ``minimum`` (above it if ``strict``)."""
    value = require(mapping, name, path, float, prefix, default)
    if value is None or value is default or minimum is None:
        return value
    if value < minimum or (strict and value == minimum):
        bound = "above" if strict else "at least"
        raise ConfigError(path, f"{prefix}.{name}", f"must be {bound} {minimum:g}, got {value!r}")
    return value


def _vector3(mapping: dict, name: str, path, prefix: str, minimum: float | None = None,
             strict: bool = False, default: Any = ...) -> Any:
    """``mapping[name]``: three finite numbers (a list), each bounded as :func:`_number` says."""
    dotted = f"{prefix}.{name}"
    if name not in mapping and default is not ...:
        return default
    value = require(mapping, name, path, object, prefix)
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ConfigError(path, dotted, f"must be three numbers [x, y, z], got {value!r}")
    return tuple(_number({f"{name}[{i}]": v}, f"{name}[{i}]", path, prefix, minimum, strict)
                 for i, v in enumerate(value))


def _section(mapping: Any, known: set, path, key: str, what: str) -> dict:
    if not isinstance(mapping, dict):
        raise ConfigError(path, key, f"must be a mapping ({what}), got {mapping!r}")
    _reject_unknown(mapping, known, path, key)
    return mapping


def check_wind(section: Any, path: str | Path, aerodynamics: dict | None,
               key: str = "wind") -> dict:
    """Validate a scenario's ``wind`` (``docs/disturbances.md``), given its checked
    ``aerodynamics`` (the wind acts only through drag, so it needs a drag term on).

    Returns the keys given, checked: vectors as tuples, lists of mappings as tuples, a gust's
    direction as a unit vector. Checking the result again returns it unchanged.

    Examples
    --------
    >>> check_wind({"mean_enu_m_s": [3, 0, 0]}, "s.yaml", {"rotor_drag": True})
    {'mean_enu_m_s': (3.0, 0.0, 0.0)}
    >>> try:
    ...     check_wind({}, "s.yaml", None)
    ... except ConfigError as exc:
    ...     print(exc.key)
    wind
    """
    if aerodynamics is None or not any(aerodynamics.get(term) for term in DRAG_TERMS):
        raise ConfigError(path, key, "acts on the vehicle only through drag: the scenario needs "
                          "an aerodynamics section with rotor_drag, rotor_flapping or body_drag "
                          "on (e.g. aerodynamics: {rotor_drag: true})")
    _section(section, {"mean_enu_m_s", "ramp", "steps", "airspeed_m_s", "turbulence", "gusts"},
             path, key, "mean_enu_m_s, ramp or steps, airspeed_m_s, turbulence, gusts")
    out: dict = {}
    if "mean_enu_m_s" in section:
        out["mean_enu_m_s"] = _vector3(section, "mean_enu_m_s", path, key)
    if "ramp" in section and "steps" in section:
        raise ConfigError(path, f"{key}.steps", "give ramp or steps, not both")
    if "ramp" in section:
        prefix = f"{key}.ramp"
        ramp = _section(section["ramp"], {"to_enu_m_s", "start_s", "end_s"}, path, prefix,
                        "to_enu_m_s, start_s, end_s")
        start = _number(ramp, "start_s", path, prefix, 0.0)
        end = _number(ramp, "end_s", path, prefix)
        if end <= start:
            raise ConfigError(path, f"{prefix}.end_s", f"must be after start_s ({start:g} s), "
                              f"got {end!r}")
        out["ramp"] = {"to_enu_m_s": _vector3(ramp, "to_enu_m_s", path, prefix),
                       "start_s": start, "end_s": end}
    if "steps" in section:
        items = section["steps"]
        if not isinstance(items, (list, tuple)) or not items:
            raise ConfigError(path, f"{key}.steps", "must be a list of {start_s: T, enu_m_s: "
                              f"[E, N, U]}} (the mean wind from T on), got {items!r}")
        steps, last = [], -math.inf
        for i, item in enumerate(items):
            prefix = f"{key}.steps[{i}]"
            _section(item, {"start_s", "enu_m_s"}, path, prefix, "start_s, enu_m_s")
            start = _number(item, "start_s", path, prefix, 0.0)
            if start <= last:
                raise ConfigError(path, f"{prefix}.start_s", f"must be after the step before "
                                  f"({last:g} s), got {start!r}")
            steps.append({"start_s": start, "enu_m_s": _vector3(item, "enu_m_s", path, prefix)})
            last = start
        out["steps"] = tuple(steps)
    if "airspeed_m_s" in section:
        out["airspeed_m_s"] = _number(section, "airspeed_m_s", path, key, 0.0, strict=True)
    if "turbulence" in section:
        out["turbulence"] = _turbulence(section["turbulence"], path, f"{key}.turbulence")
    if "gusts" in section:
        out["gusts"] = _gusts(section["gusts"], path, f"{key}.gusts")
    speed = math.hypot(*out.get("mean_enu_m_s", (0.0, 0.0, 0.0)))
    needs_speed = "turbulence" in out or bool(out.get("gusts"))
    if needs_speed and "airspeed_m_s" not in out and speed < MIN_AIRSPEED_M_S:
        raise ConfigError(path, f"{key}.airspeed_m_s", "missing: turbulence and gusts pass the "
                          "vehicle at the speed of the air past it (a frozen field), which is the "
                          f"mean wind's speed when that is {MIN_AIRSPEED_M_S:g} m/s or more; here "
                          f"it is {speed:g} m/s, so give airspeed_m_s")
    return out


def _turbulence(section: Any, path, prefix: str) -> dict:
    """A ``wind.turbulence``: length scales from ``altitude_m`` or ``length_m``, intensities from
    ``w20_m_s`` (with ``altitude_m``) or ``sigma_m_s``."""
    _section(section, {"altitude_m", "w20_m_s", "sigma_m_s", "length_m"}, path, prefix,
             "altitude_m with w20_m_s (MIL-HDBK-1797's low-altitude Dryden model), or sigma_m_s "
             "and length_m set directly")
    out: dict = {}
    if "w20_m_s" in section and "sigma_m_s" in section:
        raise ConfigError(path, f"{prefix}.w20_m_s", "sets the intensities, as sigma_m_s does: "
                          "give one of them")
    if "length_m" in section:
        out["length_m"] = _vector3(section, "length_m", path, prefix, 0.0, strict=True)
    if "sigma_m_s" in section:
        out["sigma_m_s"] = _vector3(section, "sigma_m_s", path, prefix, 0.0)
    if "w20_m_s" in section:
        out["w20_m_s"] = _number(section, "w20_m_s", path, prefix, 0.0)
    elif "sigma_m_s" not in section:
        raise ConfigError(path, f"{prefix}.w20_m_s", "missing: the intensities come from w20_m_s "
                          "(the wind speed at 20 ft, m/s) or sigma_m_s")
    if "altitude_m" in section:
        if "length_m" in section and "sigma_m_s" in section:
            raise ConfigError(path, f"{prefix}.altitude_m", "is not used when length_m and "
                              "sigma_m_s are both given: leave it out")
        out["altitude_m"] = _number(section, "altitude_m", path, prefix, 0.0, strict=True)
    elif "length_m" not in section or "w20_m_s" in section:
        raise ConfigError(path, f"{prefix}.altitude_m", "missing: the length scales come from "
                          "altitude_m (or length_m), and the intensities from w20_m_s need it too")
    return out


def _gusts(items: Any, path, prefix: str) -> tuple:
    """A ``wind.gusts``: MIL-F-8785C's 1-cosine gusts, each amplitude, length, start, direction."""
    if not isinstance(items, (list, tuple)):
        raise ConfigError(path, prefix, "must be a list of {amplitude_m_s, length_m, start_s, "
                          f"direction_enu}}, got {items!r}")
    gusts = []
    for i, item in enumerate(items):
        where = f"{prefix}[{i}]"
        _section(item, {"amplitude_m_s", "length_m", "start_s", "direction_enu"}, path, where,
                 "amplitude_m_s, length_m, start_s, direction_enu")
        direction = _vector3(item, "direction_enu", path, where)
        norm = math.hypot(*direction)
        if norm == 0.0:
            raise ConfigError(path, f"{where}.direction_enu", "must not be zero")
        gusts.append({"amplitude_m_s": _number(item, "amplitude_m_s", path, where),
                      "length_m": _number(item, "length_m", path, where, 0.0, strict=True),
                      "start_s": _number(item, "start_s", path, where, 0.0),
                      "direction_enu": tuple(d / norm for d in direction)})
    return tuple(gusts)


# -- faults and payloads (a scenario's ``faults`` and ``payload``; docs/disturbances.md) ----------

FAULT_KINDS = {
    "rotor_loss": "one rotor's thrust scaled by 1 - loss (loss of effectiveness)",
    "slow_rotor": "one rotor's time constant of eq. (7) replaced by time_constant_s",
    "battery_sag": "the rotors' top speed falling with the energy drawn",
}
"""The ``kind`` of a scenario's ``faults`` items (``simulator/faults.py``), with what each does."""

PAYLOAD_KINDS = {
    "pick_up": "mass_kg added at start_s (released at end_s, if given)",
    "drop": "mass_kg carried from arming, released at start_s",
    "com_offset": "the centre of mass offset_m [x, y] (body FLU) from the rotors' centre",
}
"""The ``kind`` of a scenario's ``payload`` items (``simulator/payload.py``)."""


def _kinds_list(items: Any, path, key: str, kinds: dict) -> list:
    """A ``faults`` or ``payload`` list: mappings each with a ``kind`` of ``kinds``."""
    if not isinstance(items, (list, tuple)):
        raise ConfigError(path, key, f"must be a list of mappings with a kind ({', '.join(kinds)})"
                          f", got {items!r}")
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise ConfigError(path, f"{key}[{i}]", f"must be a mapping with a kind, got {item!r}")
        kind = item.get("kind")
        if kind not in kinds:
            raise ConfigError(path, f"{key}[{i}].kind", "must be one of "
                              + "; ".join(f"{k} ({what})" for k, what in kinds.items())
                              + f", got {kind!r}")
    return list(items)


def _rotor(item: dict, path, where: str) -> int:
    rotor = require(item, "rotor", path, int, where)
    if not 1 <= rotor <= 4:
        raise ConfigError(path, f"{where}.rotor", "must be 1, 2, 3 or 4 (1 front-right, 2 "
                          f"rear-right, 3 rear-left, 4 front-left), got {rotor!r}")
    return rotor


def check_faults(items: Any, path: str | Path, key: str = "faults") -> tuple:
    """Validate a scenario's ``faults`` (``docs/disturbances.md``, "Faults and payloads").

    Items: ``{kind: rotor_loss, rotor: 1..4, loss: 0..1, start_s}``, ``{kind: slow_rotor,
    rotor, time_constant_s: > 0, start_s}``, ``{kind: battery_sag, capacity_j: > 0,
    empty_speed_ratio: (0, 1], efficiency: (0, 1] (default 1), drawn_j: [0, capacity_j)
    (default 0), start_s}``; ``start_s`` (scenario time, s, default 0) is when the fault begins.
    One fault of a kind per rotor, one battery. Returns the items checked, as a tuple of dicts
    with every key.

    Examples
    --------
    >>> check_faults([{"kind": "rotor_loss", "rotor": 2, "loss": 0.3}], "s.yaml")
    ({'kind': 'rotor_loss', 'rotor': 2, 'loss': 0.3, 'start_s': 0.0},)
    """
    out, seen = [], {}
    for i, item in enumerate(_kinds_list(items, path, key, FAULT_KINDS)):
        where = f"{key}[{i}]"
        kind = item["kind"]
        if kind == "rotor_loss":
            _section(item, {"kind", "rotor", "loss", "start_s"}, path, where, "rotor, loss, start_s")
            fault = {"kind": kind, "rotor": _rotor(item, path, where),
                     "loss": _number(item, "loss", path, where, 0.0)}
            if fault["loss"] > 1.0:
                raise ConfigError(path, f"{where}.loss", "must be at most 1 (the fraction of the "
                                  f"rotor's thrust lost: 0.3 keeps 70 %), got {fault['loss']!r}")
        elif kind == "slow_rotor":
            _section(item, {"kind", "rotor", "time_constant_s", "start_s"}, path, where,
                     "rotor, time_constant_s, start_s")
            fault = {"kind": kind, "rotor": _rotor(item, path, where),
                     "time_constant_s": _number(item, "time_constant_s", path, where, 0.0,
                                                strict=True)}
        else:
            _section(item, {"kind", "capacity_j", "empty_speed_ratio", "efficiency", "drawn_j",
                            "start_s"}, path, where,
                     "capacity_j, empty_speed_ratio, efficiency, drawn_j, start_s")
            fault = {"kind": kind,
                     "capacity_j": _number(item, "capacity_j", path, where, 0.0, strict=True),
                     "empty_speed_ratio": _number(item, "empty_speed_ratio", path, where, 0.0,
                                                  strict=True),
                     "efficiency": _number(item, "efficiency", path, where, 0.0, strict=True,
                                           default=1.0),
                     "drawn_j": _number(item, "drawn_j", path, where, 0.0, default=0.0)}
            for name in ("empty_speed_ratio", "efficiency"):
                if fault[name] > 1.0:
                    raise ConfigError(path, f"{where}.{name}", f"must be at most 1, got "
                                      f"{fault[name]!r}")
            if fault["drawn_j"] >= fault["capacity_j"]:
                raise ConfigError(path, f"{where}.drawn_j", f"must be below capacity_j "
                                  f"({fault['capacity_j']:g} J), got {fault['drawn_j']!r}")
        fault["start_s"] = _number(item, "start_s", path, where, 0.0, default=0.0)
        slot = (kind, fault.get("rotor"))
        if slot in seen:
            raise ConfigError(path, where, f"a second {kind}"
                              + (f" of rotor {slot[1]}" if slot[1] else "")
                              + f" (the first is {key}[{seen[slot]}]): give one")
        seen[slot] = i
        out.append(fault)
    return tuple(out)


def check_payload(items: Any, path: str | Path, key: str = "payload") -> tuple:
    """Validate a scenario's ``payload`` (``docs/disturbances.md``, "Faults and payloads").

    Items: ``{kind: pick_up, mass_kg: > 0, start_s, end_s: > start_s (optional)}``, ``{kind:
    drop, mass_kg: > 0, start_s}`` (carried from arming), ``{kind: com_offset, offset_m: [x, y],
    start_s}`` (m, body FLU; the simulator also checks it lies inside the rotors' square).
    Returns the items checked, as a tuple of dicts with every key (``end_s`` None when not given).

    Examples
    --------
    >>> check_payload([{"kind": "com_offset", "offset_m": [0.004, 0]}], "s.yaml")
    ({'kind': 'com_offset', 'offset_m': (0.004, 0.0), 'start_s': 0.0},)
    """
    out = []
    for i, item in enumerate(_kinds_list(items, path, key, PAYLOAD_KINDS)):
        where = f"{key}[{i}]"
        kind = item["kind"]
        if kind == "com_offset":
            _section(item, {"kind", "offset_m", "start_s"}, path, where, "offset_m, start_s")
            offset = require(item, "offset_m", path, object, where)
            if not isinstance(offset, (list, tuple)) or len(offset) != 2:
                raise ConfigError(path, f"{where}.offset_m", "must be two numbers [x, y], m in "
                                  f"the body frame FLU (x forward, y left), got {offset!r}")
            payload = {"kind": kind, "offset_m": tuple(
                _number({f"offset_m[{j}]": v}, f"offset_m[{j}]", path, where)
                for j, v in enumerate(offset))}
        else:
            keys = {"kind", "mass_kg", "start_s"} | ({"end_s"} if kind == "pick_up" else set())
            _section(item, keys, path, where, ", ".join(sorted(keys - {"kind"})))
            payload = {"kind": kind,
                       "mass_kg": _number(item, "mass_kg", path, where, 0.0, strict=True)}
        payload["start_s"] = _number(item, "start_s", path, where, 0.0, default=0.0)
        if kind == "pick_up":
            end = _number(item, "end_s", path, where, default=None)
            if end is not None and end <= payload["start_s"]:
                raise ConfigError(path, f"{where}.end_s", f"must be after start_s "
                                  f"({payload['start_s']:g} s), got {end!r}")
            payload["end_s"] = end
        out.append(payload)
    return tuple(out)


@dataclass(frozen=True)
class Scenario:
    """One of the paper's missions as data (see ``configs/scenarios``).

    Attributes
    ----------
    name, description : str
    kind : str
        ``attitude`` (references for roll/pitch/yaw at constant altitude), ``waypoint`` (a
        mission of way-points) or ``trajectory`` (an offboard setpoint stream).
    duration_s : float
        Flight time from the start of the mission.
    disturbance : dict
        Per-axis signal profiles (``roll``, ``pitch``, ``yaw`` torques in N m, ``z`` force in N).
    noise : dict
        ``enabled``, ``var_pos_m2``, ``var_vel_m2_s2``, ``hold_s`` (Table 1).
    reference : dict
        Kind-specific reference description.
    home : dict
        ``lat_deg``, ``lon_deg``, ``alt_m``: the geodetic origin of the local frame.
    path : str
        The file it came from.
    model_error : dict
        Scale factors of the simulated vehicle against the one the autopilot is tuned for, by
        :data:`MODEL_ERROR_KEYS` (``{m: 1.2}``: 20 % heavier); empty: none. Simulator only.
    loop_delay_steps : int
        Extra whole steps between the autopilot's answer and the plant applying it (0: none).
    disturbance_scale : float
        Every disturbance component multiplied by this (1: as written).
    noise_scale : float
        The position and velocity noise variances multiplied by this (1: as written).
    log_rate_hz : float or None
        Rate of the streams an analysis reads at full rate (identification,
        ``docs/frequency.md``): the simulator's TRUTH and the autopilot's DIST_EST,
        ATTITUDE_TARGET and ACTUATOR_OUTPUT_STATUS, Hz, a whole fraction of the 1 kHz step.
        None (the default): TRUTH at 50 Hz and the streams at the ground station's usual rates.
    aerodynamics : dict or None
        ``{term: bool}`` over :data:`AERO_TERMS` (:func:`check_aerodynamics`), the plant's
        aerodynamic terms; None (no ``aerodynamics`` key): the paper's plant. Simulator only.
    wind : dict or None
        The wind at the vehicle (:func:`check_wind`); None: no wind. Needs ``aerodynamics``.
    faults, payload : tuple of dict
        Rotor faults and battery sag (:func:`check_faults`), payloads and centre-of-mass
        offsets (:func:`check_payload`), each from its ``start_s``; empty: none. Simulator only.
    sensing : str
        One of :data:`SENSING_RUNGS`: ``paper`` (the default) or ``imu``. Simulator only.
    sensors : dict
        Overrides of the vehicle file's ``sensors`` for the imu rung, checked by
        :func:`check_sensor_overrides` (``{mocap: {latency_s: 0.02}}``); empty: none.
    estimator : str
        The autopilot's state estimator for the flight (``EST_TYPE``, set by ``gcs fly``
        before arming; ``dobc_sitl_shared/estimators.py``): ``paper`` on the paper rung (the
        default there), ``complementary`` or ``ekf`` (the default) on the imu rung.
    """

    name: str
    description: str
    kind: str
    duration_s: float
    disturbance: dict
    noise: dict
    reference: dict
    home: dict = field(default_factory=dict)
    path: str = ""
    model_error: dict = field(default_factory=dict)
    loop_delay_steps: int = 0
    disturbance_scale: float = 1.0
    noise_scale: float = 1.0
    log_rate_hz: float | None = None
    aerodynamics: dict | None = None
    wind: dict | None = None
    faults: tuple = ()
    payload: tuple = ()
    sensing: str = "paper"
    sensors: dict = field(default_factory=dict)
    estimator: str = "paper"


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in ``configs/scenarios``."""
    return sorted(p.stem for p in (configs_dir() / "scenarios").glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a scenario by name (``attitude``, ``waypoint``, ``trajectory``) or by path."""
    candidate = Path(name_or_path)
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        path = candidate
    else:
        path = configs_dir() / "scenarios" / f"{name_or_path}.yaml"
        if not path.exists():
            raise ConfigError(path, None, f"no scenario named {name_or_path!r}; "
                              f"choose one of {', '.join(scenario_names())} or give a YAML path")
    data = load_yaml(path)
    _reject_unknown(data, {"name", "description", "kind", "duration_s", "disturbance", "noise",
                           "reference", "home", "model_error", "loop_delay_steps",
                           "aerodynamics", "wind", "faults", "payload",
                           "disturbance_scale", "noise_scale", "log_rate_hz", "sensing", "sensors",
                           "estimator"},
                   path)
    kind = require(data, "kind", path, str)
    if kind not in SCENARIO_KINDS:
        raise ConfigError(path, "kind", f"must be one of {', '.join(SCENARIO_KINDS)}, got {kind!r}")
    duration = require(data, "duration_s", path)
    if duration <= 0:
        raise ConfigError(path, "duration_s", "must be positive")
    disturbance = require(data, "disturbance", path, dict, default={})
    _reject_unknown(disturbance, {"roll", "pitch", "yaw", "z"}, path, "disturbance")
    from .signals import Profile  # the simulator's own check of each component, at load
    for axis, profile in disturbance.items():
        Profile.from_config(profile, path, f"disturbance.{axis}")
    noise = require(data, "noise", path, dict, default={"enabled": False})
    _reject_unknown(noise, {"enabled", "var_pos_m2", "var_vel_m2_s2", "hold_s"}, path, "noise")
    noise = {
        "enabled": require(noise, "enabled", path, bool, "noise"),
        "var_pos_m2": require(noise, "var_pos_m2", path, float, "noise", 0.0),
        "var_vel_m2_s2": require(noise, "var_vel_m2_s2", path, float, "noise", 0.0),
        "hold_s": require(noise, "hold_s", path, float, "noise", 0.1),
    }
    if noise["hold_s"] <= 0 or noise["var_pos_m2"] < 0 or noise["var_vel_m2_s2"] < 0:
        raise ConfigError(path, "noise", "variances must be >= 0 and hold_s > 0")
    home = require(data, "home", path, dict, default={"lat_deg": 47.397742, "lon_deg": 8.545594,
                                                       "alt_m": 488.0})
    home = {k: require(home, k, path, float, "home") for k in ("lat_deg", "lon_deg", "alt_m")}
    model_error = check_model_error(data.get("model_error", {}), path)
    delay = require(data, "loop_delay_steps", path, int, default=0)
    if delay < 0:
        raise ConfigError(path, "loop_delay_steps", f"must be 0 or more whole steps, got {delay}")
    scales = {}
    for key in ("disturbance_scale", "noise_scale"):
        scales[key] = require(data, key, path, float, default=1.0)
        if scales[key] < 0:
            raise ConfigError(path, key, f"must be 0 or more, got {scales[key]!r}")
    log_rate = require(data, "log_rate_hz", path, float, default=None)
    if log_rate is not None:
        every = 1000.0 / log_rate if log_rate > 0 else 0.0
        if not (0.0 < log_rate <= 1000.0 and abs(every - round(every)) < 1e-9):
            raise ConfigError(path, "log_rate_hz", "must be 1000 Hz divided by a whole number "
                              "(the 1 ms step), e.g. 1000, 500 or 50")
    sensing = require(data, "sensing", path, str, default="paper")
    if sensing not in SENSING_RUNGS:
        raise ConfigError(path, "sensing", f"must be one of {', '.join(SENSING_RUNGS)}, "
                          f"got {sensing!r}")
    sensors = check_sensor_overrides(data.get("sensors", {}), path)
    estimator = check_estimator(require(data, "estimator", path, str, default=None), sensing,
                                path)
    aerodynamics = (check_aerodynamics(data["aerodynamics"], path) if "aerodynamics" in data
                    else None)
    wind = check_wind(data["wind"], path, aerodynamics) if "wind" in data else None
    return Scenario(
        name=require(data, "name", path, str, default=path.stem),
        description=require(data, "description", path, str, default=""),
        kind=kind,
        duration_s=duration,
        disturbance=disturbance,
        noise=noise,
        reference=require(data, "reference", path, dict),
        home=home,
        path=str(path),
        model_error=model_error,
        loop_delay_steps=delay,
        **scales,
        log_rate_hz=log_rate,
        aerodynamics=aerodynamics,
        wind=wind,
        faults=check_faults(data.get("faults", ()), path),
        payload=check_payload(data.get("payload", ()), path),
        sensing=sensing,
        sensors=sensors,
        estimator=estimator,
    )


def check_estimator(name: str | None, sensing: str, path) -> str:
    """A scenario's ``estimator`` on its ``sensing`` rung (None: the rung's default).

    On the paper rung the simulator's state is the state (``paper``); on the imu rung that
    message is ground truth and an IMU-driven estimator flies (``ekf`` unless said otherwise):
    the autopilot's pre-arm check refuses the other pairs, so they are refused here at once.

    >>> check_estimator(None, "imu", "s.yaml")
    'ekf'
    """
    if name is None:
        return "ekf" if sensing == "imu" else "paper"
    if name not in ESTIMATORS:
        raise ConfigError(path, "estimator", f"must be one of {', '.join(ESTIMATORS)}, "
                          f"got {name!r}")
    if (name == "paper") != (sensing == "paper"):
        valid = "paper" if sensing == "paper" else ", ".join(e for e in ESTIMATORS if e != "paper")
        raise ConfigError(path, "estimator", f"{name} cannot fly on the {sensing} sensing rung "
                          f"(valid there: {valid})")
    return name


# -- the imu sensing rung's sensors (``sensors:`` of the vehicle file, overridden by a scenario) --

SENSING_RUNGS = ("paper", "imu")
"""What the plant's state becomes on the wire (a scenario's ``sensing``, ``simulator --sensing``):
``paper``, the measured state in HIL_STATE_QUATERNION with Table 1's noise; ``imu``, PX4's
sensor-level interface (HIL_SENSOR, a motion-capture ODOMETRY, the state as ground truth only;
``docs/protocol.md``)."""

G0_M_S2 = 9.80665
"""Standard gravity, m/s^2: the "g" of the accelerometer datasheet's mg, ug and full scale (not
the vehicle's g, which is the plant's gravity)."""

_VECTOR = "three numbers"
_ANY = "any number"
# Every key of the ``sensors`` section, in the datasheet's units (the key says which) so each
# number reads as its source prints it; the loader turns them into SI. Values: positive unless
# marked non-negative, a vector of three, or any number.
_SENSOR_KEYS = {
    "gyro": {"noise_density_deg_s_rthz": "non-negative", "turn_on_bias_deg_s": _VECTOR,
             "bias_random_walk_rad_s2_rthz": "non-negative", "full_scale_deg_s": "positive",
             "adc_bits": "positive", "lowpass_hz": "positive"},
    "accel": {"noise_density_ug_rthz": "non-negative", "turn_on_bias_mg": _VECTOR,
              "bias_random_walk_m_s3_rthz": "non-negative", "full_scale_g": "positive",
              "adc_bits": "positive", "lowpass_hz": "positive"},
    "barometer": {"rate_hz": "positive", "noise_hpa": "non-negative",
                  "resolution_hpa": "positive"},
    "magnetometer": {"rate_hz": "positive", "noise_density_gauss_rthz": "non-negative",
                     "resolution_ut": "positive", "full_scale_ut": "positive",
                     "earth_field_ned_gauss": _VECTOR},
    "mocap": {"rate_hz": "positive", "position_std_m": "non-negative",
              "attitude_std_rad": "non-negative", "latency_s": "non-negative"},
    "flow": {"rate_hz": "positive", "pixels": "positive", "field_of_view_deg": "positive",
             "noise_px": "non-negative", "min_range_m": "positive", "latency_s": "non-negative"},
    "tof": {"rate_hz": "positive", "min_range_m": "positive", "max_range_m": "positive",
            "std_a_m": "non-negative", "point_a_m": _ANY, "std_b_m": "non-negative",
            "point_b_m": _ANY, "latency_s": "non-negative"},
}
_SENSOR_SCALES = ("noise_scale", "bias_scale")     # a scenario's knobs, not the vehicle's

POSITION_SOURCES = ("mocap", "flow")
"""The imu rung's position source (a scenario's ``sensors: {position_source: ...}``,
``simulator --position-source``): ``mocap``, the motion capture's ODOMETRY (the default);
``flow``, the Flow deck's HIL_OPTICAL_FLOW and DISTANCE_SENSOR instead (``docs/sensing.md``,
"The Flow deck")."""


@dataclass(frozen=True)
class InertialSensorParams:
    """One three-axis inertial sensor of the imu rung (gyroscope or accelerometer), SI units.

    ``unit`` below is rad/s for the gyroscope and m/s^2 for the accelerometer.

    Attributes
    ----------
    noise_density : float
        White noise, unit/sqrt(Hz), one-sided (as datasheets give it: the RMS noise in a
        bandwidth B is ``noise_density * sqrt(B)``).
    turn_on_bias : tuple of 3 floats
        Bound of the turn-on bias per body axis (FRD), unit: drawn uniformly in +-bound.
    bias_random_walk : float
        unit/s/sqrt(Hz): the bias wanders by ``bias_random_walk * sqrt(T)`` (standard
        deviation) in T seconds.
    full_scale : float
        Range, +-unit; with ``adc_bits`` it sets the quantisation step ``2 full_scale / 2^bits``.
    adc_bits : int
    lowpass_hz : float
        The on-chip digital low-pass's bandwidth (-3 dB point), Hz.
    """

    noise_density: float
    turn_on_bias: tuple
    bias_random_walk: float
    full_scale: float
    adc_bits: int
    lowpass_hz: float


@dataclass(frozen=True)
class BarometerParams:
    """The barometer: ``rate_hz``; ``noise_hpa`` (RMS per sample); ``resolution_hpa``."""

    rate_hz: float
    noise_hpa: float
    resolution_hpa: float


@dataclass(frozen=True)
class MagnetometerParams:
    """The magnetometer, gauss: ``rate_hz``; ``noise_density`` (gauss/sqrt(Hz), one-sided);
    ``resolution`` and ``full_scale`` (gauss); ``earth_field_ned`` (the field at home, NED)."""

    rate_hz: float
    noise_density: float
    resolution: float
    full_scale: float
    earth_field_ned: tuple


@dataclass(frozen=True)
class MocapParams:
    """The motion-capture position source: ``rate_hz``; ``position_std_m`` and
    ``attitude_std_rad`` (white, per sample and axis); ``latency_s`` (measurement to delivery)."""

    rate_hz: float
    position_std_m: float
    attitude_std_rad: float
    latency_s: float


@dataclass(frozen=True)
class FlowParams:
    """The Flow deck's optical flow sensor (PMW3901): ``rate_hz``; ``pixels`` across its
    ``field_of_view_deg``; ``noise_px`` (white, per sample and axis, in the firmware's pixels);
    ``min_range_m`` (no valid flow nearer the ground); ``latency_s``.

    ``rad_per_px`` is the angle of one of the firmware's pixels, 2 sin(fov / 2) / pixels (its
    ``thetapix / Npix``), so ``noise_px * rad_per_px`` is the noise on each integrated flow, rad.
    """

    rate_hz: float
    pixels: float
    field_of_view_deg: float
    noise_px: float
    min_range_m: float
    latency_s: float

    @property
    def rad_per_px(self) -> float:
        return 2.0 * math.sin(math.radians(self.field_of_view_deg) / 2.0) / self.pixels


@dataclass(frozen=True)
class TofParams:
    """The Flow deck's time-of-flight ranger (VL53L1x): ``rate_hz``; ``min_range_m`` and
    ``max_range_m``; the firmware's noise model, a standard deviation ``std_a_m`` at
    ``point_a_m`` growing exponentially to ``std_b_m`` at ``point_b_m`` (:meth:`std_m`);
    ``latency_s``."""

    rate_hz: float
    min_range_m: float
    max_range_m: float
    std_a_m: float
    point_a_m: float
    std_b_m: float
    point_b_m: float
    latency_s: float

    def std_m(self, range_m: float) -> float:
        """The range's standard deviation at ``range_m``, m (``dobc_sitl_shared/range_noise.py``,
        the firmware's zranger2 model)."""
        return tof_std_m(range_m, self.std_a_m, self.point_a_m, self.std_b_m, self.point_b_m)


@dataclass(frozen=True)
class SensorParams:
    """The imu rung's sensors, from :func:`load_sensors`; ``position_source`` one of
    :data:`POSITION_SOURCES`."""

    gyro: InertialSensorParams
    accel: InertialSensorParams
    barometer: BarometerParams
    magnetometer: MagnetometerParams
    mocap: MocapParams
    flow: FlowParams
    tof: TofParams
    position_source: str = "mocap"


def _sensor_value(mapping: dict, key: str, kind: str, path, prefix: str):
    dotted = f"{prefix}.{key}"
    value = mapping[key]
    if kind == _VECTOR:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * 3          # one number: the same on the three axes
        if not isinstance(value, list) or len(value) != 3:
            raise ConfigError(path, dotted, f"must be three numbers (x, y, z) or one for all "
                              f"three, got {value!r}")
        return tuple(require({"v": v}, "v", path, float, f"{dotted}[{i}]")
                     for i, v in enumerate(value))
    number = require(mapping, key, path, int if key == "adc_bits" else float, prefix)
    if kind == "positive" and not number > 0:
        raise ConfigError(path, dotted, f"must be positive, got {number!r}")
    if kind == "non-negative" and number < 0:
        raise ConfigError(path, dotted, f"must be 0 or more, got {number!r}")
    return number


def check_sensor_overrides(section: Any, path: str | Path, key: str = "sensors",
                           complete: bool = False) -> dict:
    """Validate a ``sensors`` mapping (a scenario's overrides, or the vehicle's full section).

    Returns the same nesting with checked values (vectors as tuples). ``complete`` requires
    every key (the vehicle file); a scenario gives any subset, the scales
    ``noise_scale`` (every white noise's standard deviation multiplied) and ``bias_scale``
    (turn-on biases and random walks multiplied), and ``position_source`` (one of
    :data:`POSITION_SOURCES`), which the vehicle file may not.
    """
    if not isinstance(section, dict):
        raise ConfigError(path, key, f"must be a mapping of {', '.join(_SENSOR_KEYS)} to their "
                          f"keys, got {section!r}")
    known = set(_SENSOR_KEYS) | (set() if complete else set(_SENSOR_SCALES) | {"position_source"})
    _reject_unknown(section, known, path, key)
    out: dict = {}
    if "position_source" in section:
        source = section["position_source"]
        if source not in POSITION_SOURCES:
            raise ConfigError(path, f"{key}.position_source",
                              f"must be one of {', '.join(POSITION_SOURCES)}, got {source!r}")
        out["position_source"] = source
    for scale in _SENSOR_SCALES:
        if scale in section:
            out[scale] = _sensor_value(section, scale, "non-negative", path, key)
    for sensor, keys in _SENSOR_KEYS.items():
        prefix = f"{key}.{sensor}"
        if sensor not in section:
            if complete:
                raise ConfigError(path, prefix, "missing section")
            continue
        given = section[sensor]
        if not isinstance(given, dict):
            raise ConfigError(path, prefix, f"must be a mapping of {', '.join(keys)}")
        _reject_unknown(given, set(keys), path, prefix)
        if complete:
            for name in keys:
                if name not in given:
                    raise ConfigError(path, f"{prefix}.{name}", "missing key")
        out[sensor] = {name: _sensor_value(given, name, kind, path, prefix)
                       for name, kind in keys.items() if name in given}
    return out


def load_sensors(vehicle_path: str | Path | None = None, overrides: dict | None = None
                 ) -> SensorParams:
    """The imu rung's sensors in SI units: the vehicle file's ``sensors`` section (default
    ``configs/vehicle/crazyflie2.yaml``, where each number cites its source) with a scenario's
    checked overrides (:func:`check_sensor_overrides`) applied key by key.

    Examples
    --------
    >>> s = load_sensors(overrides={"mocap": {"latency_s": 0.02}, "noise_scale": 2.0})
    >>> s.mocap.latency_s, round(s.gyro.noise_density / load_sensors().gyro.noise_density, 12)
    (0.02, 2.0)
    """
    path = Path(vehicle_path) if vehicle_path else configs_dir() / "vehicle" / "crazyflie2.yaml"
    data = load_yaml(path)
    if "sensors" not in data:
        raise ConfigError(path, "sensors", "missing section (the imu sensing rung needs it; "
                          "see configs/vehicle/crazyflie2.yaml)")
    merged = check_sensor_overrides(data["sensors"], path, complete=True)
    overrides = overrides or {}
    for sensor, values in overrides.items():
        if sensor in _SENSOR_KEYS:
            merged[sensor] = {**merged[sensor], **values}
    noise = overrides.get("noise_scale", 1.0)
    bias = overrides.get("bias_scale", 1.0)
    g, a = merged["gyro"], merged["accel"]
    b, m, c = merged["barometer"], merged["magnetometer"], merged["mocap"]
    tof = merged["tof"]
    if not tof["min_range_m"] < tof["max_range_m"]:
        raise ConfigError(path, "sensors.tof.min_range_m", "must be below max_range_m")
    if tof["point_a_m"] == tof["point_b_m"]:
        raise ConfigError(path, "sensors.tof.point_b_m", "must differ from point_a_m")
    return SensorParams(
        gyro=InertialSensorParams(
            noise_density=math.radians(g["noise_density_deg_s_rthz"]) * noise,
            turn_on_bias=tuple(math.radians(x) * bias for x in g["turn_on_bias_deg_s"]),
            bias_random_walk=g["bias_random_walk_rad_s2_rthz"] * bias,
            full_scale=math.radians(g["full_scale_deg_s"]), adc_bits=g["adc_bits"],
            lowpass_hz=g["lowpass_hz"]),
        accel=InertialSensorParams(
            noise_density=a["noise_density_ug_rthz"] * 1e-6 * G0_M_S2 * noise,
            turn_on_bias=tuple(x * 1e-3 * G0_M_S2 * bias for x in a["turn_on_bias_mg"]),
            bias_random_walk=a["bias_random_walk_m_s3_rthz"] * bias,
            full_scale=a["full_scale_g"] * G0_M_S2, adc_bits=a["adc_bits"],
            lowpass_hz=a["lowpass_hz"]),
        barometer=BarometerParams(rate_hz=b["rate_hz"], noise_hpa=b["noise_hpa"] * noise,
                                  resolution_hpa=b["resolution_hpa"]),
        magnetometer=MagnetometerParams(
            rate_hz=m["rate_hz"], noise_density=m["noise_density_gauss_rthz"] * noise,
            resolution=m["resolution_ut"] * 0.01, full_scale=m["full_scale_ut"] * 0.01,
            earth_field_ned=m["earth_field_ned_gauss"]),
        mocap=MocapParams(rate_hz=c["rate_hz"], position_std_m=c["position_std_m"] * noise,
                          attitude_std_rad=c["attitude_std_rad"] * noise,
                          latency_s=c["latency_s"]),
        flow=FlowParams(**{**merged["flow"], "noise_px": merged["flow"]["noise_px"] * noise}),
        tof=TofParams(**{**tof, "std_a_m": tof["std_a_m"] * noise,
                         "std_b_m": tof["std_b_m"] * noise}),
        position_source=overrides.get("position_source", "mocap"),
    )
