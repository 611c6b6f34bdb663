"""Super-twisting sliding-mode controller (Levant 1993; a baseline)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax import Array

from ... import frames
from ...blocks import param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import body_command
from ...registry import register
from ..base import Controller, Logged
from ..pt import sig
from ..signals import Signals

_L = 2.0  # m/s³: the perturbation-rate bound the default gains are set for


@register("controller", "stsmc")
@pytree_block
class SuperTwistingSMC(Controller):
    """Super-twisting algorithm (A. Levant, "Sliding order and sliding accuracy in sliding mode
    control", Int. J. Control 58(6), 1993) on s = ė + Λ e, per DOF in the η frame:

    a_des = η̈_d − Λ ė − k1 sig^{1/2}(s) + v,   v̇ = −k2 sign(s)   (v: the controller's state),

    mapped to the body frame by :func:`ptauv.model.plant.body_command` with the estimate F_r.
    Then ṡ = −k1 sig^{1/2}(s) + v + δ(t) with δ the estimation error: s = ṡ = 0 in finite time
    for |δ̇| ≤ L with suitable gains, and τ_c is continuous (the discontinuity is integrated).
    Default gains: Levant's classical choice k1 = 1.5 √L, k2 = 1.1 L for L = 2 m/s³. (The issue
    names Moreno & Osorio 2012 for the gains; their strict-Lyapunov conditions were not checked
    against the paper here — see ``docs/controllers.md``.) No settling bound independent of the
    initial state (:meth:`bound` is ``None``).
    """

    lam: Any = param((1.0,) * 5, units="1/s", doc="surface slope Λ per DOF", gt=0, dof=True)
    k1: Any = param((1.5 * math.sqrt(_L),) * 5, doc="gain k1 of sig^{1/2}(s) (units √(m/s³))",
                    ge=0, dof=True)
    k2: Any = param((1.1 * _L,) * 5, units=("m/s³", "m/s³", "m/s³", "rad/s³", "rad/s³"),
                    doc="gain k2 of the integrated sign(s)", ge=0, dof=True)

    logged: ClassVar[dict[str, Logged]] = {
        "s": Logged("sliding variable s", frames.NU),
        "v": Logged("super-twisting integral term v", "m/s², m/s², m/s², rad/s², rad/s²"),
    }

    def init_state(self, sig_: Signals, vehicle: VehicleParams) -> dict[str, Array]:
        return {"v": jnp.zeros_like(sig_.eta)}

    def _s(self, sig_: Signals) -> Array:
        return sig_.deta_e + self.lam * sig_.eta_e

    def command(self, state: dict[str, Array], sig_: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        s = self._s(sig_)
        a_des = sig_.ddeta_d - self.lam * sig_.deta_e - self.k1 * sig(s, 0.5) + state["v"]
        return body_command(vehicle, sig_.tr, sig_.nu, a_des, F_r), {"s": s, "v": state["v"]}

    def state_derivative(self, state: dict[str, Array], sig_: Signals, vehicle: VehicleParams,
                         tau_c: Array, tau_sat: Array, F_r: Array,
                         outputs: dict[str, Array]) -> dict[str, Array]:
        return {"v": -self.k2 * jnp.sign(outputs["s"])}

    def scaled(self, c: float) -> SuperTwistingSMC:
        """Bandwidth scaled by ``c`` (time compressed by c, so s = ė + Λe scales by c;
        docs/compare.md): Λ·c, k1·c^1.5 (k1 √s is an acceleration), k2·c³."""
        return SuperTwistingSMC(lam=np.asarray(self.lam) * c, k1=np.asarray(self.k1) * c**1.5,
                                k2=np.asarray(self.k2) * c**3)
