"""The controllers' names and their ``CTRL_TYPE`` numbers, as the autopilot serves them.

A protocol fact like ``observers.py``: a ground station (``gcs fly --controller``, a campaign's
``controller`` factor) sets or reads ``CTRL_TYPE`` (an INT32 parameter) and needs the name behind
the number without importing the autopilot. The autopilot's registry
(``autopilot/control/registry.py``) is built in this order, and a test checks that they agree.
"""
from __future__ import annotations

__all__ = ["CONTROLLERS", "CTRL_TYPE", "controller_name"]

CTRL_TYPE = "CTRL_TYPE"
"""The parameter selecting the controller."""

CONTROLLERS = ("backstepping", "pid", "mellinger", "indi", "se3")
"""Controller names; the index of each is its ``CTRL_TYPE`` value. ``backstepping``: the paper's
eqs (20) to (26), the default; ``pid``: the Crazyflie firmware's cascade; ``mellinger``:
Mellinger and Kumar (ICRA 2011); ``indi``: incremental NDI of the attitude (Smeur et al. 2016);
``se3``: Lee, Leok and McClamroch (CDC 2010) with RotorPy's gains (``docs/baselines.md``)."""


def controller_name(number: float) -> str:
    """The controller of a ``CTRL_TYPE`` value.

    Raises
    ------
    ValueError
        For a value that numbers no controller.

    Examples
    --------
    >>> controller_name(4)
    'se3'
    """
    if number != int(number) or not 0 <= number < len(CONTROLLERS):
        raise ValueError(f"CTRL_TYPE = {number:g} numbers no controller "
                         f"(0 to {len(CONTROLLERS) - 1})")
    return CONTROLLERS[int(number)]
