"""The optional C twin of the autopilot's HIL state decoding (``TWIN``).

``autopilot/_native.c`` transcribes ``services/hil.py``'s ``decode_state`` (with the conversions of
``shared/frames.py`` it calls) operation for operation, so the controller sees the same numbers to
the bit with it or without it (``shared/twins.py`` loads it and holds the switch).
"""
from __future__ import annotations

from shared.twins import PURE_PYTHON_ENV, Twin, load

__all__ = ["PURE_PYTHON_ENV", "TWIN", "module"]

module = load("autopilot._native")
TWIN = Twin(module, "HIL state decoding", "autopilot/_native.c")
