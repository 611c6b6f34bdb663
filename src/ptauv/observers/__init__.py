"""Disturbance observers: the interface (:mod:`.base`) and implementations."""

from .base import NoObserver, Observer

OBSERVERS: dict[str, type] = {"none": NoObserver}

__all__ = ["Observer", "NoObserver", "OBSERVERS"]
