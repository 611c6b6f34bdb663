"""Case 2 backstepping: paper claims, the filter, nonsingularity, Theorem 4 bound, golden run."""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import integrate

from ptauv import PaperObserver, ParameterError, PTBackstepping, Scenario, SimConfig, simulate
from ptauv.control.pt import lemma2_residual
from ptauv.sim.metrics import settling_time

GOLDEN = Path(__file__).parent / "data" / "golden"
TAU_MAX = np.array([50.0, 100.0, 100.0, 50.0, 50.0])


@pytest.mark.slow
def test_case2_ic1_matches_independent_implementation():
    g = np.genfromtxt(GOLDEN / "case2_ic1.csv", delimiter=",", names=True)
    ds = simulate(Scenario(controller=PTBackstepping(), observer=PaperObserver()),
                  SimConfig(t_final=30.0, log_interval=0.1))
    col = lambda p: np.stack([g[f"{p}_{i}"] for i in range(5)], axis=1)
    np.testing.assert_allclose(ds.eta_e.values, col("eta_e"), atol=1e-8)
    np.testing.assert_allclose(ds.f_l.values, col("f_l"), atol=1e-4)
    # Between 1 and 3 s the filter error σ1 and z2 reach zero through sig^{1-p1}, which is not
    # Lipschitz there: the logged samples of τ_c then depend on rounding (the golden heave input
    # is offset by up to 0.09 N at 2.1-2.5 s) while the states agree to 1e-8.
    t = ds.time.values
    tau, gold = ds.tau_sat.values, col("tau_applied")
    np.testing.assert_allclose(tau[(t >= 1.0) & (t < 3.0)], gold[(t >= 1.0) & (t < 3.0)],
                               atol=0.1)
    # After 3 s the same happens at isolated samples whenever a heave error crosses zero: the
    # samples' last-bit sensitivity is machine-dependent (a one-ulp change of η(0) or of a
    # vehicle coefficient moves them by up to 2e-3 N; between an AVX-512 and an AMD EPYC
    # machine without it one sample differed by 9.5e-3 N, 2026-12-17). 0.02 N of 100 N.
    np.testing.assert_allclose(tau[t >= 3.0], gold[t >= 3.0], atol=0.02)


@pytest.mark.slow
def test_std_law_settles_inside_15s_below_theorem4_bound():
    ctrl = PTBackstepping(T_c1=15 / math.sqrt(2))
    assert ctrl.bound() == pytest.approx(15.0)
    ds = simulate(Scenario(controller=ctrl, observer=PaperObserver()),
                  SimConfig(t_final=30.0, log_interval=0.01))
    st = settling_time(ds.time.values, ds.eta_e.values)
    assert np.all(np.isfinite(st)) and np.all(st < 15.0), st
    after = ds.time.values >= 15.0
    norm = np.linalg.norm(ds.eta_e.values[after], axis=1)
    assert norm.max() < ctrl.residual_bound()["eta_e_norm_bound"]
    assert np.all(np.abs(ds.tau_sat.values) <= TAU_MAX * (1 + 1e-12))


@pytest.mark.slow
def test_larger_Tc1_not_faster():
    cfg = SimConfig(t_final=25.0, log_interval=0.01)
    st = {}
    for tc in (15.0, 20.0):
        ds = simulate(Scenario(controller=PTBackstepping(T_c1=tc / math.sqrt(2)),
                               observer=PaperObserver()), cfg)
        st[tc] = settling_time(ds.time.values, ds.eta_e.values).max()
    assert st[20.0] >= st[15.0]


def test_filter_sigma_reaches_zero_within_predefined_time():
    """Constant α_1d: σ1 = α_1c − α_1d obeys Lemma 1 and vanishes before T_c1."""
    ctrl = PTBackstepping(T_c1=3.0, T1=0.1)
    ad = jnp.array([0.4, -0.2, 0.1, 0.05, -0.3])
    sig0 = jnp.array([2.0, -1.5, 1.0, 0.5, -3.0])
    traj = jax.jit(integrate, static_argnums=(0, 2, 3))(
        lambda t, ac: ctrl.filter_rate(ac, ad), ad + sig0, 1e-3, 4000)
    sigma = np.abs(np.asarray(traj) - np.asarray(ad))
    t = np.arange(1, 4001) * 1e-3
    assert sigma[t >= 3.0].max() < 1e-6
    assert sigma[0].max() > 1.0


