"""Batching with the run axis last (ptauv.sim.run_axis, issue 23): the replaced batching rules
give what ``vmap`` gives, and a batch in that form gives what the run-major form gives."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import case1_batch

from ptauv import SimConfig
from ptauv.sim import blocking, engine, run_axis


def _mixed(s, v, w, m):
    """Per run: a scalar s, vectors v and w, a 2×5 matrix m; every replaced rule, with batched
    and unbatched operands of several ranks."""
    a = jnp.stack([s * 2.0, jnp.float64(0.5), s - v[0], v[1] * s, jnp.sin(s)])
    b = a * v + w / a - jnp.arange(5.0)
    c = jnp.concatenate([b, jnp.where(b > 0.3, b, -b), jnp.ones(3)])
    d = jax.lax.cond(s == s, lambda u, z: jnp.abs(u) * z, lambda u, z: u - z, b, s)
    e = jnp.where(s > 0.5, m, m * a)  # a scalar `which` with matrix cases
    f = jnp.maximum(e, v) + jnp.sum(b) * m - jnp.stack([v, w])
    return c * s, d, e, f, jnp.stack([jnp.sum(b), s])


def test_the_rules_apply_here_and_equal_vmap_exactly():
    assert run_axis.available()  # the jax this project is tested with
    m = run_axis._internals()
    assert run_axis._probe(m, run_axis._rules(m))  # what an untested jax version runs
    rng = np.random.default_rng(3)
    n = 9
    s, v, w, m = rng.random(n), rng.random((n, 5)), rng.random((n, 5)), rng.random((n, 2, 5))
    want = jax.vmap(_mixed)(s, v, w, m)
    with run_axis.run_axis_last():
        got = jax.vmap(_mixed, in_axes=(0, 1, 1, 2), out_axes=-1)(s, v.T, w.T,
                                                                  np.moveaxis(m, 0, -1))
        # shared (unbatched) operands too
        half = jax.vmap(_mixed, in_axes=(0, None, 1, None), out_axes=-1)(s, v[0], w.T, m[0])
    for a, b in zip(want, got):
        np.testing.assert_array_equal(np.asarray(a), np.moveaxis(np.asarray(b), -1, 0))
    ref = jax.vmap(_mixed, in_axes=(0, None, 0, None))(s, v[0], w, m[0])
    for a, b in zip(ref, half):
        np.testing.assert_array_equal(np.asarray(a), np.moveaxis(np.asarray(b), -1, 0))
    # the context restores JAX's own rules
    from jax._src.interpreters import batching
    from jax._src.lax import lax

    assert batching.fancy_primitive_batchers[lax.stack_p] is not run_axis._STATE["rules"][
        lax.stack_p]


def test_switched_off_by_the_environment(monkeypatch):
    monkeypatch.setenv("PTAUV_RUN_AXIS_LAST", "0")
    assert not run_axis.available()
    with run_axis.run_axis_last():  # a no-op then
        out = jax.vmap(lambda x: jnp.stack([x, 2 * x]))(jnp.arange(3.0))
    assert out.shape == (3, 2)


@pytest.mark.slow
@pytest.mark.parametrize("logs", [False, True])
def test_a_batch_with_the_run_axis_last_equals_the_run_major_form(monkeypatch, logs):
    """The fast form of a small batch (forced): results to rounding, integers and failures
    exact; and (metrics only) its compiled loop holds under half the run-major form's
    transposes (the programs the two runs compiled, from the compilation cache)."""
    monkeypatch.setattr(blocking, "SMALL_RUN_STEPS", 0)
    batch, mi = case1_batch(6)
    cfg = SimConfig(t_final=1.0, log_interval=0.05, pitch_limit_deg=60.0)
    last = engine.run_batch(batch, cfg, mi, logs=logs)
    monkeypatch.setitem(run_axis._STATE, "ok", False)  # JAX's own rules: the run-major form
    major = engine.run_batch(batch, cfg, mi, logs=logs)
    assert int(np.asarray(last.fail_code)[2]) != 0  # the pitch failure is detected
    for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(last),
                            jax.tree_util.tree_leaves(major)):
        a, b = np.asarray(a), np.asarray(b)
        if a.dtype.kind in "iub":
            np.testing.assert_array_equal(a, b, err_msg=jax.tree_util.keystr(path))
        else:  # an ulp or two of each value's own size (the observer's states are ~6)
            finite = np.abs(b[np.isfinite(b)])
            scale = finite.max() if finite.size else 0.0
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13 * max(scale, 1e-300),
                                       err_msg=jax.tree_util.keystr(path))
    if logs:
        return
    monkeypatch.setitem(run_axis._STATE, "ok", True)
    leaves = jax.tree_util.tree_leaves(batch)

    def transposes(minor: bool) -> int:  # the arguments run_batch passed (engine.run_batch)
        text = engine._run_batch.lower(batch, engine.compiled_config(cfg), mi, False,
                                       (0,) * len(leaves), 6, False,
                                       jnp.asarray(cfg.n_steps, dtype=int), fast=True,
                                       minor=minor).compile().as_text()
        return text.count("transpose(")

    n_last, n_major = transposes(True), transposes(False)
    assert n_last < n_major / 2, (n_last, n_major)


def test_workers_must_share_the_choice(monkeypatch):
    """A worker that traces batches run-major computes other last bits: the environment a
    sweep compares between client and workers holds the choice."""
    from ptauv.jax_config import EnvironmentMismatch, check_environment, environment

    monkeypatch.delenv("PTAUV_RUN_AXIS_LAST", raising=False)
    mine = environment()
    monkeypatch.setenv("PTAUV_RUN_AXIS_LAST", "0")
    theirs = environment()
    assert mine["run_axis_last"] and not theirs["run_axis_last"]
    with pytest.raises(EnvironmentMismatch, match="run_axis_last"):
        check_environment(mine, theirs, "worker w")


def test_overlapping_contexts_in_two_threads_restore_jaxs_rules():
    """The first thread in saves JAX's rules, the last one out restores them, whatever the
    order in which they leave."""
    import threading

    from jax._src.interpreters import batching
    from jax._src.lax import lax

    assert run_axis.available()
    before = batching.fancy_primitive_batchers[lax.stack_p]
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    seen = []

    def first():
        with run_axis.run_axis_last():
            a_in.set()
            b_in.wait(10)
        a_out.set()

    def second():
        a_in.wait(10)
        with run_axis.run_axis_last():
            b_in.set()
            a_out.wait(10)  # the first thread leaves while this one is inside
            seen.append(batching.fancy_primitive_batchers[lax.stack_p] is not before)

    ts = [threading.Thread(target=first), threading.Thread(target=second)]
    for t in ts:
        t.start()
    for t in ts:
        t.join(20)
    assert seen == [True]  # still swapped for the thread inside
    assert batching.fancy_primitive_batchers[lax.stack_p] is before
