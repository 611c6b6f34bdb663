"""Disturbance observers against their convergence claims (SPEC section 6)."""

import math

import numpy as np
import pytest

from ptauv import (
    ActuatorParams,
    FaultSchedule,
    LevantObserver,
    NDObserver,
    PaperObserver,
    PTSlidingMode,
    PTSMObserver,
    Scenario,
    SimConfig,
    SinusoidalDisturbance,
    simulate,
)

PAPER_CASE = dict(controller=PTSlidingMode())  # paper faults, disturbance, IC1 by default


def _obs_error(ds, t0):
    t = ds.time.values
    return np.abs(ds.F_r.values - ds.f_l.values)[t >= t0 - 1e-12].max(axis=0)


@pytest.mark.slow
def test_paper_oracle_exact_after_Tc0():
    ds = simulate(Scenario(observer=PaperObserver(), **PAPER_CASE),
                  SimConfig(t_final=6.0, log_interval=0.01))
    assert np.all(_obs_error(ds, 2.0) < 1e-6)


@pytest.mark.slow
def test_paper_oracle_converges_within_Tc0_from_wrong_start():
    """Theorem 1: from ζ̂(0) ≠ ζ_a(0) the error F_r − f_l = −ζ̃ vanishes before T_c0."""
    obs = PaperObserver(zeta_hat0=(5.0, -5.0, 3.0, 1.0, -1.0), T_c0=2.0)
    ds = simulate(Scenario(observer=obs, **PAPER_CASE), SimConfig(t_final=4.0, log_interval=0.01))
    err0 = np.abs(ds.F_r.values[0] - ds.f_l.values[0])
    np.testing.assert_allclose(err0, [5, 5, 3, 1, 1], rtol=1e-12)
    assert np.all(_obs_error(ds, 2.0) < 1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("obs", [LevantObserver(), PTSMObserver()], ids=["levant", "ptsmo"])
def test_implementable_observers_within_half_newton(obs):
    ds = simulate(Scenario(observer=obs, **PAPER_CASE), SimConfig(t_final=15.0, log_interval=0.01))
    err = _obs_error(ds, 2.0)
    assert np.all(err < 0.5), err
    assert not type(obs).oracle


@pytest.mark.slow
def test_ndo_exponential_rate_on_constant_disturbance():
    k1 = 3.0
    f = np.array([3.0, -2.0, 1.0, 0.5, -0.5])
    dist = SinusoidalDisturbance(amplitude=(0.0,) * 5, omega=(0.0,) * 5, offset=f)
    scn = Scenario(observer=NDObserver(k1=k1), controller=PTSlidingMode(),
                   actuator=ActuatorParams(fault=FaultSchedule.healthy()), disturbance=dist)
    ds = simulate(scn, SimConfig(t_final=3.0, log_interval=0.01))
    np.testing.assert_allclose(ds.f_l.values, np.broadcast_to(f, ds.f_l.shape))
    e = ds.F_r.values - f
    t = ds.time.values
    np.testing.assert_allclose(e, -f[None, :] * np.exp(-k1 * t)[:, None], rtol=1e-7, atol=1e-10)


def test_observer_validation():
    from ptauv import ParameterError

    with pytest.raises(ParameterError, match="T_c0"):
        PaperObserver(T_c0=0.0)
    with pytest.raises(ParameterError, match="p1"):
        PaperObserver(p1=1.0)
    with pytest.raises(ParameterError, match="T_lp"):
        PTSMObserver(T_lp=-1.0)
    assert math.isclose(LevantObserver().L, 2000.0)
