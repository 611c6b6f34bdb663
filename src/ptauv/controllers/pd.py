"""Computed-torque PD controller: a simple, non-predefined-time baseline."""

from __future__ import annotations

from typing import Any, ClassVar

from jax import Array

from .._pytree import check, pytree_dataclass, to_plain
from ..params import VehicleParams
from ..plant import body_command
from ..signals import Signals


@pytree_dataclass
class ComputedTorquePD:
    """a_des = η̈_d − k_d ⊙ η̇_e − k_p ⊙ η_e, mapped to the body frame by
    :func:`ptauv.plant.body_command` (feedback linearisation with the estimate F_r).

    Gains per DOF: ``kp`` [1/s²], ``kd`` [1/s] (≥ 0). With F_r = f_l and no saturation each
    DOF's error obeys η̈_e + k_d η̇_e + k_p η_e = 0.
    """

    kp: Any = (4.0, 4.0, 4.0, 4.0, 4.0)
    kd: Any = (4.0, 4.0, 4.0, 4.0, 4.0)

    name: ClassVar[str] = "pd"
    affine_in_estimate: ClassVar[bool] = True
    _vector_fields: ClassVar[dict[str, int]] = {"kp": 5, "kd": 5}

    def _validate(self) -> None:
        check("kp", self.kp, lambda v: v >= 0, "kp ≥ 0")
        check("kd", self.kd, lambda v: v >= 0, "kd ≥ 0")

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        a_des = sig.ddeta_d - self.kd * sig.deta_e - self.kp * sig.eta_e
        return body_command(vehicle, sig.tr, sig.nu, a_des, F_r), {}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)
