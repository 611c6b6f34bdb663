"""Computed-torque PD controller: a simple, non-predefined-time baseline."""

from __future__ import annotations

from typing import Any

import numpy as np
from jax import Array

from ...blocks import param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import body_command
from ...registry import register
from ..base import Controller
from ..signals import Signals


@register("controller", "pd")
@pytree_block
class ComputedTorquePD(Controller):
    """a_des = η̈_d − k_d ⊙ η̇_e − k_p ⊙ η_e, mapped to the body frame by
    :func:`ptauv.model.plant.body_command` (feedback linearisation with the estimate F_r).

    With F_r = f_l and no saturation each DOF's error obeys η̈_e + k_d η̇_e + k_p η_e = 0. It has
    no predefined settling bound (:meth:`bound` is ``None``).
    """

    kp: Any = param((4.0,) * 5, units="1/s²", doc="proportional gain per DOF", ge=0, dof=True)
    kd: Any = param((4.0,) * 5, units="1/s", doc="derivative gain per DOF", ge=0, dof=True)

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        a_des = sig.ddeta_d - self.kd * sig.deta_e - self.kp * sig.eta_e
        return body_command(vehicle, sig.tr, sig.nu, a_des, F_r), {}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def scaled(self, c: float) -> ComputedTorquePD:
        """Bandwidth scaled by ``c`` (docs/compare.md): K_p·c², K_d·c."""
        return ComputedTorquePD(kp=np.asarray(self.kp) * c**2, kd=np.asarray(self.kd) * c)
