"""Chen's exponential nonlinear disturbance observer (baseline, SPEC 6.4)."""

from __future__ import annotations

from typing import Any, ClassVar

from jax import Array

from ...blocks import param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import nominal_forces
from ...registry import register
from ..base import Observer
from ..signals import Signals


@register("observer", "ndo")
@pytree_block
class NDObserver(Observer):
    """ζ_a = k1 (w − M ν), ẇ = sat(τ_c) − C ν − D ν − g − ζ_a, F_r = −ζ_a; then
    d(F_r − f_l)/dt = −k1 (F_r − f_l) − ḟ_l: exponential convergence at rate k1 [1/s].
    """

    float32_sampled: ClassVar[bool] = True  # measured: docs/precision.md

    k1: Any = param(5.0, units="1/s", doc="convergence rate", gt=0, tune=True)

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"w": veh.M_mul(sig_.nu)}

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return -self.k1 * (st["w"] - veh.M_mul(sig_.nu))

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        zeta_a = self.k1 * (st["w"] - veh.M_mul(sig_.nu))
        return {"w": tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) - zeta_a}
