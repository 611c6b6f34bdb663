"""Plant kinematics and kinetics against analytic facts and the independent golden values."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ptauv import VehicleParams
from ptauv.model import plant as P

GOLDEN = Path(__file__).parent / "data" / "golden"
rng = np.random.default_rng(1234)
VEH = VehicleParams()


def random_states(n=25):
    eta = rng.uniform(-3, 3, (n, 5))
    eta[:, 3] = rng.uniform(-1.3, 1.3, n)  # |θ| < 75°
    nu = rng.uniform(-1.5, 1.5, (n, 5))
    return eta, nu


def test_J_inverse_is_inverse():
    for eta, _ in zip(*random_states()):
        J = np.asarray(P.J_matrix(jnp.asarray(eta)))
        Ji = np.asarray(P.J_inv_matrix(jnp.asarray(eta)))
        np.testing.assert_allclose(Ji @ J, np.eye(5), atol=1e-13)
        np.testing.assert_allclose(J @ Ji, np.eye(5), atol=1e-13)


def test_J_matches_paper_eq2():
    th, ps = 0.3, -1.1
    eta = jnp.array([0.0, 0.0, 0.0, th, ps])
    c, s = np.cos, np.sin
    J = np.array([
        [c(ps) * c(th), -s(ps), c(ps) * s(th), 0, 0],
        [s(ps) * c(th), c(ps), s(ps) * s(th), 0, 0],
        [-s(th), 0, c(th), 0, 0],
        [0, 0, 0, 1, 0],
        [0, 0, 0, 0, 1 / c(th)],
    ])
    np.testing.assert_allclose(np.asarray(P.J_matrix(eta)), J, atol=1e-15)


def test_Jdot_against_finite_differences():
    h = 1e-6
    for eta, nu in zip(*random_states()):
        eta, nu = jnp.asarray(eta), jnp.asarray(nu)
        etad = P.J_mul(P.trig(eta), nu)
        fd = (P.J_matrix(eta + h * etad) - P.J_matrix(eta - h * etad)) / (2 * h)
        np.testing.assert_allclose(np.asarray(P.J_dot_matrix(eta, nu)), np.asarray(fd),
                                   rtol=1e-6, atol=1e-7)


def test_Jdot_is_not_J_S_of_etadot():
    """The paper's J̇ = J S(η̇) is false for this J: J̇'s yaw row is sinθ/cos²θ θ̇ ≠ 0."""
    eta = jnp.array([0, 0, 0, 0.5, 0.2])
    nu = jnp.array([0.0, 0.0, 0.0, 0.3, 0.0])
    Jd = np.asarray(P.J_dot_matrix(eta, nu))
    assert Jd[4, 4] == pytest.approx(np.sin(0.5) / np.cos(0.5) ** 2 * 0.3, rel=1e-12)


def test_mul_helpers_match_matrices():
    for eta, nu in zip(*random_states(5)):
        eta, nu = jnp.asarray(eta), jnp.asarray(nu)
        x = jnp.asarray(rng.normal(size=5))
        tr = P.trig(eta)
        np.testing.assert_allclose(P.J_mul(tr, x), P.J_matrix(eta) @ x, atol=1e-13)
        np.testing.assert_allclose(P.J_inv_mul(tr, x), P.J_inv_matrix(eta) @ x, atol=1e-13)
        np.testing.assert_allclose(P.J_T_mul(tr, x), P.J_matrix(eta).T @ x, atol=1e-13)
        np.testing.assert_allclose(P.J_dot_mul(tr, nu, x), P.J_dot_matrix(eta, nu) @ x,
                                   atol=1e-13)


def test_coriolis_skew_symmetric_and_consistent():
    for _, nu in zip(*random_states()):
        nu = jnp.asarray(nu)
        C = np.asarray(P.coriolis_matrix(VEH, nu))
        np.testing.assert_allclose(C, -C.T, atol=0)
        np.testing.assert_allclose(C @ np.asarray(nu), P.coriolis(VEH, nu), atol=1e-12)
        assert abs(float(nu @ P.coriolis(VEH, nu))) < 1e-10


def test_damping_positive():
    for _, nu in zip(*random_states()):
        assert np.all(np.asarray(P.damping(VEH, jnp.asarray(nu))) > 0)


def test_eta_frame_identity():
    """M_η η̈ + C_η η̇ + D_η η̇ + g = τ_body holds exactly (SPEC section 1)."""
    for eta, nu in zip(*random_states(10)):
        eta, nu = jnp.asarray(eta), jnp.asarray(nu)
        tau = jnp.asarray(rng.normal(scale=20, size=5))
        tr = P.trig(eta)
        etad = P.J_mul(tr, nu)
        etadd = P.eta_accel(VEH, tr, nu, tau)
        Me, Ce, De = P.eta_frame_matrices(VEH, eta, nu)
        lhs = Me @ etadd + Ce @ etad + De @ etad + P.restoring(VEH, tr)
        np.testing.assert_allclose(lhs, tau, atol=1e-10)
        # M_η⁻¹ x helper is the inverse of M_η
        np.testing.assert_allclose(P.M_eta_inv_mul(VEH, tr, Me @ tau), tau, atol=1e-10)


def test_body_command_gives_desired_acceleration():
    eta, nu = random_states(1)
    eta, nu = jnp.asarray(eta[0]), jnp.asarray(nu[0])
    tr = P.trig(eta)
    a_des = jnp.asarray(rng.normal(size=5))
    F = jnp.asarray(rng.normal(size=5))
    tau = P.body_command(VEH, tr, nu, a_des, F)
    np.testing.assert_allclose(P.eta_accel(VEH, tr, nu, tau + F), a_des, atol=1e-11)


def test_plant_against_golden():
    data = np.genfromtxt(GOLDEN / "plant.csv", delimiter=",", names=True)
    cols = data.dtype.names
    arr = np.array([list(r) for r in data])
    get = lambda p: arr[:, [cols.index(f"{p}_{i}") for i in range(5)]]
    for eta, nu, tau, etad, nud, jdn in zip(get("eta"), get("nu"), get("tau"), get("etadot"),
                                          get("nudot"), get("Jdot_nu")):
        eta, nu, tau = jnp.asarray(eta), jnp.asarray(nu), jnp.asarray(tau)
        tr = P.trig(eta)
        np.testing.assert_allclose(P.eta_dot(eta, nu), etad, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(P.nu_dot(VEH, eta, nu, tau), nud, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(P.J_dot_mul(tr, nu, nu), jdn, rtol=1e-10, atol=1e-12)


def _free_motion(veh, eta0, nu0, t_final, dt=1e-3):
    """Unforced plant integrated with ptauv's RK4 (no controller)."""
    from helpers import integrate

    def f(t, x):
        eta, nu = x
        tr = P.trig(eta)
        return (P.J_mul(tr, nu), P.nu_dot(veh, eta, nu, jnp.zeros(5), tr))

    x0 = (jnp.asarray(eta0, dtype=jnp.float64), jnp.asarray(nu0, dtype=jnp.float64))
    return jax.jit(integrate, static_argnums=(0, 2, 3))(f, x0, dt, round(t_final / dt))


