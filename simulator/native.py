"""The optional C twin of the simulator's per-step arithmetic, and the switch that selects it.

``simulator/_native.c`` transcribes the plant's RK4 step (``plant.py``, ``dynamics.py``) and the
measured state's HIL fields (``sensors.py`` with ``autopilot/frames.py``'s conversions) operation
for operation, so a flight gives the same numbers to the bit with it or without it, about ten
times faster in those two places. ``pip install`` builds it where a C compiler is at hand; without
one the build is skipped and the Python reference runs. ``DOBC_PURE_PYTHON=1`` selects the
reference even where the twin is built (to check a result, or to change the model in Python).
"""
from __future__ import annotations

from autopilot.native import PURE_PYTHON_ENV, describe_twin, enabled

try:
    from . import _native as module
except ImportError:   # no compiler at install time
    module = None

__all__ = ["PURE_PYTHON_ENV", "available", "describe", "require", "module"]



def available() -> bool:
    """True if the C twin is built and DOBC_PURE_PYTHON does not switch it off."""
    return module is not None and enabled()


def describe(compiled: bool) -> str:
    """For the simulator's start-up message: which arithmetic runs, and why."""
    return describe_twin("plant and state frame", "simulator/_native.c", compiled,
                         module is not None)


def require():
    """The C module, or a RuntimeError that says how to get it."""
    if module is None:
        raise RuntimeError("the simulator's C twin (simulator/_native.c) is not built: reinstall "
                           "with a C compiler at hand (pip install -e .), or run the Python "
                           "reference (DOBC_PURE_PYTHON=1, or compiled=False)")
    return module
