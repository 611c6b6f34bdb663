"""5-DOF AUV plant (SPEC section 1): kinematics, kinetics and the η-frame helpers.

Frames and order: η = [x, y, z, θ, ψ] is the NED position [m] and pitch/yaw [rad];
ν = [u, v, w, q, r] holds body-frame linear [m/s] and angular [rad/s] velocities.
Forces and moments τ are body frame [N, N, N, N·m, N·m].

Every function here is pure JAX and works on a single vehicle (5-vectors); ``jax.vmap`` batches
it. The ``*_mul`` functions apply J, J⁻¹, Jᵀ and J̇ component by component (J is sparse), which is
what the closed loop uses; the ``*_matrix`` functions build the full matrices for tests and users.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax import Array

from .params import VehicleParams


class Trig(NamedTuple):
    """sin/cos of pitch θ and yaw ψ, computed once per evaluation and shared."""

    sth: Array
    cth: Array
    sps: Array
    cps: Array


def trig(eta: Array) -> Trig:
    """Return :class:`Trig` for η (only θ = η[3] and ψ = η[4] are used)."""
    return Trig(jnp.sin(eta[3]), jnp.cos(eta[3]), jnp.sin(eta[4]), jnp.cos(eta[4]))


# ---------------------------------------------------------------------------------------------
# Kinematics η̇ = J(η) ν
# ---------------------------------------------------------------------------------------------
def J_mul(tr: Trig, x: Array) -> Array:
    """J(η) x: body-frame vector → η-frame (NED) vector."""
    sth, cth, sps, cps = tr
    a, b, c, q, r = x[0], x[1], x[2], x[3], x[4]
    return jnp.stack([
        cps * cth * a - sps * b + cps * sth * c,
        sps * cth * a + cps * b + sps * sth * c,
        -sth * a + cth * c,
        q,
        r / cth,
    ])


def J_inv_mul(tr: Trig, x: Array) -> Array:
    """J(η)⁻¹ x = blockdiag(Rᵀ, diag(1, cos θ)) x: η-frame vector → body frame."""
    sth, cth, sps, cps = tr
    a, b, c = x[0], x[1], x[2]
    return jnp.stack([
        cps * cth * a + sps * cth * b - sth * c,
        -sps * a + cps * b,
        cps * sth * a + sps * sth * b + cth * c,
        x[3],
        cth * x[4],
    ])


def J_T_mul(tr: Trig, x: Array) -> Array:
    """J(η)ᵀ x."""
    sth, cth, sps, cps = tr
    a, b, c = x[0], x[1], x[2]
    return jnp.stack([
        cps * cth * a + sps * cth * b - sth * c,
        -sps * a + cps * b,
        cps * sth * a + sps * sth * b + cth * c,
        x[3],
        x[4] / cth,
    ])


def J_dot_mul(tr: Trig, nu: Array, x: Array) -> Array:
    """J̇(η, η̇) x with η̇ = J(η) ν, i.e. (∂J/∂θ) θ̇ x + (∂J/∂ψ) ψ̇ x (θ̇ = q, ψ̇ = r / cos θ).

    Includes d(1/cos θ)/dθ = sin θ / cos² θ in the yaw row. (The paper's J̇ = J S(η̇) is false
    for this J.)
    """
    sth, cth, sps, cps = tr
    q = nu[3]
    psid = nu[4] / cth
    a, b, c = x[0], x[1], x[2]
    t = -sth * a + cth * c  # shared term of ∂R/∂θ rows 1-2
    dth = jnp.stack([cps * t, sps * t, -cth * a - sth * c])
    dps = jnp.stack([
        -sps * cth * a - cps * b - sps * sth * c,
        cps * cth * a - sps * b + cps * sth * c,
        jnp.zeros_like(a),
    ])
    lin = q * dth + psid * dps
    return jnp.stack([lin[0], lin[1], lin[2], jnp.zeros_like(a), sth / (cth * cth) * q * x[4]])


def J_matrix(eta: Array) -> Array:
    """Full 5×5 kinematic matrix J(η) (paper eq 2)."""
    tr = trig(eta)
    return jnp.stack([J_mul(tr, e) for e in jnp.eye(5)], axis=1)


def J_inv_matrix(eta: Array) -> Array:
    """Full 5×5 J(η)⁻¹ (closed form)."""
    tr = trig(eta)
    return jnp.stack([J_inv_mul(tr, e) for e in jnp.eye(5)], axis=1)


def J_dot_matrix(eta: Array, nu: Array) -> Array:
    """Full 5×5 J̇ along the motion η̇ = J(η) ν."""
    tr = trig(eta)
    return jnp.stack([J_dot_mul(tr, nu, e) for e in jnp.eye(5)], axis=1)


# ---------------------------------------------------------------------------------------------
# Kinetics M ν̇ + C(ν) ν + D(ν) ν + g(η) = τ
# ---------------------------------------------------------------------------------------------
def coriolis(p: VehicleParams, nu: Array) -> Array:
    """C(ν) ν [N, N, N, N·m, N·m] (paper eq 3 with row 5's dropped zero restored)."""
    m1, m2, m3 = p.m - p.X_udot, p.m - p.Y_vdot, p.m - p.Z_wdot
    u, v, w, q, r = nu[0], nu[1], nu[2], nu[3], nu[4]
    return jnp.stack([
        m3 * w * q - m2 * v * r,
        m1 * u * r,
        -m1 * u * q,
        (m1 - m3) * u * w,
        (m2 - m1) * u * v,
    ])


def coriolis_matrix(p: VehicleParams, nu: Array) -> Array:
    """Skew-symmetric C(ν) with C(ν) ν = :func:`coriolis` (ν)."""
    m1, m2, m3 = p.m - p.X_udot, p.m - p.Y_vdot, p.m - p.Z_wdot
    u, v, w = nu[0], nu[1], nu[2]
    z = jnp.zeros_like(u)
    return jnp.array([
        [z, z, z, m3 * w, -m2 * v],
        [z, z, z, z, m1 * u],
        [z, z, z, -m1 * u, z],
        [-m3 * w, z, m1 * u, z, z],
        [m2 * v, -m1 * u, z, z, z],
    ])


def damping(p: VehicleParams, nu: Array) -> Array:
    """Diagonal of D(ν) = −diag(X_u + X_|u|u |u|, …) [kg/s, …, kg·m²/s]; non-negative."""
    a = jnp.abs(nu)
    return jnp.stack([
        -p.X_u - p.X_uu * a[0],
        -p.Y_v - p.Y_vv * a[1],
        -p.Z_w - p.Z_ww * a[2],
        -p.M_q - p.M_qq * a[3],
        -p.N_r - p.N_rr * a[4],
    ])


def restoring(p: VehicleParams, tr: Trig) -> Array:
    """g(η) = [(W−B) sin θ, 0, −(W−B) cos θ, −z_B B sin θ, 0] [N, N, N, N·m, N·m]."""
    wb = p.W - p.B
    z = jnp.zeros_like(tr.sth)
    return jnp.stack([wb * tr.sth, z, -wb * tr.cth, -p.z_B * p.B * tr.sth, z])


def nominal_forces(p: VehicleParams, tr: Trig, nu: Array) -> Array:
    """C(ν)ν + D(ν)ν + g(η): the known body-frame forces the input must overcome."""
    return coriolis(p, nu) + damping(p, nu) * nu + restoring(p, tr)


def nu_dot(p: VehicleParams, eta: Array, nu: Array, tau: Array, tr: Trig | None = None) -> Array:
    """ν̇ = M⁻¹ (τ − C(ν)ν − D(ν)ν − g(η)) for the applied body-frame input τ."""
    tr = trig(eta) if tr is None else tr
    return (tau - nominal_forces(p, tr, nu)) / p.mass_vector()


def eta_dot(eta: Array, nu: Array, tr: Trig | None = None) -> Array:
    """η̇ = J(η) ν."""
    tr = trig(eta) if tr is None else tr
    return J_mul(tr, nu)


def kinetic_energy(p: VehicleParams, nu: Array) -> Array:
    """½ νᵀ M ν [J] (M includes added mass)."""
    return 0.5 * jnp.sum(p.mass_vector() * nu * nu)


def potential_energy(p: VehicleParams, eta: Array) -> Array:
    """Restoring potential U(η) = z_B B cos θ − (W − B) z [J], defined by dU/dt = νᵀ g(η).

    So the total energy E = ½νᵀMν + U obeys Ė = −νᵀ D(ν) ν + νᵀ τ (C is skew-symmetric).
    """
    return p.z_B * p.B * jnp.cos(eta[3]) - (p.W - p.B) * eta[2]


# ---------------------------------------------------------------------------------------------
# η-frame form (SPEC section 1): M_η η̈ + C_η η̇ + D_η η̇ + g = τ_body exactly
# ---------------------------------------------------------------------------------------------
def M_eta_inv_mul(p: VehicleParams, tr: Trig, x: Array) -> Array:
    """M_η⁻¹ x = J M⁻¹ x: a body-frame force → η-frame acceleration."""
    return J_mul(tr, x / p.mass_vector())


def M_eta_mul(p: VehicleParams, tr: Trig, x: Array) -> Array:
    """M_η x = M J⁻¹ x: an η-frame acceleration → body-frame force."""
    return p.mass_vector() * J_inv_mul(tr, x)


def eta_accel(p: VehicleParams, tr: Trig, nu: Array, tau: Array) -> Array:
    """η̈ = J ν̇ + J̇ ν for the applied body-frame input τ."""
    nud = (tau - nominal_forces(p, tr, nu)) / p.mass_vector()
    return J_mul(tr, nud) + J_dot_mul(tr, nu, nu)


def body_command(p: VehicleParams, tr: Trig, nu: Array, a_des: Array, F_r: Array) -> Array:
    """The one map from a desired η̈ to a body-frame command (SPEC section 7).

    τ_c = M J⁻¹ (a_des − J̇ ν) + C ν + D ν + g − F_r, so that with τ_act = τ_c + f_l and
    F_r = f_l the closed loop has η̈ = a_des exactly.
    """
    return (M_eta_mul(p, tr, a_des - J_dot_mul(tr, nu, nu)) + nominal_forces(p, tr, nu) - F_r)


def eta_frame_matrices(p: VehicleParams, eta: Array, nu: Array) -> tuple[Array, Array, Array]:
    """(M_η, C_η, D_η) as full matrices: M J⁻¹, (C − M J⁻¹ J̇) J⁻¹, D J⁻¹."""
    Jinv = J_inv_matrix(eta)
    Jd = J_dot_matrix(eta, nu)
    M = jnp.diag(p.mass_vector())
    C = coriolis_matrix(p, nu)
    D = jnp.diag(damping(p, nu))
    return M @ Jinv, (C - M @ Jinv @ Jd) @ Jinv, D @ Jinv
