"""Controllers: the interface (:mod:`.base`) and implementations."""

from .base import Controller
from .pd import ComputedTorquePD

CONTROLLERS: dict[str, type] = {"pd": ComputedTorquePD}

__all__ = ["Controller", "ComputedTorquePD", "CONTROLLERS"]
