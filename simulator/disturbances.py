"""Matched external disturbances d_phi, d_theta, d_psi (N m) and d_z (N) of eqs (1), (2).

A scenario's ``disturbance`` section gives one signal profile per axis (``roll``, ``pitch``,
``yaw``, ``z``); see shared/signals.py for the components. Axes left out are zero.
"""
from __future__ import annotations

from pathlib import Path

from shared.signals import Profile

__all__ = ["DisturbanceProfile"]

AXES = ("roll", "pitch", "yaw", "z")


class DisturbanceProfile:
    """Callable ``t -> (d_phi, d_theta, d_psi, d_z)``."""

    def __init__(self, profiles: dict[str, Profile]):
        self.profiles = [profiles.get(axis, Profile([])) for axis in AXES]

    @classmethod
    def from_config(cls, section: dict, path: str | Path = "<config>") -> "DisturbanceProfile":
        """Build from a scenario's ``disturbance`` mapping."""
        return cls({axis: Profile.from_config(items, path, f"disturbance.{axis}")
                    for axis, items in section.items()})

    def __call__(self, t: float) -> tuple[float, float, float, float]:
        a, b, c, d = self.profiles
        return a(t), b(t), c(t), d(t)
