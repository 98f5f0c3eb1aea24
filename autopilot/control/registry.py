"""The controllers by name, in ``CTRL_TYPE`` order: :data:`IMPLEMENTED` and :func:`check`.

The names and their order have one home, ``dobc_sitl_shared/controllers.py``. ``backstepping`` is
the flight controller's own in-line stack (``None`` here); every other implemented name is a
module ``autopilot/control/<name>.py`` holding the :class:`~autopilot.control.interface.Controller`
subclass of that ``name``. A listed name without a module is refused as not implemented yet.
"""
from __future__ import annotations

import importlib
import importlib.util

from dobc_sitl_shared.controllers import CONTROLLERS, CTRL_TYPE

from ..parameters import ParamError, ParamSpec
from .interface import Controller

__all__ = ["IMPLEMENTED", "CONTROLLERS", "CTRL_TYPE", "check", "param_spec", "build"]


def _written(name: str) -> bool:
    return name == "backstepping" or importlib.util.find_spec(f"{__package__}.{name}") is not None


_PENDING = tuple(name for name in CONTROLLERS if not _written(name))
"""Listed in the protocol, without a module yet: refused as not implemented yet."""


def _controller_class(name: str) -> type[Controller]:
    module = importlib.import_module(f"{__package__}.{name}")
    found = [c for c in vars(module).values()
             if isinstance(c, type) and issubclass(c, Controller) and c.name == name]
    if len(found) != 1:
        raise ImportError(f"autopilot/control/{name}.py must define one Controller subclass with "
                          f"name = {name!r}; found {len(found)}")
    return found[0]


IMPLEMENTED: dict[str, type[Controller] | None] = {
    name: None if name == "backstepping" else _controller_class(name)
    for name in CONTROLLERS if name not in _PENDING}
"""Controller classes by name (``backstepping``: ``None``, the in-line stack)."""


def check(name: str) -> str:
    """``name`` if it names an implemented controller, else :class:`ParamError` saying why."""
    if name in _PENDING:
        raise ParamError(f"controller {name!r} is not implemented yet; implemented: "
                         f"{', '.join(IMPLEMENTED)}")
    if name not in IMPLEMENTED:
        raise ParamError(f"unknown controller {name!r}; one of {', '.join(CONTROLLERS)}")
    return name


def param_spec() -> ParamSpec:
    """``CTRL_TYPE``: the controller, 0 (backstepping) by default."""
    choice = ", ".join(f"{i} {name}" for i, name in enumerate(CONTROLLERS))
    return ParamSpec(CTRL_TYPE, 0, 0, len(CONTROLLERS) - 1, "int",
                     f"controller (set while disarmed): {choice}", "design")


def build(name: str, vehicle, controller_config: dict, dt: float) -> Controller | None:
    """A new instance of the controller ``name`` with its YAML section (``None``: backstepping).

    Raises
    ------
    ParamError
        If ``name`` is unknown or not implemented.
    ConfigError
        If its configuration is missing or wrong.
    """
    cls = IMPLEMENTED[check(name)]
    if cls is None:
        return None
    from dobc_sitl_shared.config import ConfigError
    section = controller_config.get(name)
    if section is None:
        raise ConfigError("configs/controllers", name,
                          f"no configuration for the {name} controller (configs/controllers/"
                          f"{name}.yaml)")
    outer = getattr(cls, "outer_config", None)
    if outer is not None:          # a controller built on another's loops (indi on pid's)
        if controller_config.get(outer) is None:
            raise ConfigError("configs/controllers", outer,
                              f"the {name} controller needs configs/controllers/{outer}.yaml")
        section = dict(section, __outer__=controller_config[outer])
    return cls(vehicle, section, dt)
