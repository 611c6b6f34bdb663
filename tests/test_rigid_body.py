"""The 6-DOF rigid body (``rigid6``, SPEC §13) against an independent implementation (Fossen's
PythonVehicleSimulator, vendored under tests/data/pvs), invariants a wrong C(ν) breaks, static
physics of the BlueROV2 Heavy preset, and the algebraic reduction to the paper's 5-DOF model."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ptauv.blocks import ParameterError
from ptauv.integrate import rk4_step
from ptauv.model import auv5
from ptauv.model.params import VehicleParams
from ptauv.model.plant import J_dot_matrix, J_inv_matrix, J_matrix, trig
from ptauv.model.rigid_body import RigidBody6, skew
from ptauv.scenario import load_scenario

_spec = importlib.util.spec_from_file_location(
    "pvs_gnc", Path(__file__).parent / "data" / "pvs" / "gnc.py")
gnc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gnc)

ROV = load_scenario("bluerov2_heavy").scenario.vehicle
"""The BlueROV2 Heavy preset's vehicle (von Benzon et al. 2022, Table A1)."""


def _random_body(rng: np.random.Generator) -> RigidBody6:
    """A rigid body with random inertia, products of inertia, CG/CB and a random symmetric
    positive definite added-mass matrix (full couplings), and random full linear damping."""
    A = rng.normal(size=(6, 6))
    M_A = A @ A.T * 0.5 + np.diag(rng.uniform(0.5, 5.0, 6))
    iu = np.triu_indices(6, 1)
    I = rng.uniform(0.5, 2.0, 3)
    return RigidBody6(
        m=rng.uniform(5, 50), gravity=9.81, rho=1000.0, volume=rng.uniform(0.005, 0.05),
        inertia=tuple(I), inertia_products=tuple(rng.uniform(-0.1, 0.1, 3)),
        r_g=tuple(rng.uniform(-0.05, 0.05, 3)), r_b=tuple(rng.uniform(-0.05, 0.05, 3)),
        added_mass=tuple(np.diag(M_A)), added_mass_coupling=tuple(M_A[iu]),
        linear_damping=tuple(rng.uniform(1, 20, 6)),
        linear_damping_coupling=tuple(rng.uniform(-0.1, 0.1, 30)),
        quadratic_damping=tuple(rng.uniform(0, 50, 6)))


# ---------------------------------------------------------------------------------------------
# against PythonVehicleSimulator (an independent implementation of the same equations)
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("seed", range(5))
def test_kinetics_and_kinematics_match_fossens_pvs(seed):
    rng = np.random.default_rng(seed)
    body = _random_body(rng)
    M = np.asarray(body.M_matrix())
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # M_RB from Fossen's own construction (PVS: Smtrx; I_b = I_g − m S(r_g)²)
    m, rg = float(body.m), np.asarray(body.r_g)
    S = gnc.Smtrx(rg)
    I_g = np.asarray(body.inertia_tensor())
    M_RB = np.block([[m * np.eye(3), -m * S], [m * S, I_g - m * S @ S]])
    np.testing.assert_allclose(M - M_RB, M - M_RB.T, atol=1e-12)  # M_A symmetric
    W, B = float(body.weight()), float(body.buoyancy())
    for _ in range(20):
        nu = rng.normal(size=6) * np.array([1, 1, 1, 2, 2, 2])
        eta = np.concatenate([rng.normal(size=3), rng.uniform(-1.4, 1.4, 3)])
        phi, theta, psi = eta[3:]
        C_pvs = gnc.m2c(M, nu)
        np.testing.assert_allclose(np.asarray(body.coriolis(jnp.asarray(nu))), C_pvs @ nu,
                                   rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(np.asarray(body.coriolis_matrix(jnp.asarray(nu))), C_pvs,
                                   rtol=1e-13, atol=1e-12)
        g_pvs = gnc.gvect(W, B, theta, phi, rg, np.asarray(body.r_b))  # θ before φ
        np.testing.assert_allclose(np.asarray(body.restoring(trig(jnp.asarray(eta)))), g_pvs,
                                   rtol=1e-13, atol=1e-11)
        J = np.asarray(J_matrix(jnp.asarray(eta)))
        np.testing.assert_allclose(J[:3, :3], gnc.Rzyx(phi, theta, psi), atol=1e-14)
        np.testing.assert_allclose(J[3:, 3:], gnc.Tzyx(phi, theta), rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(np.asarray(J_inv_matrix(jnp.asarray(eta))) @ J, np.eye(6),
                                   atol=1e-11)
        a = rng.normal(size=3)
        np.testing.assert_allclose(np.asarray(skew(jnp.asarray(a))), gnc.Smtrx(a), atol=0)


@pytest.mark.slow
def test_J_dot_is_the_time_derivative_of_J_along_the_motion():
    rng = np.random.default_rng(7)
    for _ in range(10):
        eta = jnp.asarray(np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, 3)]))
        nu = jnp.asarray(rng.normal(size=6))
        eta_dot = J_matrix(eta) @ nu
        _, Jd = jax.jvp(J_matrix, (eta,), (eta_dot,))
        np.testing.assert_allclose(np.asarray(J_dot_matrix(eta, nu)), np.asarray(Jd),
                                   rtol=1e-12, atol=1e-12)


