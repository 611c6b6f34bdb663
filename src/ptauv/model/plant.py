"""The plant, for any vehicle (SPEC sections 1 and 13): kinematics η̇ = J(η)ν, kinetics
M ν̇ + C(ν)ν + D(ν)ν + g(η) = τ and the η-frame helpers every controller and observer uses.

The kinematic functions take the attitude's sin/cos (:func:`trig`): a 5-DOF
:class:`~ptauv.model.auv5.Trig` (θ, ψ) or a 6-DOF :class:`~ptauv.model.rigid_body.Trig6`
(φ, θ, ψ), and dispatch on it; the kinetic ones take the vehicle block (its ``M_mul``,
``M_inv_mul``, ``nominal_forces``). Forces and moments τ are body frame; η-frame vectors are in
the vehicle's DOF order. Every function is pure JAX; ``jax.vmap`` batches it. The ``*_matrix``
functions build full matrices for tests and users.
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from jax import Array

from . import auv5, rigid_body
from .auv5 import Trig
from .rigid_body import Trig6

__all__ = ["Trig", "Trig6", "trig", "J_mul", "J_inv_mul", "J_T_mul", "J_dot_mul", "J_matrix",
           "J_inv_matrix", "J_dot_matrix", "coriolis", "coriolis_matrix", "damping",
           "restoring", "nominal_forces", "nu_dot", "eta_dot", "kinetic_energy",
           "potential_energy", "M_eta_inv_mul", "M_eta_mul", "eta_accel", "body_command",
           "eta_frame_matrices", "reference_feedforward", "tracking_error_rate"]


def trig(eta: Array) -> Trig | Trig6:
    """sin/cos of the attitude of η: :class:`Trig` (θ, ψ) for 5 components, :class:`Trig6`
    (φ, θ, ψ) for 6."""
    return rigid_body.trig6(eta) if eta.shape[-1] == 6 else auv5.trig(eta)


# ---------------------------------------------------------------------------------------------
# kinematics η̇ = J(η) ν
# ---------------------------------------------------------------------------------------------
def J_mul(tr: Trig | Trig6, x: Array) -> Array:
    """J(η) x: body-frame vector → η-frame (NED) vector."""
    return rigid_body.J6_mul(tr, x) if isinstance(tr, Trig6) else auv5.J_mul(tr, x)


def J_inv_mul(tr: Trig | Trig6, x: Array) -> Array:
    """J(η)⁻¹ x: η-frame vector → body frame."""
    return rigid_body.J6_inv_mul(tr, x) if isinstance(tr, Trig6) else auv5.J_inv_mul(tr, x)


def J_T_mul(tr: Trig | Trig6, x: Array) -> Array:
    """J(η)ᵀ x."""
    return rigid_body.J6_T_mul(tr, x) if isinstance(tr, Trig6) else auv5.J_T_mul(tr, x)


def J_dot_mul(tr: Trig | Trig6, nu: Array, x: Array) -> Array:
    """J̇(η, η̇) x with η̇ = J(η)ν (5-DOF: (∂J/∂θ)θ̇ + (∂J/∂ψ)ψ̇, including d(1/cos θ)/dθ; 6-DOF:
    [R S(ω) x₁; Ṫ x₂]). The paper's J̇ = J S(η̇) is false for this J."""
    return (rigid_body.J6_dot_mul(tr, nu, x) if isinstance(tr, Trig6)
            else auv5.J_dot_mul(tr, nu, x))


def _columns(f: Any, n: int) -> Array:
    return jnp.stack([f(e) for e in jnp.eye(n)], axis=1)


def J_matrix(eta: Array) -> Array:
    """The full kinematic matrix J(η) (5×5 or 6×6)."""
    tr = trig(eta)
    return _columns(lambda e: J_mul(tr, e), eta.shape[-1])


def J_inv_matrix(eta: Array) -> Array:
    """The full J(η)⁻¹ (closed form)."""
    tr = trig(eta)
    return _columns(lambda e: J_inv_mul(tr, e), eta.shape[-1])


def J_dot_matrix(eta: Array, nu: Array) -> Array:
    """The full J̇ along the motion η̇ = J(η) ν."""
    tr = trig(eta)
    return _columns(lambda e: J_dot_mul(tr, nu, e), eta.shape[-1])


# ---------------------------------------------------------------------------------------------
# kinetics M ν̇ + C(ν) ν + D(ν) ν + g(η) = τ
# ---------------------------------------------------------------------------------------------
def coriolis(p: Any, nu: Array) -> Array:
    """C(ν) ν [N, N·m] (body frame)."""
    return p.coriolis(nu)


def coriolis_matrix(p: Any, nu: Array) -> Array:
    """The skew-symmetric C(ν) with C(ν) ν = :func:`coriolis` (ν)."""
    return p.coriolis_matrix(nu)


def damping(p: Any, nu: Array) -> Array:
    """The 5-DOF vehicle's diagonal of D(ν) (non-negative); for a 6-DOF body, D(ν)ν is
    ``p.damping(nu)``."""
    return auv5.damping(p, nu)


def restoring(p: Any, tr: Trig | Trig6) -> Array:
    """g(η) [N, N·m] (body frame)."""
    return p.restoring(tr)


def nominal_forces(p: Any, tr: Trig | Trig6, nu: Array) -> Array:
    """C(ν)ν + D(ν)ν + g(η): the known body-frame forces the input must overcome."""
    return p.nominal_forces(tr, nu)


