"""The controller's model of the vehicle (``[controller_model]``): percentage errors on the
hydrodynamic coefficients the model-based controllers and observers use.

The plant always integrates the true :class:`~ptauv.model.params.VehicleParams`; with a
``controller_model`` the controller and the observer compute with :meth:`ModelMismatch.apply` of
it instead. The difference enters the lumped disturbance the observer must reconstruct: with
the controller's model (M_c, n_c = C_c ν + D_c ν + g_c) the body-frame equation reads
M_c ν̇ + n_c = sat(τ_c) + f_l,c, so the observer's target is
f_l,c = M_c ν̇ + n_c − sat(τ_c) (logged as ``f_l``), where ν̇ is the true acceleration.
"""

from __future__ import annotations

from typing import Any

from jax import Array

from ..blocks import param, pytree_block, to_plain

_PCT = dict(units="%", gt=-100, le=1000, sample=True, why="a model coefficient keeps its sign: "
            "the error is more than −100 %")


@pytree_block
class ModelMismatch:
    """Relative errors [%] of the controller's model: each coefficient c becomes
    c · (1 + error/100). Order: surge, sway, heave, pitch, yaw."""

    added_mass: Any = param((0.0,) * 5, doc="error on X_u̇, Y_v̇, Z_ẇ, M_q̇, N_ṙ", **_PCT, dof=True)
    linear_damping: Any = param((0.0,) * 5, doc="error on X_u, Y_v, Z_w, M_q, N_r", **_PCT,
                                dof=True)
    quadratic_damping: Any = param((0.0,) * 5, doc="error on X_|u|u, Y_|v|v, Z_|w|w, M_|q|q, "
                                   "N_|r|r", **_PCT, dof=True)
    z_B: Any = param(0.0, doc="error on the buoyancy-centre offset z_B", **_PCT)

    study_table = "controller_model"
    """The sweeps' table of these errors (``[sample.controller_model]``)."""

    def apply(self, v: Any) -> Any:
        """The controller's model of the vehicle ``v`` (:meth:`~ptauv.model.vehicle.Vehicle.
        with_model_error`)."""
        return v.with_model_error(self)

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


def model_lumped_disturbance(model: Any, tr: Any, nu: Array, nu_dot: Array,
                             tau_sat: Array) -> Array:
    """f_l,c = M_c ν̇ + C_c ν + D_c ν + g_c − sat(τ_c): what an observer using ``model`` must
    reconstruct, for the true body-frame acceleration ``nu_dot`` [N, N·m]."""
    return model.M_mul(nu_dot) + model.nominal_forces(tr, nu) - tau_sat
