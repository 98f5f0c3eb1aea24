"""Reading ``configs/estimation.yaml``: the estimators' numbers, each with its source there.

Every value is read once, when an estimator is built, through :func:`value`, so a missing or
mistyped key is reported with the file and the dotted key (``dobc_sitl_shared.config``'s
convention) before any flight.
"""
from __future__ import annotations

from pathlib import Path

from dobc_sitl_shared.config import ConfigError, configs_dir, load_yaml, require

__all__ = ["load", "value"]


def load(path: str | Path | None = None) -> dict:
    """The estimation settings; default ``configs/estimation.yaml``. The file's path is kept
    under ``__file__`` for error messages."""
    path = Path(path) if path else configs_dir() / "estimation.yaml"
    return load_yaml(path) | {"__file__": str(path)}


def value(config: dict, dotted: str, kind: type = float, positive: bool = False):
    """``config[a][b]...`` for ``dotted = "a.b..."``, checked to be a ``kind`` (and above 0 with
    ``positive``: a rate, or a noise figure whose square a filter inverts).

    Raises
    ------
    dobc_sitl_shared.config.ConfigError
        Naming the file and the key, when the key is missing, not a ``kind``, or not positive.

    Examples
    --------
    >>> value({"ekf": {"predict_hz": 100}}, "ekf.predict_hz")
    100.0
    """
    path = config.get("__file__", "<estimation config>")
    *sections, key = dotted.split(".")
    mapping, prefix = config, ""
    for name in sections:
        mapping = require(mapping, name, path, dict, prefix)
        prefix = f"{prefix}.{name}" if prefix else name
    got = require(mapping, key, path, kind, prefix)
    if positive and not got > 0:
        raise ConfigError(path, f"{prefix}.{key}" if prefix else key,
                          f"must be above 0, got {got!r} (a rate, or a noise figure a filter "
                          "divides by)")
    return got
