"""A general 6-DOF rigid body in water (registry kind ``vehicle``, name ``rigid6``; SPEC §13,
after T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley
2021, ch. 2–3 and 6–8).

η = [x, y, z, φ, θ, ψ] (NED position [m], ZYX Euler angles [rad]), ν = [u, v, w, p, q, r] (body
[m/s, rad/s]), τ = [X, Y, Z, K, M, N] (body [N, N·m]):

- η̇ = J(η)ν, J = blockdiag(R(φ, θ, ψ), T(φ, θ)) (T singular at cos θ = 0);
- M = M_RB + M_A, M_RB = [[m I₃, −m S(r_g)], [m S(r_g), I_b]], I_b = I_g − m S(r_g)² (I_g about
  the centre of gravity), M_A symmetric (positive magnitudes: M_A = +diag(…) + couplings);
- C(ν) from M by the skew-symmetric construction (Fossen Thm 3.2): [[0, −S(a)], [−S(a), −S(b)]],
  a = M11ν1 + M12ν2, b = M21ν1 + M22ν2 — C_RB + C_A at once;
- D(ν)ν = D_l ν + diag(d_q,i |ν_i|) ν (linear matrix, diagonal quadratic magnitudes ≥ 0);
- g(η) from W = m·g, B = ρ·g·∇, r_g, r_b (Fossen's gvect).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ..blocks import ParameterError, param, pytree_block
from ..frames import BODY6_NAMES as BODY6
from ..frames import DOF6_NAMES as DOF6
from ..frames import ETA6_UNITS, FORCE6_UNITS, NU6_UNITS
from ..registry import register
from . import trig as _trig
from .vehicle import Vehicle

_UPPER = [(i, j) for i in range(6) for j in range(i + 1, 6)]
_OFF = [(i, j) for i in range(6) for j in range(6) if i != j]
_M_FIELDS = ("m", "inertia", "inertia_products", "r_g", "added_mass", "added_mass_coupling")
"""The parameters the mass matrix M = M_RB + M_A is made of."""


def _finite(vehicle: Any) -> bool:
    """Whether every quantity :meth:`RigidBody6._derived` gives is finite."""
    return all(np.all(np.isfinite(a)) for a in vehicle._derived())


def _eigenvalues(A: np.ndarray) -> np.ndarray | None:
    """The eigenvalues of A's symmetric part, or None where LAPACK cannot compute them (entries
    near the float64 range make its iteration overflow)."""
    try:
        return np.linalg.eigvalsh(0.5 * (A + A.T))
    except np.linalg.LinAlgError:
        return None


class Trig6(NamedTuple):
    """sin/cos of roll φ, pitch θ and yaw ψ, computed once per evaluation and shared."""

    sph: Array
    cph: Array
    sth: Array
    cth: Array
    sps: Array
    cps: Array


def mv(A: Array, x: Array) -> Array:
    """A x for a small matrix, as multiplies and a sum (XLA fuses them with their neighbours;
    a ``dot`` of a 3×3 or 6×6 would be a kernel of its own, ``benchmarks/RESULTS.md``)."""
    return jnp.sum(A * x[None, :], axis=1)


def trig6(eta: Array) -> Trig6:
    (sph, cph), (sth, cth), (sps, cps) = (_trig.sincos(eta[i]) for i in (3, 4, 5))
    return Trig6(sph, cph, sth, cth, sps, cps)


def rotation(tr: Trig6) -> Array:
    """R(φ, θ, ψ) = Rz(ψ) Ry(θ) Rx(φ): body → NED."""
    sph, cph, sth, cth, sps, cps = tr
    return jnp.array([
        [cps * cth, -sps * cph + cps * sth * sph, sps * sph + cps * cph * sth],
        [sps * cth, cps * cph + sph * sth * sps, -cps * sph + sth * sps * cph],
        [-sth, cth * sph, cth * cph]])


def t_matrix(tr: Trig6) -> Array:
    """T(φ, θ): body angular rates → Euler angle rates."""
    sph, cph, sth, cth, _, _ = tr
    tth = sth / cth
    z, o = jnp.zeros_like(sph), jnp.ones_like(sph)
    return jnp.array([[o, sph * tth, cph * tth], [z, cph, -sph], [z, sph / cth, cph / cth]])


def J6_mul(tr: Trig6, x: Array) -> Array:
    """J(η) x = [R x₁; T x₂]."""
    return jnp.concatenate([mv(rotation(tr), x[:3]), mv(t_matrix(tr), x[3:])])


def J6_inv_mul(tr: Trig6, x: Array) -> Array:
    """J(η)⁻¹ x = [Rᵀ x₁; T⁻¹ x₂], T⁻¹ = [[1, 0, −sθ], [0, cφ, cθ sφ], [0, −sφ, cθ cφ]]."""
    sph, cph, sth, cth, _, _ = tr
    z, o = jnp.zeros_like(sph), jnp.ones_like(sph)
    t_inv = jnp.array([[o, z, -sth], [z, cph, cth * sph], [z, -sph, cth * cph]])
    return jnp.concatenate([mv(rotation(tr).T, x[:3]), mv(t_inv, x[3:])])


def J6_T_mul(tr: Trig6, x: Array) -> Array:
    """J(η)ᵀ x = [Rᵀ x₁; Tᵀ x₂]."""
    return jnp.concatenate([mv(rotation(tr).T, x[:3]), mv(t_matrix(tr).T, x[3:])])


def J6_dot_mul(tr: Trig6, nu: Array, x: Array) -> Array:
    """J̇(η, η̇) x along η̇ = J(η)ν: [R S(ω) x₁; (∂T/∂φ φ̇ + ∂T/∂θ θ̇) x₂], ω = ν₂ (Ṙ = R S(ω)
    exactly; T does not depend on ψ)."""
    sph, cph, sth, cth, _, _ = tr
    w = nu[3:]
    dphi = w[0] + sph * sth / cth * w[1] + cph * sth / cth * w[2]
    dth = cph * w[1] - sph * w[2]
    z = jnp.zeros_like(sph)
    c2 = cth * cth
    dT_dphi = jnp.array([[z, cph * sth / cth, -sph * sth / cth], [z, -sph, -cph],
                         [z, cph / cth, -sph / cth]])
    dT_dth = jnp.array([[z, sph / c2, cph / c2], [z, z, z], [z, sph * sth / c2, cph * sth / c2]])
    return jnp.concatenate([mv(rotation(tr), jnp.cross(w, x[:3])),
                            mv(dT_dphi * dphi + dT_dth * dth, x[3:])])


def skew(a: Array) -> Array:
    """S(a), with S(a) b = a × b."""
    z = jnp.zeros_like(a[0])
    return jnp.array([[z, -a[2], a[1]], [a[2], z, -a[0]], [-a[1], a[0], z]])


_HALF_PI = np.pi / 2


def _cholesky(A: Array) -> list[list[Array]]:
    """The lower Cholesky factor of a small SPD matrix, as nested lists of scalars (unrolled)."""
    n = A.shape[-1]
    L: list[list[Any]] = [[None] * n for _ in range(n)]
    for j in range(n):
        s = A[j, j] - sum(L[j][k] * L[j][k] for k in range(j))
        L[j][j] = jnp.sqrt(s)
        for i in range(j + 1, n):
            L[i][j] = (A[i, j] - sum(L[i][k] * L[j][k] for k in range(j))) / L[j][j]
    return L


def _chol_solve(L: list[list[Array]], x: Array) -> Array:
    """(L Lᵀ)⁻¹ x by forward and back substitution (unrolled)."""
    n = len(L)
    y: list[Any] = []
    for i in range(n):
        y.append((x[i] - sum(L[i][k] * y[k] for k in range(i))) / L[i][i])
    z: list[Any] = [None] * n
    for i in reversed(range(n)):
        z[i] = (y[i] - sum(L[k][i] * z[k] for k in range(i + 1, n))) / L[i][i]
    return jnp.stack(z)


@register("vehicle", "rigid6")
@pytree_block
class RigidBody6(Vehicle):
    """A 6-DOF rigid body in water (module docstring). Positive magnitudes throughout: added
    mass M_A = +diag(added_mass) + couplings, damping D_l = diag(linear_damping) + couplings,
    quadratic damping d_q ≥ 0. Checked at load: M = M_RB + M_A symmetric positive definite, the
    symmetric part of D_l positive semidefinite."""

    m: Any = param(10.0, units="kg", doc="mass", gt=0)
    gravity: Any = param(9.81, units="m/s²", doc="gravitational acceleration (W = m·g)", gt=0)
    rho: Any = param(1000.0, units="kg/m³", doc="water density (B = ρ·g·∇)", gt=0)
    volume: Any = param(0.01, units="m³", doc="displaced volume ∇", gt=0)
    inertia: Any = param((0.5, 0.5, 0.5), units="kg·m²", doc="I_x, I_y, I_z about the centre "
                         "of gravity", gt=0)
    inertia_products: Any = param((0.0, 0.0, 0.0), units="kg·m²", doc="I_xy, I_xz, I_yz about "
                                  "the centre of gravity (the tensor has −I_xy … off its "
                                  "diagonal)")
    r_g: Any = param((0.0, 0.0, 0.0), units="m", doc="centre of gravity from the body origin "
                     "(x forward, y starboard, z down)")
    r_b: Any = param((0.0, 0.0, -0.02), units="m", doc="centre of buoyancy from the body "
                     "origin (z < 0: above)")
    added_mass: Any = param((0.0,) * 6, units=("kg", "kg", "kg", "kg·m²", "kg·m²", "kg·m²"),
                            doc="diagonal of M_A (positive magnitudes −X_u̇ … −N_ṙ)")
    added_mass_coupling: Any = param((0.0,) * 15, doc="M_A above its diagonal, row by row "
                                     "(M_A[0,1], M_A[0,2], …, M_A[4,5]); symmetric")
    linear_damping: Any = param((10.0, 10.0, 10.0, 1.0, 1.0, 1.0),
                                units=("N·s/m",) * 3 + ("N·m·s/rad",) * 3,
                                doc="diagonal of D_l (positive magnitudes −X_u … −N_r)")
    linear_damping_coupling: Any = param((0.0,) * 30, doc="D_l off its diagonal, row by row "
                                         "(D_l[0,1], …, D_l[5,4])")
    quadratic_damping: Any = param((10.0, 10.0, 10.0, 1.0, 1.0, 1.0),
                                   units=("N·s²/m²",) * 3 + ("N·m·s²/rad²",) * 3, ge=0,
                                   doc="d_q (positive magnitudes −X_|u|u … −N_|r|r)")

    dof_names = DOF6
    body_names = BODY6
    eta_units = ETA6_UNITS
    nu_units = NU6_UNITS
    force_units = FORCE6_UNITS
    pitch_index = 4

    def _validate(self) -> None:
        if np.ndim(self.m) > 0:  # a stacked batch: check every vehicle of it
            for i in range(np.shape(self.m)[0]):
                jax.tree_util.tree_map(lambda a, i=i: np.asarray(a)[i], self)._validate()
            return
        with np.errstate(all="ignore"):  # (an overflow is refused below, not warned about)
            M, D, W, B = self._derived()
            for what, value, fields in (
                    ("the mass matrix M = M_RB + M_A", M, _M_FIELDS),
                    ("the linear damping D_l", D, ("linear_damping", "linear_damping_coupling")),
                    ("the weight m·g", W, ("m", "gravity")),
                    ("the buoyancy ρ·g·∇", B, ("rho", "gravity", "volume"))):
                if not np.all(np.isfinite(value)):
                    field = self._culprit(fields, _finite)
                    raise ParameterError(field, np.asarray(getattr(self, field)),
                                         f"values for which {what} is finite",
                                         "it overflows the float64 range")
            for what, fields, matrix in (("M = M_RB + M_A", _M_FIELDS, 0),
                                         ("D_l", ("linear_damping", "linear_damping_coupling"),
                                          1)):
                if _eigenvalues(self._derived()[matrix]) is None:
                    field = self._culprit(fields, lambda t, k=matrix: _eigenvalues(
                        t._derived()[k]) is not None)
                    raise ParameterError(field, np.asarray(getattr(self, field)),
                                         f"values for which the eigenvalues of {what} can be "
                                         "computed in float64", "they overflow")
            if not np.all(_eigenvalues(M) > 0):
                raise ParameterError("added_mass", np.asarray(self.added_mass),
                                     "M = M_RB + M_A symmetric positive definite",
                                     "the inertia including added mass must be positive")
            if not np.all(_eigenvalues(D) > -1e-12):
                diag_only = np.all(np.asarray(self.linear_damping) >= 0)
                coupled = np.any(np.asarray(self.linear_damping_coupling) != 0)
                field = "linear_damping_coupling" if diag_only and coupled else "linear_damping"
                raise ParameterError(field, np.asarray(getattr(self, field)),
                                     "a linear damping D_l whose symmetric part is positive "
                                     "semidefinite", "a passive hull dissipates energy")

    def _derived(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """M, D_l, the weight and the buoyancy as concrete arrays (also when the block is built
        under a trace)."""
        with jax.ensure_compile_time_eval():
            return (np.asarray(self.M_matrix()), np.asarray(self.D_linear()),
                    np.asarray(self.weight()), np.asarray(self.buoyancy()))

    def _culprit(self, fields: tuple[str, ...], ok: Any) -> str:
        """Of ``fields``, the first whose default in place of its value makes ``ok(trial)``
        true (else the first of them): the field a refusal names. The trial is not validated
        (another field's own overflow would be raised from inside this search)."""
        import copy
        import dataclasses

        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in fields:
            trial = copy.copy(self)
            object.__setattr__(trial, name, defaults[name])
            with np.errstate(all="ignore"):
                if ok(trial):
                    return name
        return fields[0]

    # -- matrices -------------------------------------------------------------------------
    def weight(self) -> Array:
        return self.m * self.gravity

    def buoyancy(self) -> Array:
        return self.rho * self.gravity * self.volume

    def inertia_tensor(self) -> Array:
        ix, iy, iz = (jnp.asarray(self.inertia)[..., k] for k in range(3))
        ixy, ixz, iyz = (jnp.asarray(self.inertia_products)[..., k] for k in range(3))
        return jnp.array([[ix, -ixy, -ixz], [-ixy, iy, -iyz], [-ixz, -iyz, iz]])

    def M_matrix(self) -> Array:
        """M = M_RB + M_A (6×6), built entry by entry (no scatter: cheap to recompute in the
        loop, and loop-invariant there)."""
        m = jnp.asarray(self.m)
        Sg = skew(jnp.asarray(self.r_g))
        I_b = self.inertia_tensor() - m * (Sg @ Sg)
        top = jnp.concatenate([m * jnp.eye(3), -m * Sg], axis=1)
        bottom = jnp.concatenate([m * Sg, I_b], axis=1)
        return jnp.concatenate([top, bottom], axis=0) + self._added_mass_matrix()

    def _added_mass_matrix(self) -> Array:
        d, c = jnp.asarray(self.added_mass), jnp.asarray(self.added_mass_coupling)
        k = {ij: n for n, ij in enumerate(_UPPER)}
        return jnp.stack([jnp.stack([d[i] if i == j else c[k[(min(i, j), max(i, j))]]
                                     for j in range(6)]) for i in range(6)])

    def D_linear(self) -> Array:
        d, c = jnp.asarray(self.linear_damping), jnp.asarray(self.linear_damping_coupling)
        k = {ij: n for n, ij in enumerate(_OFF)}
        return jnp.stack([jnp.stack([d[i] if i == j else c[k[(i, j)]] for j in range(6)])
                          for i in range(6)])

    def M_mul(self, x: Array) -> Array:
        return mv(self.M_matrix(), x)

    def M_inv_mul(self, x: Array) -> Array:
        """M⁻¹ x by an unrolled Cholesky factorisation of the symmetric positive definite M
        (elementwise operations XLA fuses, and hoists out of the loop: M is constant)."""
        return _chol_solve(_cholesky(self.M_matrix()), x)

    def coriolis(self, nu: Array) -> Array:
        """C(ν)ν from M (Fossen Thm 3.2)."""
        M = self.M_matrix()
        n1, n2 = nu[:3], nu[3:]
        a = mv(M[:3, :3], n1) + mv(M[:3, 3:], n2)
        b = mv(M[3:, :3], n1) + mv(M[3:, 3:], n2)
        return jnp.concatenate([-jnp.cross(a, n2), -jnp.cross(a, n1) - jnp.cross(b, n2)])

    def coriolis_matrix(self, nu: Array) -> Array:
        M = self.M_matrix()
        n1, n2 = nu[:3], nu[3:]
        Sa = skew(mv(M[:3, :3], n1) + mv(M[:3, 3:], n2))
        Sb = skew(mv(M[3:, :3], n1) + mv(M[3:, 3:], n2))
        return jnp.block([[jnp.zeros((3, 3)), -Sa], [-Sa, -Sb]])

    def damping_matrix(self, nu: Array) -> Array:
        """D(ν) = D_l + diag(d_q |ν|)."""
        return self.D_linear() + jnp.diag(jnp.asarray(self.quadratic_damping) * jnp.abs(nu))

    def damping(self, nu: Array) -> Array:
        """D(ν)ν."""
        return mv(self.D_linear(), nu) + jnp.asarray(self.quadratic_damping) * jnp.abs(nu) * nu

    def restoring(self, tr: Trig6) -> Array:
        """g(η) (Fossen's gvect)."""
        sph, cph, sth, cth = tr.sph, tr.cph, tr.sth, tr.cth
        W, B = self.weight(), self.buoyancy()
        xg, yg, zg = (jnp.asarray(self.r_g)[k] for k in range(3))
        xb, yb, zb = (jnp.asarray(self.r_b)[k] for k in range(3))
        return jnp.stack([
            (W - B) * sth,
            -(W - B) * cth * sph,
            -(W - B) * cth * cph,
            -(yg * W - yb * B) * cth * cph + (zg * W - zb * B) * cth * sph,
            (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cph,
            -(xg * W - xb * B) * cth * sph - (yg * W - yb * B) * sth])

    def nominal_forces(self, tr: Any, nu: Array) -> Array:
        return self.coriolis(nu) + self.damping(nu) + self.restoring(tr)

    def kinetic_energy(self, nu: Array) -> Array:
        return 0.5 * jnp.sum(nu * self.M_mul(nu))

    def potential_energy(self, eta: Array) -> Array:
        """U = (B − W) z − e₃ᵀ R (W r_g − B r_b): dU/dt = νᵀ g(η)."""
        W, B = self.weight(), self.buoyancy()
        v = W * jnp.asarray(self.r_g) - B * jnp.asarray(self.r_b)
        return (B - W) * eta[2] - jnp.sum(rotation(trig6(eta))[2] * v)

    def with_model_error(self, mismatch: Any) -> RigidBody6:
        """Relative errors [%] per DOF on the diagonal added mass, linear and quadratic
        damping, and on the buoyancy centre's z (couplings kept)."""
        import dataclasses

        pct = lambda e: 1.0 + jnp.asarray(e) / 100.0  # noqa: E731
        rb = jnp.asarray(self.r_b)
        return dataclasses.replace(
            self, added_mass=jnp.asarray(self.added_mass) * pct(mismatch.added_mass),
            linear_damping=jnp.asarray(self.linear_damping) * pct(mismatch.linear_damping),
            quadratic_damping=jnp.asarray(self.quadratic_damping)
            * pct(mismatch.quadratic_damping),
            r_b=rb.at[2].multiply(pct(mismatch.z_B)))

    def lift_reference(self, sample: tuple[Array, Array, Array], reference: Any
                       ) -> tuple[Array, Array, Array]:
        """A 5-component (x, y, z, θ, ψ) reference gets the roll reference ``roll`` (its
        parameter, default 0) and zero roll rates; a 6-component one is used as it is."""
        eta, deta, ddeta = sample
        if eta.shape[-1] == 6:
            return sample
        roll = jnp.asarray(getattr(reference, "roll", 0.0)) + 0.0 * eta[0]
        z = jnp.zeros_like(eta[0])
        ins = lambda v, r: jnp.concatenate([v[:3], jnp.stack([r]), v[3:]])  # noqa: E731
        return ins(eta, roll), ins(deta, z), ins(ddeta, z)
