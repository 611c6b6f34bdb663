"""Case 1 sliding-mode closed loop against the paper's claims, Theorem 2 and the golden run."""

from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

from ptauv import (
    PAPER_ETA0_IC1,
    PAPER_ETA0_IC2,
    ActuatorParams,
    FaultSchedule,
    NoObserver,
    PaperObserver,
    PTSlidingMode,
    Scenario,
    SimConfig,
    SinusoidalDisturbance,
    simulate,
)
from ptauv.control.pt import phi, sig
from ptauv.model.plant import J_inv_mul, trig
from ptauv.sim.metrics import settling_time

GOLDEN = Path(__file__).parent / "data" / "golden"
TAU_MAX = np.array([50.0, 100.0, 100.0, 50.0, 50.0])


def _golden(name):
    data = np.genfromtxt(GOLDEN / name, delimiter=",", names=True)
    return data


@pytest.mark.slow
def test_case1_ic1_matches_independent_implementation():
    g = _golden("case1_ic1.csv")
    scn = Scenario(controller=PTSlidingMode(aux="paper"), observer=PaperObserver())
    ds = simulate(scn, SimConfig(t_final=30.0, log_interval=0.1))
    np.testing.assert_allclose(ds.time.values, g["t"], atol=1e-12)
    col = lambda p: np.stack([g[f"{p}_{i}"] for i in range(5)], axis=1)
    np.testing.assert_allclose(ds.eta_e.values, col("eta_e"), atol=1e-8)
    np.testing.assert_allclose(ds.tau_sat.values, col("tau_applied"), atol=1e-4)
    np.testing.assert_allclose(ds.f_l.values, col("f_l"), atol=1e-5)
    late = ds.time.values >= 1.0
    np.testing.assert_allclose(ds.tau_c.values[late], col("tau_c")[late], rtol=1e-6, atol=1e-4)


@pytest.fixture(scope="module")
def paper_runs():
    cfg = SimConfig(t_final=30.0, log_interval=0.01)
    out = {}
    for ic, eta0 in (("ic1", PAPER_ETA0_IC1), ("ic2", PAPER_ETA0_IC2)):
        for tc in (15.0, 20.0):
            ctrl = PTSlidingMode(T_s=tc * 2 / 3, T_f=tc / 3)
            out[ic, tc] = simulate(Scenario(controller=ctrl, observer=PaperObserver(),
                                            eta0=eta0), cfg)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("ic", ["ic1", "ic2"])
def test_every_dof_settles_inside_Tc_and_applied_within_limits(paper_runs, ic):
    ds = paper_runs[ic, 15.0]
    st = settling_time(ds.time.values, ds.eta_e.values)
    assert np.all(np.isfinite(st)) and np.all(st < 15.0), st
    assert np.all(np.abs(ds.tau_sat.values) <= TAU_MAX * (1 + 1e-12))
    # and the commanded input does exceed them at the start (the limits matter)
    assert np.any(np.abs(ds.tau_c.values) > TAU_MAX)


@pytest.mark.parametrize("ic", ["ic1", "ic2"])
def test_larger_Tc_is_not_faster(paper_runs, ic):
    s15 = settling_time(paper_runs[ic, 15.0].time.values, paper_runs[ic, 15.0].eta_e.values)
    s20 = settling_time(paper_runs[ic, 20.0].time.values, paper_runs[ic, 20.0].eta_e.values)
    assert s20.max() >= s15.max()


def test_paper_auxiliary_system_stays_at_zero():
    """SPEC 7's known property: from χ1(0) = 0 the paper's auxiliary system never leaves 0,
    so the runs with and without it coincide."""
    cfg = SimConfig(t_final=5.0, log_interval=0.01)
    a = simulate(Scenario(controller=PTSlidingMode(aux="paper"), observer=PaperObserver(),
                          eta0=PAPER_ETA0_IC2), cfg)
    n = simulate(Scenario(controller=PTSlidingMode(aux="none"), observer=PaperObserver(),
                          eta0=PAPER_ETA0_IC2), cfg)
    assert np.abs(a.chi.values).max() == 0.0
    np.testing.assert_allclose(a.eta_e.values, n.eta_e.values, atol=1e-12)


@pytest.mark.slow
def test_antiwindup_aux_acts_under_saturation_and_decays():
    cfg = SimConfig(t_final=20.0, log_interval=0.01)
    ds = simulate(Scenario(controller=PTSlidingMode(aux="antiwindup"), observer=PaperObserver(),
                           eta0=PAPER_ETA0_IC2), cfg)
    chi = np.abs(ds.chi.values)
    assert chi.max() > 1e-3  # driven by the saturation deficit
    assert chi[ds.time.values >= 15.0].max() < 1e-6  # and gone once unsaturated
    st = settling_time(ds.time.values, ds.eta_e.values)
    assert np.all(st < 15.0)


@pytest.mark.slow
def test_theorem2_on_the_surface_error_reaches_zero_within_Tf():
    """Start on S = 0 with no disturbance or fault and no saturation: η_e → 0 before T_f."""
    ctrl = PTSlidingMode(T_f=5.0, T_s=10.0)
    eta_e0 = np.array([0.8, -0.6, 0.3, 0.25, -0.3])
    k_f = np.pi / (2 * ctrl.p2 * ctrl.T_f)
    e = jnp.asarray(eta_e0)
    deta_e0 = -(ctrl.C1 * e + k_f * (phi(e, ctrl.p2, ctrl.eps)
                                     + 5 ** (ctrl.p2 / 2) * sig(e, 1 + ctrl.p2)))
    from ptauv import Spiral

    ref = Spiral()
    eta_d0, deta_d0, _ = ref(jnp.asarray(0.0))
    eta0 = np.asarray(eta_d0) + eta_e0
    nu0 = np.asarray(J_inv_mul(trig(jnp.asarray(eta0)), deta_d0 + deta_e0))
    scn = Scenario(controller=ctrl, observer=NoObserver(), eta0=eta0, nu0=nu0,
                   actuator=ActuatorParams(tau_max=(1e6,) * 5, fault=FaultSchedule.healthy()),
                   disturbance=SinusoidalDisturbance.zero())
    ds = simulate(scn, SimConfig(t_final=8.0, log_interval=0.01))
    assert np.abs(ds.S.values).max() < 1e-5  # stays on the surface (to RK4 accuracy)
    err = np.abs(ds.eta_e.values)
    after = ds.time.values >= ctrl.T_f
    # inside |η_e| < ε the regularised φ is linear, so "zero" means the ε band
    assert err[after].max() < ctrl.eps
    assert err[0].max() == pytest.approx(0.8)