def test_filter_tracks_smooth_input_in_a_T1_band():
    """Smooth α_1d(t): after T_c1, |σ1| ≤ T1·sup|α̇_1d| (the linear part dominates)."""
    ctrl = PTBackstepping(T_c1=3.0, T1=0.1)
    amp, w = jnp.array([0.4, 0.3, 0.2, 0.1, 0.5]), jnp.array([0.5, 1.0, 0.3, 2.0, 0.7])
    ad = lambda t: amp * jnp.sin(w * t)
    traj = jax.jit(integrate, static_argnums=(0, 2, 3))(
        lambda t, ac: ctrl.filter_rate(ac, ad(t)), jnp.ones(5), 1e-3, 8000)
    t = np.arange(1, 8001) * 1e-3
    sigma = np.abs(np.asarray(traj) - np.asarray(jax.vmap(ad)(jnp.asarray(t))))
    band = ctrl.T1 * np.asarray(amp * w)
    assert np.all(sigma[t >= 3.0].max(axis=0) <= band * 1.01)


def test_alpha_1d_nonsingular_with_zero_components():
    ctrl = PTBackstepping()
    rng = np.random.default_rng(3)
    zs = rng.normal(scale=0.5, size=(400, 5))
    mask = rng.random((400, 5)) < 0.4
    zs[mask] = 0.0
    zs[:5] = 0.0  # the origin
    zs[5:10] = np.diag([1e-300] * 5)
    a = np.asarray(jax.vmap(ctrl.alpha_1d)(jnp.asarray(zs)))
    assert np.all(np.isfinite(a))
    ab = (ctrl.c1 * zs + float(ctrl.k_c) * (np.sign(zs) * np.abs(zs) ** (1 - ctrl.p1)
                                           + 15 ** (ctrl.p1 / 2) * np.sign(zs)
                                           * np.abs(zs) ** (1 + ctrl.p1)))
    assert np.all(np.abs(a) <= np.abs(ab) + 1e-15)  # |α_1d| ≤ |ᾱ|: bounded by a finite map
    np.testing.assert_array_equal(a[:5], 0.0)
    # and its derivative along a path through a zero component stays finite
    g = jax.jacfwd(ctrl.alpha_1d)(jnp.array([0.0, 0.3, -0.2, 0.0, 0.1]))
    assert np.all(np.isfinite(np.asarray(g)))


def test_bound_calculators_by_hand():
    ctrl = PTBackstepping(T_c1=15 / math.sqrt(2), omega1=1e-3, omega2=1e-3, p1=7 / 13)
    rb = ctrl.residual_bound()
    assert rb["Gamma2"] == pytest.approx(1.004)
    a = 2 * 1.004 * (7 / 13) * (15 / math.sqrt(2)) / math.pi  # = 3.6504...
    assert a == pytest.approx(3.6504, abs=1e-4)
    assert rb["V2_bound"] == pytest.approx(min(a ** (2 / (2 - 7 / 13)), a ** (2 / (2 + 7 / 13))))
    assert rb["V2_bound"] == pytest.approx(2.774, abs=5e-4)
    assert rb["eta_e_norm_bound"] == pytest.approx(1.665, abs=5e-4)
    assert rb["V2_bound"] == lemma2_residual(1.004, 15 / math.sqrt(2), 7 / 13)
    assert ctrl.bound() == pytest.approx(15.0)
    assert PTBackstepping(T_c1=20 / math.sqrt(2)).bound() == pytest.approx(20.0)


@pytest.mark.slow
def test_paper_law_runs_and_reports_residual_error():
    ds = simulate(Scenario(controller=PTBackstepping(law="paper"), observer=PaperObserver()),
                  SimConfig(t_final=20.0, log_interval=0.01))
    assert int(ds.status) == 0
    err = np.abs(ds.eta_e.values)
    assert np.all(np.isfinite(err))
    late = err[ds.time.values >= 15.0]
    assert late.max() < 0.05  # bounded, practical
    assert late[:, 3:].max() > 1e-3  # but a residual error remains (SPEC section 10)
    std = simulate(Scenario(controller=PTBackstepping(law="std"), observer=PaperObserver()),
                   SimConfig(t_final=20.0, log_interval=0.01))
    assert late[:, 3:].max() > 100 * np.abs(std.eta_e.values[ds.time.values >= 15.0, 3:]).max()


def test_validation():
    with pytest.raises(ParameterError, match="law"):
        PTBackstepping(law="magic")
    with pytest.raises(ParameterError, match="T1"):
        PTBackstepping(T1=0.0)
    with pytest.raises(ParameterError, match="p1"):
        PTBackstepping(p1=0.0)
