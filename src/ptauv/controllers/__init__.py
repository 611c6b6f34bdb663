"""Controllers: the interface (:mod:`.base`) and implementations."""

from .backstepping import PTBackstepping
from .base import Controller
from .pd import ComputedTorquePD
from .smc import PTSlidingMode

CONTROLLERS: dict[str, type] = {"pd": ComputedTorquePD, "smc": PTSlidingMode,
                                "backstepping": PTBackstepping}

__all__ = ["Controller", "ComputedTorquePD", "PTSlidingMode", "PTBackstepping", "CONTROLLERS"]
