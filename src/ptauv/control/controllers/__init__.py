"""Controllers (registry kind ``controller``): one module each."""

from .backstepping import PTBackstepping
from .pd import ComputedTorquePD
from .smc import PTSlidingMode

__all__ = ["ComputedTorquePD", "PTSlidingMode", "PTBackstepping"]
