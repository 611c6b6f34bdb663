"""Controllers: the interface (:mod:`.base`) and implementations."""

from .base import Controller
from .pd import ComputedTorquePD
from .smc import PTSlidingMode

CONTROLLERS: dict[str, type] = {"pd": ComputedTorquePD, "smc": PTSlidingMode}

__all__ = ["Controller", "ComputedTorquePD", "PTSlidingMode", "CONTROLLERS"]
