"""The optional C twin of the autopilot's HIL state decoding, and the switch for every C twin.

``autopilot/_native.c`` transcribes ``services/hil.py``'s ``decode_state`` (with the conversions
of ``frames.py`` it calls) operation for operation, so the controller sees the same numbers to
the bit with it or without it. Only boundary code has a twin: the controller, the observers and
the navigation are Python, the code a user reads, changes and carries to hardware.
``pip install`` builds the twins where a C compiler is at hand; without one the build is skipped
and the Python reference runs. ``DOBC_PURE_PYTHON=1`` selects the reference everywhere (the
simulator's twin too, ``simulator/native.py``), to check a result or to change the code in Python.
"""
from __future__ import annotations

import os

try:
    from . import _native as module
except ImportError:   # no compiler at install time
    module = None

__all__ = ["PURE_PYTHON_ENV", "describe_twin", "enabled", "module"]

PURE_PYTHON_ENV = "DOBC_PURE_PYTHON"


def enabled() -> bool:
    """False if DOBC_PURE_PYTHON asks for the Python reference (any value but empty or 0)."""
    return os.environ.get(PURE_PYTHON_ENV, "") in ("", "0")


def describe_twin(what: str, source: str, compiled: bool, built: bool) -> str:
    """One phrase for a program's start-up message: whether ``what`` runs in C, and if not why."""
    if compiled:
        return f"{what} in C ({source}, bit for bit the Python code)"
    if not built:
        return (f"{what} in Python: {source} is not built (no C compiler at install time? "
                "reinstall with one for a faster SITL; the results are the same)")
    return f"{what} in Python ({PURE_PYTHON_ENV} is set; the same results, slower)"
