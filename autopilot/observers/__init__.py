"""Disturbance observers of section 2.2, one module each, behind ``base.Observer``.

``base`` is imported first so that importing any observer module directly works: ``base`` builds
the registry from the observer modules, which themselves subclass ``base.Observer``.
"""
from .base import REGISTRY, Observer

__all__ = ["REGISTRY", "Observer"]
