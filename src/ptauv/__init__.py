"""ptauv: predefined-time fault-tolerant trajectory tracking control for AUVs.

Importing ptauv enables JAX float64 mode (the one global setting it changes; see
:mod:`ptauv.jax_config` and ``docs/api.md``): at once when JAX is already imported, otherwise by
setting ``JAX_ENABLE_X64=1``, which JAX reads when it is first imported. The public API is
listed in ``__all__`` and in ``docs/api.md``; every name is imported on first use, so
``import ptauv`` itself loads neither JAX nor xarray nor pydantic (the ``ptauv`` command's help
answers at once).
"""

import os as _os
import sys as _sys

if "jax" in _sys.modules:  # JAX already imported: switch x64 on now
    from . import jax_config  # noqa: F401
else:  # read by JAX when it is first imported (here, by a submodule, or by the user)
    _os.environ["JAX_ENABLE_X64"] = "1"

__version__ = "0.7.0"

_EXPORTS = {
    "ptauv.blocks": ("BODY_NAMES", "DOF_NAMES", "ParameterError", "stack", "unstack"),
    "ptauv.control": ("AuxSystem", "BoundaryLayerSMC", "ComputedTorquePD", "ComputedTorquePID",
                      "Controller", "LevantObserver", "LinearStateFeedback", "Logged",
                      "NDObserver", "NoController",
                      "NonsingularFastTerminalSMC", "NoObserver", "Observer", "PaperObserver",
                      "PTBackstepping", "PTSlidingMode", "PTSMObserver", "Signals",
                      "SuperTwistingSMC"),
    "ptauv.jax_config": ("enable_compilation_cache",),
    "ptauv.model": ("ActuatorParams", "Circle", "Disturbance", "FaultSchedule", "Line",
                    "NoDisturbance", "Reference", "SinusoidalDisturbance", "Spiral",
                    "VehicleParams"),
    "ptauv.model.currents": ("OceanCurrent",),
    "ptauv.model.mismatch": ("ModelMismatch",),
    "ptauv.model.sensors": ("SensorSet",),
    "ptauv.model.thrusters": ("ThrusterSystem",),
    "ptauv.paper": ("PAPER_ETA0_IC1", "PAPER_ETA0_IC2", "PAPER_TAU_MAX"),
    "ptauv.registry": ("register",),
    "ptauv.sim": ("Scenario", "SimConfig", "SimResult", "run", "run_batch"),
    "ptauv.sim.metrics": ("MetricsConfig",),
    "ptauv.sim.results": ("simulate", "simulate_batch", "SimulationDiverged"),
    "ptauv.scenario": ("load_scenario", "ScenarioError"),
}
_LAZY = {name: (mod, name) for mod, names in _EXPORTS.items() for name in names}


def __getattr__(name: str):  # PEP 562: every public name is loaded on first use
    import importlib

    if name in _LAZY:
        mod, attr = _LAZY[name]
        value = getattr(importlib.import_module(mod), attr)
        globals()[name] = value  # later lookups skip this function
        return value
    if name == "registry":
        return importlib.import_module("ptauv.registry")
    raise AttributeError(f"module 'ptauv' has no attribute {name!r}")


def __dir__() -> list[str]:  # the lazily loaded names are listed too
    return sorted(set(globals()) | set(_LAZY) | {"registry"})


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
    "SuperTwistingSMC", "LinearStateFeedback", "NoController", "PaperObserver", "LevantObserver",
    "PTSMObserver", "NDObserver", "NoObserver",
    # simulation
    "Scenario", "SimConfig", "SimResult", "run", "run_batch", "simulate", "simulate_batch",
    "SimulationDiverged", "MetricsConfig",
    # files
    "load_scenario", "ScenarioError",
    # the paper's constants
    "PAPER_ETA0_IC1", "PAPER_ETA0_IC2", "PAPER_TAU_MAX",
]
