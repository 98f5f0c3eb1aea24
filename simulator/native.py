"""The optional C twin of the simulator's per-step arithmetic (``TWIN``).

``simulator/_native.c`` transcribes the plant's RK4 step (``plant.py``, ``dynamics.py``) and the
measured state's HIL fields (``sensors.py`` with ``shared/frames.py``'s conversions) operation
for operation, so a flight gives the same numbers to the bit with it or without it, about ten
times faster in those two places. ``pip install`` builds it where a C compiler is at hand; without
one the build is skipped and the Python reference runs. ``DOBC_PURE_PYTHON=1`` selects the
reference even where the twin is built (``shared/twins.py`` holds the switch for every twin).
"""
from __future__ import annotations

from shared.twins import PURE_PYTHON_ENV, Twin, load

__all__ = ["PURE_PYTHON_ENV", "TWIN", "module"]

module = load("simulator._native")
TWIN = Twin(module, "plant and state frame", "simulator/_native.c")
