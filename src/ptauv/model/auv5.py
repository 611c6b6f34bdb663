"""The paper's 5-DOF vehicle equations (SPEC section 1): kinematics J(η), J⁻¹, Jᵀ, J̇ component by
component (J is sparse), and C(ν)ν, D(ν), g(η) for :class:`~ptauv.model.params.VehicleParams`.

η = [x, y, z, θ, ψ] is the NED position [m] and pitch/yaw [rad]; ν = [u, v, w, q, r] holds
body-frame linear [m/s] and angular [rad/s] velocities; forces τ are body frame
[N, N, N, N·m, N·m]. :mod:`ptauv.model.plant` is the vehicle-generic API over these and the
6-DOF rigid body's (:mod:`ptauv.model.rigid_body`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp
from jax import Array

from . import trig as _trig


class Trig(NamedTuple):
    """sin/cos of pitch θ and yaw ψ, computed once per evaluation and shared."""

    sth: Array
    cth: Array
    sps: Array
    cps: Array


def trig(eta: Array) -> Trig:
    """Return :class:`Trig` for η (only θ = η[3] and ψ = η[4] are used)."""
    (sth, cth), (sps, cps) = _trig.sincos(eta[3]), _trig.sincos(eta[4])
    return Trig(sth, cth, sps, cps)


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


def _Rt_rows(tr: Trig, x: Array) -> list[Array]:
    """The three rows of Rᵀ(θ, ψ) x[:3] (NED → body), the block J⁻¹ and Jᵀ share."""
    sth, cth, sps, cps = tr
    a, b, c = x[0], x[1], x[2]
    return [cps * cth * a + sps * cth * b - sth * c,
            -sps * a + cps * b,
            cps * sth * a + sps * sth * b + cth * c]


def J_inv_mul(tr: Trig, x: Array) -> Array:
    """J(η)⁻¹ x = blockdiag(Rᵀ, diag(1, cos θ)) x: η-frame vector → body frame."""
    return jnp.stack([*_Rt_rows(tr, x), x[3], tr[1] * x[4]])


def J_T_mul(tr: Trig, x: Array) -> Array:
    """J(η)ᵀ x = blockdiag(Rᵀ, diag(1, 1/cos θ)) x."""
    return jnp.stack([*_Rt_rows(tr, x), x[3], x[4] / tr[1]])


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


def coriolis(p: Any, nu: Array) -> Array:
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


def coriolis_matrix(p: Any, nu: Array) -> Array:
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


def damping(p: Any, nu: Array) -> Array:
    """Diagonal of D(ν) = −diag(X_u + X_|u|u |u|, …) [kg/s, …, kg·m²/s]; non-negative."""
    a = jnp.abs(nu)
    return jnp.stack([
        -p.X_u - p.X_uu * a[0],
        -p.Y_v - p.Y_vv * a[1],
        -p.Z_w - p.Z_ww * a[2],
        -p.M_q - p.M_qq * a[3],
        -p.N_r - p.N_rr * a[4],
    ])


def restoring(p: Any, tr: Trig) -> Array:
    """g(η) = [(W−B) sin θ, 0, −(W−B) cos θ, −z_B B sin θ, 0] [N, N, N, N·m, N·m]."""
    wb = p.W - p.B
    z = jnp.zeros_like(tr.sth)
    return jnp.stack([wb * tr.sth, z, -wb * tr.cth, -p.z_B * p.B * tr.sth, z])


def potential_energy(p: Any, eta: Array) -> Array:
    """Restoring potential U(η) = z_B B cos θ − (W − B) z [J], defined by dU/dt = νᵀ g(η).

    So the total energy E = ½νᵀMν + U obeys Ė = −νᵀ D(ν) ν + νᵀ τ (C is skew-symmetric).
    """
    return p.z_B * p.B * _trig.cos(eta[3]) - (p.W - p.B) * eta[2]