def test_C_is_skew_symmetric_and_damping_passive():
    rng = np.random.default_rng(3)
    body = _random_body(rng)
    for _ in range(10):
        nu = jnp.asarray(rng.normal(size=6))
        C = np.asarray(body.coriolis_matrix(nu))
        np.testing.assert_allclose(C, -C.T, atol=1e-12)
        assert float(nu @ body.damping(nu)) > 0


# ---------------------------------------------------------------------------------------------
# invariants a wrong C breaks (energy alone does not: any skew-symmetric C conserves ½νᵀMν)
# ---------------------------------------------------------------------------------------------
def _free(body: RigidBody6, keep_gravity: bool) -> RigidBody6:
    """``body`` with D = 0, and without restoring forces unless ``keep_gravity``."""
    z6 = (0.0,) * 6
    out = dataclasses.replace(body, linear_damping=z6, quadratic_damping=z6,
                              linear_damping_coupling=(0.0,) * 30)
    if not keep_gravity:
        out = dataclasses.replace(out, volume=float(out.m) / float(out.rho), r_b=out.r_g)
    return out


def _integrate(body: RigidBody6, eta0, nu0, dt: float, t_end: float, coriolis=None):
    coriolis = coriolis or body.coriolis

    def f(t, x):
        eta, nu = x
        tr = trig(eta)
        return (J_matrix(eta) @ nu,
                body.M_inv_mul(-coriolis(nu) - body.damping(nu) - body.restoring(tr))), None

    def step(x, _):
        return rk4_step(f, 0.0, x, dt)[0], x

    n = int(round(t_end / dt))
    x_end, xs = jax.jit(lambda x: jax.lax.scan(step, x, None, length=n))(
        (jnp.asarray(eta0), jnp.asarray(nu0)))
    return x_end


def _invariants(body: RigidBody6, eta, nu) -> np.ndarray:
    M = body.M_matrix()
    a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
    b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
    return np.array([float(a @ a), float(a @ b), float(body.kinetic_energy(nu)),
                     float(body.kinetic_energy(nu) + body.potential_energy(eta))])


ETA0 = [0.0, 0.0, 1.0, 0.3, -0.2, 0.5]
NU0 = [0.4, -0.3, 0.2, 1.5, -1.0, 1.2]


@pytest.mark.slow
def test_kirchhoff_invariants_and_energy_drift_fall_as_dt4_on_the_bluerov2():
    """D = 0, g = 0, τ = 0: ‖a‖², a·b and ½νᵀMν are conserved by the exact flow; the RK4
    drift over 10 s falls at least 16-fold when dt is halved."""
    body = _free(ROV, keep_gravity=False)
    I0 = _invariants(body, jnp.asarray(ETA0), jnp.asarray(NU0))
    drift = []
    for dt in (0.02, 0.01):
        eta, nu = _integrate(body, ETA0, NU0, dt, 10.0)
        drift.append(np.abs(_invariants(body, eta, nu) - I0)[:3] / np.abs(I0[:3]))
    ratio = drift[0] / drift[1]
    assert np.all(drift[0] > 1e-13), drift  # above round-off: the ratio means something
    assert np.all(ratio >= 16.0), (ratio, drift)


def test_a_wrong_C_breaks_the_kirchhoff_invariants_but_not_the_energy():
    """A skew-symmetric but wrong C (the sign of the S(b) block flipped) conserves the energy
    and not ‖a‖² or a·b: the Kirchhoff test above can fail."""
    body = _free(ROV, keep_gravity=False)
    M = body.M_matrix()

    def wrong(nu):
        a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
        b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
        return jnp.concatenate([-jnp.cross(a, nu[3:]),
                                -jnp.cross(a, nu[:3]) + jnp.cross(b, nu[3:])])

    I0 = _invariants(body, jnp.asarray(ETA0), jnp.asarray(NU0))
    eta, nu = _integrate(body, ETA0, NU0, 0.01, 10.0, coriolis=wrong)
    rel = np.abs(_invariants(body, eta, nu) - I0) / np.abs(I0)
    assert rel[2] < 1e-9  # the energy is still conserved
    assert rel[0] > 1e-2 or rel[1] > 1e-2  # the Kirchhoff invariants are not


