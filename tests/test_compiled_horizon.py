"""Compiled horizons (issue 23): ``run()`` and metrics-only ``run_batch()`` compile the loop
for a horizon rounded up to a power-of-two log count and take only the run's own steps, so
runs of one structure share a program, and every result equals the exact horizon's bit for
bit — the online metrics' float sums to an ulp (``METRICS_RTOL``; ``docs/decisions.md``,
"Compiled horizons")."""

import dataclasses

import jax
import numpy as np
import pytest

import ptauv
from ptauv.blocks import stack
from ptauv.sim import engine, online


def _pd():
    return ptauv.Scenario(controller=ptauv.ComputedTorquePD(), observer=ptauv.NoObserver())


METRICS_RTOL = 1e-13
"""The online metrics' float sums: where XLA compiles a loop into one kernel
(``ptauv.jax_config.SMALL_LOOP_BYTES``) its code is generated per program, and the two programs
round a sum differently by an ulp (6.6e-16 relative, the PD preset, measured 2026-12-21);
trajectories, final states, failures and every integer stay bit for bit."""


def _same(a, b):
    la, lb = jax.tree_util.tree_leaves(a._replace(metrics=None)), \
        jax.tree_util.tree_leaves(b._replace(metrics=None))
    assert len(la) == len(lb) and len(la) > 0
    for x, y in zip(la, lb):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    ma, mb = jax.tree_util.tree_leaves(a.metrics), jax.tree_util.tree_leaves(b.metrics)
    assert len(ma) == len(mb)
    for x, y in zip(ma, mb):
        x, y = np.asarray(x), np.asarray(y)
        if np.issubdtype(x.dtype, np.floating):
            np.testing.assert_allclose(x, y, rtol=METRICS_RTOL, atol=0)
        else:
            np.testing.assert_array_equal(x, y)


def test_compiled_config_rounds_the_log_count_up_to_a_power_of_two():
    cc = engine.compiled_config
    c = ptauv.SimConfig(t_final=1.3)  # 131 instants -> 256
    assert cc(c).t_final == pytest.approx(2.55) and cc(c).n_steps == 2550
    assert cc(c).log_every == c.log_every and cc(c).dt == c.dt
    exact = ptauv.SimConfig(t_final=2.55)  # already 256 instants: itself
    assert cc(exact) is exact
    assert cc(ptauv.SimConfig(t_final=30.0)).t_final == pytest.approx(40.95)  # 3001 -> 4096
    slow_log = ptauv.SimConfig(t_final=20.0, log_interval=0.1)  # 201 -> 256 at 0.1 s
    assert cc(slow_log).t_final == pytest.approx(25.5)
    huge = ptauv.SimConfig(t_final=9e5, dt=0.1, log_interval=0.1)  # would exceed 1e6 s
    assert cc(huge) is huge
    every_step = ptauv.SimConfig(t_final=1.0, log_interval=1e-3)  # log_every = 1: exact (a
    assert cc(every_step) is every_step  # one-step inner loop in the cond rounds differently)


def test_horizons_share_one_program_and_equal_the_exact_runs():
    """Three horizons, one program; the shortest and the longest (which crosses the pitch limit
    at ~0.6 s: the freeze and the failure step too) equal their exact programs bit for bit,
    trajectories, final state, failure and online metrics."""
    scn = dataclasses.replace(_pd(), eta0=np.array([0.5, 1.5, -0.05, -0.17, 0.35]))
    cfgs = [ptauv.SimConfig(t_final=t, pitch_limit_deg=10.3) for t in (0.5, 1.3, 2.07)]
    assert len({engine.compiled_config(c) for c in cfgs}) == 1
    mi = jax.tree_util.tree_map(lambda a: a[0], online.metric_inputs([scn]))
    before = engine.run_compiled._cache_size()
    got = [engine.run(scn, c, metrics=mi) for c in cfgs]
    assert engine.run_compiled._cache_size() == before + 1  # one program for three horizons
    for c, r in zip(cfgs, got):
        assert r.logs["eta"].shape == (c.n_steps // c.log_every + 1, 5)
    assert int(got[0].fail_code) == 0 and 300 < int(got[2].fail_step) < 900
    for c, r in zip(cfgs[::2], got[::2]):
        _same(r, engine.run_compiled(scn, c, mi, True, None, None, False))  # exact horizon


def test_metrics_only_batches_share_a_program_and_equal_the_exact_batch():
    scns = [dataclasses.replace(_pd(), eta0=np.array([0.5 + 0.1 * i, 1.5, -0.05, 0.17, 0.35]))
            for i in range(3)]
    mi = online.metric_inputs(scns)
    batch = stack(scns)
    before = engine._run_batch._cache_size()
    short = engine.run_batch(batch, ptauv.SimConfig(t_final=0.8), metrics=mi, logs=False)
    cfg = ptauv.SimConfig(t_final=1.9)
    got = engine.run_batch(batch, cfg, metrics=mi, logs=False)
    assert engine._run_batch._cache_size() == before + 1 and int(short.metrics.n[0]) == 81
    want = engine._run_batch(batch, cfg, mi, False, (0,) * len(jax.tree_util.tree_leaves(batch)),
                             3, False)
    _same(got, want)


@pytest.mark.slow
def test_run_under_jit_and_grad_compiles_the_exact_horizon():
    """Inside the caller's transform (tracers) ``run`` compiles the exact horizon: jit, grad
    work (the host-side cut cannot see traced values), and the traced run equals the concrete
    one, which used the compiled horizon, to rounding (inlined in the caller's program the loop
    fuses differently: one element of 30 differed by one ulp, measured)."""
    import jax.numpy as jnp

    scn, cfg = _pd(), ptauv.SimConfig(t_final=0.05)
    f = lambda e0: engine.run(dataclasses.replace(scn, eta0=e0), cfg)  # noqa: E731
    eta0 = jnp.asarray(scn.eta0)
    traced, concrete = jax.jit(f)(eta0), f(eta0)
    for a, b in zip(jax.tree_util.tree_leaves((traced.logs, traced.final)),
                    jax.tree_util.tree_leaves((concrete.logs, concrete.final))):
        assert np.shape(a) == np.shape(b)
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)
    g = jax.grad(lambda e0: f(e0).final.eta.sum())(eta0)
    assert np.all(np.isfinite(np.asarray(g))) and np.abs(np.asarray(g)).max() > 0

