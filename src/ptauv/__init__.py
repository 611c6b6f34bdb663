"""ptauv: predefined-time fault-tolerant trajectory tracking control for AUVs.

Importing ptauv enables JAX float64 mode and the persistent compilation cache
(see :mod:`ptauv._config`).
"""

from . import _config  # noqa: F401  (must run before any JAX array is created)

__version__ = "0.1.0"

from ._pytree import DOF_NAMES, ParameterError  # noqa: E402
from .actuators import ActuatorParams, FaultSchedule  # noqa: E402
from .controllers import ComputedTorquePD  # noqa: E402
from .disturbances import SinusoidalDisturbance  # noqa: E402
from .observers import NoObserver  # noqa: E402
from .params import VehicleParams  # noqa: E402
from .references import Circle, Line, Spiral  # noqa: E402
from .sim import (  # noqa: E402
    PAPER_ETA0_IC1,
    PAPER_ETA0_IC2,
    Scenario,
    SimConfig,
    SimulationDiverged,
    simulate,
    simulate_batch,
)

__all__ = [
    "__version__", "DOF_NAMES", "ParameterError", "ActuatorParams", "FaultSchedule",
    "ComputedTorquePD", "SinusoidalDisturbance", "NoObserver", "VehicleParams", "Circle", "Line",
    "Spiral", "PAPER_ETA0_IC1", "PAPER_ETA0_IC2", "Scenario", "SimConfig", "SimulationDiverged",
    "simulate", "simulate_batch",
]
