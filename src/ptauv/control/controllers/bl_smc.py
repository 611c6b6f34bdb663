"""Boundary-layer sliding-mode controller (a baseline)."""

from __future__ import annotations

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
from ..signals import Signals


@register("controller", "bl_smc")
@pytree_block
class BoundaryLayerSMC(Controller):
    """s = ė + Λ e;  a_des = η̈_d − Λ ė − K s − k_sw · clip(s / φ, −1, 1)  (per DOF, η frame),
    mapped to the body frame by :func:`ptauv.model.plant.body_command` with the estimate F_r.

    The classical sliding-mode law with the discontinuous sign(s) replaced by a saturation of
    width φ (Slotine & Li, *Applied Nonlinear Control*, 1991, §7.2): ṡ = −K s − k_sw sat(s/φ)
    + (estimation error), so s reaches the layer |s| ≤ φ and e then decays with rate Λ. No
    settling bound (:meth:`bound` is ``None``).
    """

    lam: Any = param((1.0,) * 5, units="1/s", doc="surface slope Λ per DOF", gt=0, dof=True)
    K: Any = param((2.0,) * 5, units="1/s", doc="linear reaching gain K per DOF", ge=0, dof=True)
    k_sw: Any = param((0.5,) * 5, units=("m/s²", "m/s²", "m/s²", "rad/s²", "rad/s²"),
                      doc="switching gain k_sw per DOF", ge=0, dof=True)
    phi: Any = param((0.05,) * 5, units=frames.NU_UNITS,
                     doc="boundary-layer width φ per DOF", gt=0, dof=True)

    logged: ClassVar[dict[str, Logged]] = {
        "s": Logged("sliding variable s", frames.NU),
    }

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        s = sig.deta_e + self.lam * sig.eta_e
        a_des = (sig.ddeta_d - self.lam * sig.deta_e - self.K * s
                 - self.k_sw * jnp.clip(s / self.phi, -1.0, 1.0))
        return body_command(vehicle, sig.tr, sig.nu, a_des, F_r), {"s": s}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def scaled(self, c: float) -> BoundaryLayerSMC:
        """Bandwidth scaled by ``c`` (time compressed by c; docs/compare.md): Λ·c, K·c,
        k_sw·c² (an acceleration), φ·c (s scales like ė)."""
        return BoundaryLayerSMC(lam=np.asarray(self.lam) * c, K=np.asarray(self.K) * c,
                                k_sw=np.asarray(self.k_sw) * c**2, phi=np.asarray(self.phi) * c)