def test_unforced_kinetic_energy_non_increasing():
    """W = B and z_B = 0: no restoring forces, so ½νᵀMν can only decay (C skew, D > 0)."""
    veh = VehicleParams(z_B=0.0)
    etas, nus = _free_motion(veh, [0, 0, 0, 0.2, 0.1], [1.0, -0.5, 0.3, 0.4, -0.6], 10.0)
    ke = np.asarray(jax.vmap(lambda n: P.kinetic_energy(veh, n))(nus))
    assert np.all(np.diff(ke) <= 1e-12)
    assert ke[-1] < 0.05 * ke[0]


def test_unforced_total_energy_non_increasing_with_restoring():
    veh = VehicleParams()
    etas, nus = _free_motion(veh, [0, 0, 0, 0.4, 0.1], [0.5, -0.5, 0.3, 0.0, -0.6], 10.0)
    E = np.asarray(jax.vmap(lambda e, n: P.kinetic_energy(veh, n) + P.potential_energy(veh, e))(
        etas, nus))
    assert np.all(np.diff(E) <= 1e-10)


def _pitch_zero_crossings(theta):
    return int(np.sum(np.diff(np.sign(theta)) != 0))


def test_pitch_stable_with_zB_negative():
    veh = VehicleParams(z_B=-0.02)
    etas, _ = _free_motion(veh, [0, 0, 0, 0.3, 0], [0, 0, 0, 0, 0], 60.0, dt=2e-3)
    th = np.asarray(etas[:, 3])
    assert _pitch_zero_crossings(th) >= 2  # oscillates
    assert np.abs(th[-5000:]).max() < 0.5 * 0.3  # and decays
    assert np.abs(th).max() <= 0.3 + 1e-9


def test_pitch_unstable_with_zB_positive():
    veh = VehicleParams(z_B=+0.02)
    etas, _ = _free_motion(veh, [0, 0, 0, 0.05, 0], [0, 0, 0, 0, 0], 30.0, dt=2e-3)
    th = np.asarray(etas[:, 3])
    assert np.abs(th[-1]) > 10 * 0.05  # diverges away from level
    assert _pitch_zero_crossings(th) == 0