@pytest.mark.slow
def test_total_energy_with_restoring_forces_drifts_as_dt4():
    """D = 0, τ = 0, W ≠ B, r_g ≠ r_b (the BlueROV2's): ½νᵀMν + U(η) is conserved."""
    body = _free(ROV, keep_gravity=True)
    assert float(body.weight() - body.buoyancy()) > 0.5
    E0 = _invariants(body, jnp.asarray(ETA0), jnp.asarray(NU0))[3]
    drift = []
    for dt in (0.02, 0.01):
        eta, nu = _integrate(body, ETA0, NU0, dt, 10.0)
        drift.append(abs(_invariants(body, eta, nu)[3] - E0) / abs(E0))
    assert drift[0] > 1e-13 and drift[0] / drift[1] >= 16.0, drift


def test_potential_energy_rate_is_nu_dot_g():
    rng = np.random.default_rng(11)
    body = _random_body(rng)
    for _ in range(10):
        eta = jnp.asarray(np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, 3)]))
        nu = jnp.asarray(rng.normal(size=6))
        _, dU = jax.jvp(body.potential_energy, (eta,), (J_matrix(eta) @ nu,))
        np.testing.assert_allclose(float(dU), float(nu @ body.restoring(trig(eta))),
                                   rtol=1e-12, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# static physics of the BlueROV2 Heavy preset
# ---------------------------------------------------------------------------------------------
def test_bluerov2_is_slightly_heavy_in_fresh_water_and_buoyant_in_sea_water():
    W, B = float(ROV.weight()), float(ROV.buoyancy())
    assert W == pytest.approx(13.5 * 9.82) and B == pytest.approx(1000 * 9.82 * 0.0134)
    assert W - B == pytest.approx(0.982, abs=1e-9)
    sea = dataclasses.replace(ROV, rho=1025.0)
    assert float(sea.weight() - sea.buoyancy()) == pytest.approx(-2.3078, abs=1e-4)


@pytest.mark.slow
def test_heave_speed_tends_to_the_damping_balance_root():
    """τ = 0 from rest: w → the positive root of Z_w w + Z_|w|w w² = W − B (it sinks)."""
    W, B = float(ROV.weight()), float(ROV.buoyancy())
    dl, dq = float(ROV.linear_damping[2]), float(ROV.quadratic_damping[2])
    w_inf = (-dl + math.sqrt(dl * dl + 4 * dq * (W - B))) / (2 * dq)
    eta, nu = _integrate(ROV, [0.0] * 6, [0.0] * 6, 0.005, 20.0)
    assert float(nu[2]) == pytest.approx(w_inf, rel=1e-6)
    assert 0.02 < w_inf < 0.03 and float(eta[2]) > 0  # ≈ 2.4 cm/s, downwards (NED z > 0)
    np.testing.assert_allclose(np.asarray(nu)[[0, 1, 3, 4, 5]], 0.0, atol=1e-12)


@pytest.mark.slow
def test_roll_period_equals_the_metacentric_formula_and_energy_decreases():
    """W = B, a small roll offset: T = 2π / √(BG·W / (I_x + A_p)); the total energy decreases
    (quadratic roll damping only: not an exponential decay)."""
    body = dataclasses.replace(ROV, volume=float(ROV.m) / float(ROV.rho))
    W = float(body.weight())
    BG = float(body.r_g[2] - body.r_b[2])
    Ix = float(body.inertia[0] + body.added_mass[3])
    T_expected = 2 * math.pi / math.sqrt(BG * W / Ix)
    dt, t_end = 0.002, 30.0

    def f(t, x):
        eta, nu = x
        return (J_matrix(eta) @ nu, body.M_inv_mul(-body.nominal_forces(trig(eta), nu))), None

    def step(x, _):
        x1 = rk4_step(f, 0.0, x, dt)[0]
        return x1, (x1[0][3], body.kinetic_energy(x1[1]) + body.potential_energy(x1[0]))

    x0 = (jnp.asarray([0.0, 0.0, 0.0, 0.01, 0.0, 0.0]), jnp.zeros(6))
    _, (phi, E) = jax.jit(lambda x: jax.lax.scan(step, x, None, length=int(t_end / dt)))(x0)
    phi = np.asarray(phi)
    E = np.asarray(E) - float(body.potential_energy(jnp.zeros(6)))  # 0 at rest upright
    t = dt * np.arange(1, len(phi) + 1)
    up = np.where((phi[:-1] < 0) & (phi[1:] >= 0))[0]  # upward zero crossings, interpolated
    tc = t[up] - phi[up + 1] * dt / (phi[up + 1] - phi[up])
    period = float(np.mean(np.diff(tc)))
    assert len(tc) >= 6
    assert period == pytest.approx(T_expected, rel=1e-3), (period, T_expected)
    assert np.all(np.diff(E) <= 1e-9 * E[0]) and E[-1] < 0.9 * E[0]
    assert np.abs(phi).max() <= 0.01 + 1e-12


def test_mass_matrix_and_damping_are_checked_at_load():
    with pytest.raises(ParameterError, match="positive definite"):
        RigidBody6(added_mass=(-20.0, 0, 0, 0, 0, 0))
    with pytest.raises(ParameterError, match="semidefinite"):
        RigidBody6(linear_damping=(1.0,) * 6, linear_damping_coupling=(5.0,) + (0.0,) * 29)


# ---------------------------------------------------------------------------------------------
# the algebraic reduction to the paper's 5-DOF model (SPEC §13)
# ---------------------------------------------------------------------------------------------
ROWS5 = [0, 1, 2, 4, 5]


def _as_rigid6(p: VehicleParams, I_x: float = 1.7, A_p: float = 0.3) -> RigidBody6:
    g = float(p.W) / float(p.m)
    return RigidBody6(
        m=p.m, gravity=g, rho=1000.0, volume=float(p.B) / (1000.0 * g),
        inertia=(I_x, p.I_yy, p.I_zz), r_g=(0.0, 0.0, 0.0), r_b=(0.0, 0.0, float(p.z_B)),
        added_mass=(-p.X_udot, -p.Y_vdot, -p.Z_wdot, A_p, -p.M_qdot, -p.N_rdot),
        linear_damping=(-p.X_u, -p.Y_v, -p.Z_w, 0.4, -p.M_q, -p.N_r),
        quadratic_damping=(-p.X_uu, -p.Y_vv, -p.Z_ww, 2.0, -p.M_qq, -p.N_rr))


@pytest.mark.slow
@pytest.mark.parametrize("heavy", [False, True])
def test_deleting_roll_gives_the_paper_5dof_model(heavy):
    p = VehicleParams(B=VehicleParams().W - (3.0 if heavy else 0.0))
    b6 = _as_rigid6(p)
    rng = np.random.default_rng(5)
    M6 = np.asarray(b6.M_matrix())
    np.testing.assert_allclose(M6[np.ix_(ROWS5, ROWS5)], np.diag(np.asarray(p.mass_vector())),
                               atol=1e-12)
    for _ in range(20):
        eta5 = np.concatenate([rng.normal(size=3), rng.uniform(-1.2, 1.2, 2)])
        nu5 = rng.normal(size=5)
        eta6, nu6 = np.insert(eta5, 3, 0.0), np.insert(nu5, 3, 0.0)  # φ = p = 0
        tr5, tr6 = trig(jnp.asarray(eta5)), trig(jnp.asarray(eta6))
        for six, five in ((b6.coriolis(jnp.asarray(nu6)), p.coriolis(jnp.asarray(nu5))),
                          (b6.damping(jnp.asarray(nu6)),
                           auv5.damping(p, jnp.asarray(nu5)) * nu5),
                          (b6.restoring(tr6), p.restoring(tr5))):
            np.testing.assert_allclose(np.asarray(six)[ROWS5], np.asarray(five),
                                       rtol=1e-13, atol=1e-12)
        J6, J5 = J_matrix(jnp.asarray(eta6)), J_matrix(jnp.asarray(eta5))
        np.testing.assert_allclose(np.asarray(J6)[np.ix_(ROWS5, ROWS5)], np.asarray(J5),
                                   atol=1e-14)
        np.testing.assert_allclose(np.asarray(J_inv_matrix(jnp.asarray(eta6)))[
            np.ix_(ROWS5, ROWS5)], np.asarray(J_inv_matrix(jnp.asarray(eta5))), atol=1e-12)
        # J̇ of the 5-DOF model is built from the 5-DOF η̇ (φ̇ = r tan θ ≠ 0 in 6 DOF)
        _, Jd5 = jax.jvp(J_matrix, (jnp.asarray(eta5),), (J5 @ jnp.asarray(nu5),))
        np.testing.assert_allclose(np.asarray(J_dot_matrix(jnp.asarray(eta5),
                                                           jnp.asarray(nu5))),
                                   np.asarray(Jd5), atol=1e-12)
        # what 6 DOF adds: the roll row of C(ν)ν and φ̇ = r tan θ at φ = p = 0
        m = np.diag(M6)
        u, v, w, q, r = nu5
        assert float(b6.coriolis(jnp.asarray(nu6))[3]) == pytest.approx(
            (m[2] - m[1]) * v * w + (m[5] - m[4]) * q * r, rel=1e-12, abs=1e-12)
        assert float((J6 @ jnp.asarray(nu6))[3]) == pytest.approx(r * math.tan(eta5[3]),
                                                                   rel=1e-12, abs=1e-14)
    assert float(b6.potential_energy(jnp.asarray([0, 0, 0.7, 0, 0.3, 0]))) == pytest.approx(
        float(p.potential_energy(jnp.asarray([0, 0, 0.7, 0.3, 0]))), rel=1e-12, abs=1e-12)
