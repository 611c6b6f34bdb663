"""Online metrics (accumulated in the compiled loop) equal the metrics of the logged run."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ptauv import ComputedTorquePD, NoObserver, Scenario, SimConfig, SinusoidalDisturbance
from ptauv.blocks import stack
from ptauv.scenario import load_scenario
from ptauv.sim import online
from ptauv.sim.engine import run, run_batch
from ptauv.sim.metrics import DEFAULT_TOL, metrics_from_arrays
from ptauv.sim.online import metric_inputs
from ptauv.sim.results import series, to_dataset

SUMMED = {"rms_error_after_settling", "chattering_index", "iae", "ise", "itae", "iae_position",
          "iae_attitude", "ise_position", "ise_attitude", "itae_position", "itae_attitude",
          "control_energy", "control_energy_total", "total_variation_tau_c",
          "total_variation_normalised"}  # sums: equal to rounding only


def _offline(res, cfg, scns, tol):
    ds = to_dataset(res._replace(metrics=None), cfg, scns, [f"r{i}" for i in range(len(scns))])
    out = []
    for i, scn in enumerate(scns):
        one = ds.isel(run=i)
        g = lambda v, one=one: series(one, v)
        out.append(metrics_from_arrays(one.time.values, g("eta_e"), g("tau_c"), g("tau_sat"),
                                       g("F_r"), g("f_l"), scn.controller.bound(),
                                       np.asarray(scn.actuator.tau_max), tol,
                                       scn.observer.error_window_start()))
    return out


def _online(res, cfg, scns, tol):
    return online.finish_batch(res, cfg.times, scns, tol)


def _flat(v):
    if isinstance(v, dict):
        return np.concatenate([_flat(x) for x in v.values()])
    return np.array([np.nan if x is None else x for x in np.atleast_1d(v)], dtype=float)


def _assert_same(on, off):
    assert on.keys() == off.keys()
    for key in off:
        a, b = _flat(on[key]), _flat(off[key])
        if key in SUMMED:
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, equal_nan=True, err_msg=key)
        else:
            np.testing.assert_array_equal(a, b, err_msg=key)
        if not isinstance(off[key], dict):  # None stays None ("no bound", "never settled")
            assert [x is None for x in np.atleast_1d(on[key])] == \
                   [x is None for x in np.atleast_1d(off[key])], key


def _both(scns, cfg, tol=DEFAULT_TOL):
    batch = stack(scns)
    res = jax.tree_util.tree_map(np.asarray,
                                 run_batch(batch, cfg, metric_inputs(scns, tol), logs=True))
    return res, _online(res, cfg, scns, tol), _offline(res, cfg, scns, tol)


@pytest.mark.slow
def test_case1_saturated_and_pitch_failure():
    """IC2 saturates the inputs; the third run starts at 69° and stops at the 60° pitch limit
    (its later samples are NaN)."""
    tol = (0.02, 0.02, 0.02, 0.01, 0.01)
    base = load_scenario("case1_ic2_tc15")
    cfg = base.config.__class__(dt=1e-3, t_final=8.0, log_interval=0.05, pitch_limit_deg=60.0)
    s = base.scenario
    tilted = s.__class__(**{**{f: getattr(s, f) for f in ("vehicle", "actuator", "disturbance",
                                                           "reference", "controller",
                                                           "observer", "nu0")},
                            "eta0": (0.0, 0.0, 0.0, 1.2, 0.0)})  # past 60°: stops
    res, on, off = _both([s, load_scenario("case1_ic1_tc15").scenario, tilted], cfg, tol)
    assert list(np.asarray(res.fail_code)) == [0, 0, 2]
    for a, b in zip(on, off):
        _assert_same(a, b)
    assert on[0]["saturation_fraction"][0] > 0  # the comparison covers saturation


@pytest.mark.slow
def test_pd_without_bound_and_a_nonfinite_run():
    good = Scenario(controller=ComputedTorquePD(), observer=NoObserver())
    bad = Scenario(controller=ComputedTorquePD(), observer=NoObserver(),
                   disturbance=SinusoidalDisturbance(amplitude=(1e300, 0, 0, 0, 0),
                                                     omega=(1.0,) * 5,
                                                     phase=(math.pi / 2, 0, 0, 0, 0)))
    cfg = SimConfig(dt=0.01, t_final=7.0, log_interval=0.1)
    res, on, off = _both([good, bad], cfg)
    assert list(np.asarray(res.fail_code)) == [0, 1]
    for a, b in zip(on, off):
        _assert_same(a, b)
    assert on[0]["bound_s"] is None and on[0]["max_abs_error_after"] == [None] * 5
    assert on[1]["settling_time_overall_s"] is None and on[1]["final_abs_error"] == [None] * 5


@pytest.mark.slow
def test_metrics_only_run_equals_logged_run_and_single_equals_batch():
    spec = load_scenario("case1_ic1_tc20")
    cfg = spec.config.__class__(dt=1e-3, t_final=3.0, log_interval=0.05)
    scn = spec.scenario
    mi1 = metric_inputs([scn], spec.metrics.tol)
    single = run(scn, cfg, jax.tree_util.tree_map(lambda a: a[0], mi1))
    bare = run_batch(stack([scn]), cfg, mi1, logs=False)
    logged = run_batch(stack([scn]), cfg, mi1, logs=True)
    assert bare.logs == {} and logged.logs
    for a, b, c in zip(jax.tree_util.tree_leaves(single.metrics),
                       jax.tree_util.tree_leaves(bare.metrics),
                       jax.tree_util.tree_leaves(logged.metrics)):
        assert np.asarray(a).dtype == np.asarray(b).dtype
        if np.issubdtype(np.asarray(a).dtype, np.integer):  # indices and counts: exact
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b)[0])
        else:  # jit vs jit∘vmap: the same arithmetic compiled twice, equal to rounding
            np.testing.assert_allclose(np.asarray(a), np.asarray(b)[0], rtol=1e-12, atol=1e-15)
        # with and without trajectories: the same metrics (integers bit for bit; float sums to
        # an ulp: a batch of one compiles its loops into one kernel per program,
        # ptauv.jax_config.SMALL_LOOP_BYTES; 2.2e-16 relative, measured 2026-12-21)
        if np.issubdtype(np.asarray(b).dtype, np.integer):
            np.testing.assert_array_equal(np.asarray(b), np.asarray(c))
        else:
            np.testing.assert_allclose(np.asarray(b), np.asarray(c), rtol=1e-13, atol=0)
    np.testing.assert_array_equal(np.asarray(bare.final.eta), np.asarray(logged.final.eta))
    assert np.asarray(bare.metrics.max_tc).dtype == np.float64


def test_finish_checks_the_grid():
    acc = online.init()
    with pytest.raises(ValueError, match="samples"):
        online.finish(jax.tree_util.tree_map(np.asarray, acc), np.arange(3.0), None,
                      np.ones(5))
    assert jnp.all(acc.last_out == -1)
