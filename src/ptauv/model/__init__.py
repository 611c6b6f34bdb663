"""The plant layer: vehicle parameters, kinematics and kinetics, actuators and faults,
disturbances and references (pure JAX functions and frozen parameter pytrees)."""

from .actuators import ActuatorParams, FaultSchedule
from .disturbances import Disturbance, NoDisturbance, SinusoidalDisturbance
from .params import VehicleParams
from .references import Circle, Line, Reference, Spiral

__all__ = ["ActuatorParams", "FaultSchedule", "Disturbance", "NoDisturbance",
           "SinusoidalDisturbance", "VehicleParams", "Circle", "Line", "Reference", "Spiral"]
