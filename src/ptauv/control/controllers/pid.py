"""PID computed-torque controller with back-calculation anti-windup (a baseline)."""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax import Array

from ...blocks import param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import M_eta_inv_mul, body_command
from ...registry import register
from ..base import Controller, Logged
from ..signals import Signals

_LAM = 1.5  # rad/s: the default gains place a triple pole at −1.5 per DOF


@register("controller", "pid")
@pytree_block
class ComputedTorquePID(Controller):
    """a_des = η̈_d − K_d ė − K_p e − K_i z with e = η_e, ė = η̇_e (η frame) and z = ∫e, mapped to
    the body frame by :func:`ptauv.model.plant.body_command` with the estimate F_r.

    Anti-windup by back-calculation on the η-frame acceleration deficit
    Δ = M_η⁻¹ (sat(τ_c) − τ_c) = J M⁻¹ (sat(τ_c) − τ_c):  ż = e − Δ / (K_i T_t)
    (Åström & Hägglund, *Advanced PID Control*, 2006, §3.5: the integrator is driven back by the
    difference between the applied and the computed input, with tracking time T_t). The deficit
    is taken in the η frame because J rotates x, y and z: a body-frame deficit in one thruster
    axis is not one η-frame integrator's. Without saturation Δ = 0 and each DOF obeys
    e⃛ + K_d ë + K_p ė + K_i e = 0 (F_r = f_l). The default gains place a triple pole at
    −1.5 rad/s: K_d = 3λ, K_p = 3λ², K_i = λ³. No settling bound (:meth:`bound` is ``None``).
    """

    kp: Any = param((3 * _LAM**2,) * 5, units="1/s²", doc="proportional gain K_p per DOF", ge=0,
                    dof=True)
    kd: Any = param((3 * _LAM,) * 5, units="1/s", doc="derivative gain K_d per DOF", ge=0, dof=True)
    ki: Any = param((_LAM**3,) * 5, units="1/s³", doc="integral gain K_i per DOF", ge=0, dof=True)
    T_t: Any = param(1.0, units="s", doc="anti-windup tracking time T_t", gt=0)

    logged: ClassVar[dict[str, Logged]] = {
        "z": Logged("integral of the tracking error", "m·s, m·s, m·s, rad·s, rad·s"),
    }

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> dict[str, Array]:
        return {"z": jnp.zeros_like(sig.eta)}

    def command(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        a_des = sig.ddeta_d - self.kd * sig.deta_e - self.kp * sig.eta_e - self.ki * state["z"]
        return body_command(vehicle, sig.tr, sig.nu, a_des, F_r), {"z": state["z"]}

    def state_derivative(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                         tau_c: Array, tau_sat: Array, F_r: Array,
                         outputs: dict[str, Array]) -> dict[str, Array]:
        deficit = M_eta_inv_mul(vehicle, sig.tr, tau_sat - tau_c)
        ki = jnp.asarray(self.ki)
        gain = jnp.where(ki > 0, 1.0 / (jnp.where(ki > 0, ki, 1.0) * self.T_t), 0.0)
        return {"z": sig.eta_e - gain * deficit}

    def scaled(self, c: float) -> ComputedTorquePID:
        """Bandwidth scaled by ``c`` (docs/compare.md): K_p·c², K_d·c, K_i·c³, T_t/c."""
        return ComputedTorquePID(kp=np.asarray(self.kp) * c**2, kd=np.asarray(self.kd) * c,
                                 ki=np.asarray(self.ki) * c**3, T_t=float(self.T_t) / c)
