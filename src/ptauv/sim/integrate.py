"""The RK4 integrator, re-exported from :mod:`ptauv.integrate` (its one definition, shared by
the simulator and the discrete-time controller)."""

from ..integrate import Deriv, axpy, rk4_step

__all__ = ["Deriv", "axpy", "rk4_step"]
