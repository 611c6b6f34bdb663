"""The plant layer: vehicle parameters, kinematics and kinetics, actuators and faults,
disturbances and references (pure JAX functions and frozen parameter pytrees).

The names below are imported on first use (PEP 562), so importing a JAX-free submodule such as
:mod:`ptauv.model.thrusters` (``ptauv thrusters``) does not load JAX."""

import importlib as _importlib

_EXPORTS = {
    "ActuatorParams": ".actuators", "FaultSchedule": ".actuators",
    "Disturbance": ".disturbances", "NoDisturbance": ".disturbances",
    "SinusoidalDisturbance": ".disturbances", "ModelMismatch": ".mismatch",
    "VehicleParams": ".params", "Circle": ".references", "Line": ".references",
    "Reference": ".references", "Spiral": ".references",
}

__all__ = ["ActuatorParams", "FaultSchedule", "Disturbance", "NoDisturbance",
           "SinusoidalDisturbance", "VehicleParams", "ModelMismatch", "Circle", "Line",
           "Reference", "Spiral"]


def __getattr__(name: str):  # PEP 562
    if name in _EXPORTS:
        value = getattr(_importlib.import_module(_EXPORTS[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ptauv.model' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
