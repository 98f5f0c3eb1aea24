"""The C twins' loader: each optional C extension, and the switch between it and its Python reference.

A twin transcribes a piece of Python per-step arithmetic operation for operation, so a flight gives
the same numbers to the bit with it or without it, faster: ``simulator/_native.c`` (the plant's
RK4 step and the measured state's HIL fields), ``autopilot/_native.c`` (the HIL state decoding)
and ``shared/_framing.c`` (the MAVLink 2 framing of the HIL hot path). Only boundary code has a
twin: the controller, the observers and the navigation are Python, the code a user reads, changes
and carries to hardware. ``pip install`` builds the twins where a C compiler is at hand; without
one the build is skipped and the Python reference runs. ``DOBC_PURE_PYTHON=1`` selects the
reference everywhere, to check a result or to change the code in Python.
"""
from __future__ import annotations

import os

import importlib

__all__ = ["PURE_PYTHON_ENV", "Twin", "enabled", "load"]

PURE_PYTHON_ENV = "DOBC_PURE_PYTHON"


def load(name: str):
    """The compiled extension ``name`` ("simulator._native"), or None if it was not built."""
    try:
        return importlib.import_module(name)
    except ImportError:   # no compiler at install time
        return None


def enabled() -> bool:
    """False if DOBC_PURE_PYTHON asks for the Python reference (any value but empty or 0)."""
    return os.environ.get(PURE_PYTHON_ENV, "") in ("", "0")


class Twin:
    """One C twin: its module (None if not built) and the choice between it and Python.

    Parameters
    ----------
    module : module or None
        The compiled extension.
    what : str
        What it computes, for messages ("HIL state decoding").
    source : str
        Its C source, for messages ("autopilot/_native.c").
    """

    def __init__(self, module, what: str, source: str):
        self.module, self.what, self.source = module, what, source

    def available(self) -> bool:
        """True if the twin is built and DOBC_PURE_PYTHON does not switch it off."""
        return self.module is not None and enabled()

    def require(self):
        """The C module, or a RuntimeError that says how to get it."""
        if self.module is None:
            raise RuntimeError(f"{self.source} is not built: reinstall with a C compiler at hand "
                               "(pip install -e .), or run the Python reference "
                               f"({PURE_PYTHON_ENV}=1, or compiled=False)")
        return self.module

    def choose(self, compiled: bool | None) -> bool:
        """A ``compiled`` argument resolved: None takes the twin if :meth:`available`; True
        without a built twin is the :meth:`require` error."""
        if compiled is None:
            return self.available()
        if compiled:
            self.require()
        return compiled

    def describe(self, compiled: bool) -> str:
        """One phrase for a program's start-up message: whether it runs in C, and if not why."""
        if compiled:
            return f"{self.what} in C ({self.source}, bit for bit the Python code)"
        if self.module is None:
            return (f"{self.what} in Python: {self.source} is not built (no C compiler at install "
                    "time? reinstall with one for a faster SITL; the results are the same)")
        return f"{self.what} in Python ({PURE_PYTHON_ENV} is set; the same results, slower)"
