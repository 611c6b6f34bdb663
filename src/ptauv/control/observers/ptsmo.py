"""Predefined-time sliding-mode observer on the momentum (SPEC 6.3, ours)."""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from jax import Array

from ...blocks import param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import nominal_forces
from ...registry import register
from ..base import Observer
from ..pt import pt_term, switch
from ..signals import Signals


@register("observer", "ptsmo")
@pytree_block
class PTSMObserver(Observer):
    """Predefined-time sliding-mode observer on the momentum p = M ν — implementable, the
    recommended default outside the paper reproduction.

    e = p − p̂, p̂̇ = sat(τ_c) − C ν − D ν − g + v,
    v = k_o e + PT_{T_o}(e; p_o, 5^{p_o/2}) + L_o sign(e), T_lp Ḟ_r = v − F_r.
    Then ė = f_l − v: e reaches its chattering band before T_o (for L_o > sup|f_l|) and the
    low-pass filter (time constant T_lp [s]) extracts F_r ≈ f_l from the switching v.
    States: p̂ (p̂(0) = M ν(0)) and F_r (0).
    """

    k_o: Any = param(5.0, units="1/s", doc="linear gain", ge=0, tune=True)
    p_o: Any = param(0.5, doc="exponent", gt=0, lt=1, tune=True)
    T_o: Any = param(1.0, units="s", doc="predefined time of the momentum error", gt=0,
                  tune=True)
    L_o: Any = param(40.0, units="N", doc="switching gain (should exceed sup|f_l|): one for "
                     "every DOF, or one per DOF", ge=0, tune=True, dof=True, scalar_ok=True)
    T_lp: Any = param(0.05, units="s", doc="low-pass time constant", gt=0)

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"p_hat": veh.M_mul(sig_.nu), "F_r": jnp.zeros_like(sig_.nu)}

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return st["F_r"]

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        e = veh.M_mul(sig_.nu) - st["p_hat"]
        c = 5.0 ** (self.p_o / 2.0)
        # the switching term's sign, discretised implicitly over the step (pt.switch): a
        # held or stage-wise sign(e) has spurious fixed points picked by rounding
        v = (self.k_o * e + pt_term(e, self.T_o, self.p_o, c)
             + self.L_o * switch(e, sig_.dt * self.L_o))
        return {"p_hat": tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) + v,
                "F_r": (v - st["F_r"]) / self.T_lp}