def nu_dot(p: Any, eta: Array, nu: Array, tau: Array, tr: Trig | Trig6 | None = None) -> Array:
    """ν̇ = M⁻¹ (τ − C(ν)ν − D(ν)ν − g(η)) for the applied body-frame input τ."""
    tr = trig(eta) if tr is None else tr
    return p.M_inv_mul(tau - nominal_forces(p, tr, nu))


def eta_dot(eta: Array, nu: Array, tr: Trig | Trig6 | None = None) -> Array:
    """η̇ = J(η) ν."""
    tr = trig(eta) if tr is None else tr
    return J_mul(tr, nu)


def kinetic_energy(p: Any, nu: Array) -> Array:
    """½ νᵀ M ν [J] (M includes added mass)."""
    return p.kinetic_energy(nu)


def potential_energy(p: Any, eta: Array) -> Array:
    """The restoring potential U(η) [J], defined by dU/dt = νᵀ g(η), so the total energy
    E = ½νᵀMν + U obeys Ė = −νᵀ D(ν) ν + νᵀ τ (C is skew-symmetric)."""
    return p.potential_energy(eta)


# ---------------------------------------------------------------------------------------------
# η-frame form (SPEC section 1): M_η η̈ + C_η η̇ + D_η η̇ + g = τ_body exactly
# ---------------------------------------------------------------------------------------------
def M_eta_inv_mul(p: Any, tr: Trig | Trig6, x: Array) -> Array:
    """M_η⁻¹ x = J M⁻¹ x: a body-frame force → η-frame acceleration."""
    return J_mul(tr, p.M_inv_mul(x))


def M_eta_mul(p: Any, tr: Trig | Trig6, x: Array) -> Array:
    """M_η x = M J⁻¹ x: an η-frame acceleration → body-frame force."""
    return p.M_mul(J_inv_mul(tr, x))


def eta_accel(p: Any, tr: Trig | Trig6, nu: Array, tau: Array) -> Array:
    """η̈ = J ν̇ + J̇ ν for the applied body-frame input τ."""
    nud = p.M_inv_mul(tau - nominal_forces(p, tr, nu))
    return J_mul(tr, nud) + J_dot_mul(tr, nu, nu)


def body_command(p: Any, tr: Trig | Trig6, nu: Array, a_des: Array, F_r: Array) -> Array:
    """The one map from a desired η̈ to a body-frame command (SPEC section 7).

    τ_c = M J⁻¹ (a_des − J̇ ν) + C ν + D ν + g − F_r, so that with τ_act = τ_c + f_l and
    F_r = f_l the closed loop has η̈ = a_des exactly.
    """
    return (M_eta_mul(p, tr, a_des - J_dot_mul(tr, nu, nu)) + nominal_forces(p, tr, nu) - F_r)


def reference_feedforward(p: Any, reference: tuple[Array, Array, Array],
                          F_r: Array | float = 0.0) -> Array:
    """The body-frame input τ_ff [N, N·m] that makes the reference (η_d, η̇_d, η̈_d) an exact
    solution of model ``p``'s motion, less the disturbance estimate F_r: :func:`body_command`
    at the reference's own state (η_d, ν_d = J(η_d)⁻¹ η̇_d) with a_des = η̈_d — the inverse
    dynamics along the reference, independent of the measured state."""
    eta_d, deta_d, ddeta_d = reference
    tr = trig(eta_d)
    return body_command(p, tr, J_inv_mul(tr, deta_d), ddeta_d, F_r)


def tracking_error_rate(p: Any, reference: tuple[Array, Array, Array], x_e: Array,
                        dtau: Array) -> Array:
    """d/dt [e; ė] of the tracking error e = η − η_d, ė = J(η)ν − η̇_d (η frame) of model ``p``
    driven by τ = :func:`reference_feedforward` + δτ (body frame [N, N·m]; no disturbance, no
    actuator limits), at the reference sample (η_d, η̇_d, η̈_d). It is 0 at [e; ė] = 0, δτ = 0,
    so its Jacobians there are the error dynamics linearised along the reference (a moving
    reference is no equilibrium of [η, ν], but it is one of the error)."""
    eta_d, deta_d, ddeta_d = reference
    n = eta_d.shape[-1]
    e, de = x_e[:n], x_e[n:]
    tr = trig(eta_d + e)
    nu = J_inv_mul(tr, deta_d + de)
    nud = p.M_inv_mul(reference_feedforward(p, reference) + dtau - nominal_forces(p, tr, nu))
    return jnp.concatenate([de, J_mul(tr, nud) + J_dot_mul(tr, nu, nu) - ddeta_d])


def eta_frame_matrices(p: Any, eta: Array, nu: Array) -> tuple[Array, Array, Array]:
    """(M_η, C_η, D_η) as full matrices: M J⁻¹, (C − M J⁻¹ J̇) J⁻¹, D J⁻¹."""
    Jinv = J_inv_matrix(eta)
    Jd = J_dot_matrix(eta, nu)
    M = _columns(p.M_mul, eta.shape[-1])
    C = p.coriolis_matrix(nu)
    D = p.damping_matrix(nu)
    return M @ Jinv, (C - M @ Jinv @ Jd) @ Jinv, D @ Jinv
