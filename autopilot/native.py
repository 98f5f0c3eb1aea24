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

__all__ = ["PURE_PYTHON_ENV", "TWIN", "Twin", "enabled", "module"]

PURE_PYTHON_ENV = "DOBC_PURE_PYTHON"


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


TWIN = Twin(module, "HIL state decoding", "autopilot/_native.c")
