"""ptauv: predefined-time fault-tolerant trajectory tracking control for AUVs.

Importing ptauv enables JAX float64 mode (the one global setting it changes; see
:mod:`ptauv.jax_config` and ``docs/api.md``). The public API is listed in ``__all__`` and in
``docs/api.md``. Dataset-returning functions (``simulate``, ``simulate_batch``) and the
scenario-file loader are imported on first use, so ``import ptauv`` does not load xarray or
pydantic.
"""

from . import jax_config  # noqa: F401  (x64 must be on before any JAX array is created)

__version__ = "0.7.0"

from . import registry  # noqa: E402
from .blocks import BODY_NAMES, DOF_NAMES, ParameterError, stack, unstack  # noqa: E402
from .control import (  # noqa: E402
    AuxSystem,
    BoundaryLayerSMC,
    ComputedTorquePD,
    ComputedTorquePID,
    Controller,
    LevantObserver,
    Logged,
    NDObserver,
    NoController,
    NonsingularFastTerminalSMC,
    NoObserver,
    Observer,
    PaperObserver,
    PTBackstepping,
    PTSlidingMode,
    PTSMObserver,
    Signals,
    SuperTwistingSMC,
)
from .jax_config import enable_compilation_cache  # noqa: E402
from .model import (  # noqa: E402
    ActuatorParams,
    Circle,
    Disturbance,
    FaultSchedule,
    Line,
    NoDisturbance,
    Reference,
    SinusoidalDisturbance,
    Spiral,
    VehicleParams,
)
from .model.currents import OceanCurrent  # noqa: E402
from .model.mismatch import ModelMismatch  # noqa: E402
from .model.sensors import SensorSet  # noqa: E402
from .model.thrusters import ThrusterSystem  # noqa: E402
from .paper import PAPER_ETA0_IC1, PAPER_ETA0_IC2, PAPER_TAU_MAX  # noqa: E402
from .registry import register  # noqa: E402
from .sim import Scenario, SimConfig, SimResult, run, run_batch  # noqa: E402
from .sim.metrics import MetricsConfig  # noqa: E402

_LAZY = {
    "simulate": ("ptauv.sim.results", "simulate"),
    "simulate_batch": ("ptauv.sim.results", "simulate_batch"),
    "SimulationDiverged": ("ptauv.sim.results", "SimulationDiverged"),
    "load_scenario": ("ptauv.scenario", "load_scenario"),
    "ScenarioError": ("ptauv.scenario", "ScenarioError"),
}


def __getattr__(name: str):  # PEP 562: heavy parts on first use
    if name in _LAZY:
        import importlib

        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(mod), attr)
    raise AttributeError(f"module 'ptauv' has no attribute {name!r}")


def __dir__() -> list[str]:  # the lazily loaded names are listed too
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "__version__", "registry", "register", "enable_compilation_cache", "DOF_NAMES",
    "BODY_NAMES", "ParameterError", "stack", "unstack",
    # blocks: plant layer
    "VehicleParams", "ActuatorParams", "FaultSchedule", "Disturbance", "SinusoidalDisturbance",
    "NoDisturbance", "Reference", "Spiral", "Circle", "Line", "ModelMismatch", "OceanCurrent",
    "ThrusterSystem", "SensorSet",
    # blocks: control layer
    "Controller", "Observer", "Logged", "Signals", "AuxSystem", "PTSlidingMode", "PTBackstepping",
    "ComputedTorquePD", "ComputedTorquePID", "BoundaryLayerSMC", "NonsingularFastTerminalSMC",
    "SuperTwistingSMC", "NoController", "PaperObserver", "LevantObserver", "PTSMObserver",
    "NDObserver", "NoObserver",
    # simulation
    "Scenario", "SimConfig", "SimResult", "run", "run_batch", "simulate", "simulate_batch",
    "SimulationDiverged", "MetricsConfig",
    # files
    "load_scenario", "ScenarioError",
    # the paper's constants
    "PAPER_ETA0_IC1", "PAPER_ETA0_IC2", "PAPER_TAU_MAX",
]
