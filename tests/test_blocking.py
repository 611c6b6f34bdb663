"""Large batches in blocks of one compiled program (ptauv.sim.blocking, issue 23)."""

import dataclasses

import jax
import numpy as np
import pytest
from helpers import case1_batch

from ptauv import SimConfig
from ptauv.sim import blocking, engine
from ptauv.sim.engine import run_batch


def _runs(tree, sel):
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[sel], tree)


def _leaves(res):
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(res)]


CFG = SimConfig(t_final=0.6, log_interval=0.05, pitch_limit_deg=60.0)


@pytest.mark.slow
@pytest.mark.parametrize("logs", [False, True])
def test_a_blocked_batch_is_its_blocks_run_alone(logs):
    """11 runs in blocks of 4 (the last padded): every run's result is, bit for bit, the one it
    has in a batch of its own block's runs (the same compiled program), and (metrics only)
    equal to the unsplit batch's up to the rounding of the metrics' small reductions."""
    batch, mi = case1_batch(11)
    blocked = run_batch(batch, CFG, mi, logs=logs, block=4)
    assert list(np.asarray(blocked.fail_code)) == [0, 0, 2] + [0] * 8  # a pitch failure too
    for a in _leaves(blocked):
        assert a.shape[0] == 11
    for start in (0, 4):  # the full blocks
        sel = np.arange(start, start + 4)
        alone = run_batch(_runs(batch, sel), CFG, _runs(mi, sel), logs=logs, block=4)
        for a, b in zip(_leaves(blocked), _leaves(alone), strict=True):
            np.testing.assert_array_equal(a[sel], b)
    flipped = np.arange(7, 3, -1)  # and a run's result does not depend on its place in a block
    alone = run_batch(_runs(batch, flipped), CFG, _runs(mi, flipped), logs=logs, block=4)
    for a, b in zip(_leaves(blocked), _leaves(alone), strict=True):
        np.testing.assert_array_equal(a[flipped], b)
    last = np.array([8, 9, 10, 10])  # the padded block: its first three runs are the batch's
    alone = run_batch(_runs(batch, last), CFG, _runs(mi, last), logs=logs, block=4)
    for a, b in zip(_leaves(blocked), _leaves(alone), strict=True):
        np.testing.assert_array_equal(a[8:], b[:3])
    if logs:
        return
    whole = run_batch(batch, CFG, mi, logs=logs, block=0)
    for a, b in zip(_leaves(blocked), _leaves(whole), strict=True):
        if np.issubdtype(a.dtype, np.floating):
            np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)
        else:
            np.testing.assert_array_equal(a, b)


def test_blocks_share_one_program_and_the_default_block(monkeypatch):
    """Batches of 9 and 13 runs in blocks of at most 5 (2 and 3 blocks of 5) compile one
    program; the default block depends on the precision and is 0 off the CPU; a bad block or a
    leaf without the run axis is refused; the split itself."""
    batch, mi = case1_batch(13)
    cfg = SimConfig(t_final=0.4, log_interval=0.04)  # a program no other test compiles
    before = engine._run_batch._cache_size()
    run_batch(_runs(batch, np.arange(9)), cfg, _runs(mi, np.arange(9)), logs=False, block=5)
    run_batch(batch, cfg, mi, logs=False, block=5)
    assert engine._run_batch._cache_size() - before == 1
    assert blocking.block_runs(SimConfig()) == blocking.BLOCK_RUNS
    f32 = SimConfig(precision="float32")
    assert blocking.block_runs(f32) == 2 * blocking.BLOCK_RUNS
    with monkeypatch.context() as mp:  # an accelerator: one program for the whole batch
        mp.setattr(jax, "default_backend", lambda: "gpu")
        assert blocking.block_runs(SimConfig()) == blocking.block_runs(f32) == 0
    with pytest.raises(ValueError, match="block"):
        blocking.run_in_blocks(lambda b, m: b, batch, mi, 13, 0)
    with pytest.raises(ValueError, match=r"leading axis of 13 runs; one has shape \(12"):
        blocking.run_in_blocks(lambda b, m: b, batch, _runs(mi, np.arange(12)), 13, 4)

    calls = []

    def fake(b, m):  # the split itself: consecutive blocks, the last padded with the last run
        calls.append(np.asarray(b.eta0)[:, 0])
        return {"x": np.asarray(b.eta0)[:, 0]}

    out = blocking.run_in_blocks(fake, batch, mi, 13, 5)
    assert [len(c) for c in calls] == [5, 5, 5]
    np.testing.assert_array_equal(calls[2][3:], [calls[2][2]] * 2)
    calls.clear()  # near-equal blocks: 200 runs in blocks of at most 128 are 2 × 100
    big = _runs(batch, np.zeros(200, dtype=int))
    blocking.run_in_blocks(fake, big, None, 200, 128)
    assert [len(c) for c in calls] == [100, 100]
    np.testing.assert_array_equal(np.asarray(out["x"]), np.asarray(batch.eta0)[:, 0])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["shared leaves", "float32"])
def test_shared_leaves_and_float32_in_blocks(kind):
    """share=True takes the whole batch's pattern of shared leaves for every block (one
    program), and a float32 batch splits as a float64 one: each equals its unsplit batch."""
    batch, mi = case1_batch(7)
    cfg = CFG if kind == "shared leaves" else dataclasses.replace(CFG, precision="float32")
    kw = {"share": kind == "shared leaves"}
    blocked = run_batch(batch, cfg, mi, logs=False, block=3, **kw)
    whole = run_batch(batch, cfg, mi, logs=False, block=0, **kw)
    for a, b in zip(_leaves(blocked), _leaves(whole), strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape and a.dtype != np.float32
        if np.issubdtype(a.dtype, np.floating):
            np.testing.assert_allclose(a, b, rtol=1e-14 if kw["share"] else 2.4e-7, atol=1e-15)
        else:
            np.testing.assert_array_equal(a, b)


def test_the_whole_batch_chooses_the_form(monkeypatch):
    """The program's form (``blocking.fast_form``) is decided once, from the whole batch's runs
    and its compiled horizon, for every block and logged or not; a bad ``block`` is refused."""
    calls = []

    class Stop(Exception):
        pass

    def spy(*a, **kw):  # records (runs in the program, form) and compiles nothing
        calls.append((a[5], kw["fast"]))
        raise Stop

    monkeypatch.setattr(engine, "_run_batch", spy)
    batch, mi = case1_batch(11)
    cfg = SimConfig(t_final=0.59, log_interval=0.118)  # compiled for 255 × 118 steps
    n = engine.compiled_config(cfg).n_steps
    assert 4 * n <= blocking.SMALL_RUN_STEPS < 11 * n
    for logs in (False, True):
        for runs, block, fast in ((11, 4, True), (11, 0, True), (4, 4, False), (4, 0, False)):
            calls.clear()
            sel = np.arange(runs)
            with pytest.raises(Stop):
                run_batch(_runs(batch, sel), cfg, _runs(mi, sel), logs=logs, block=block)
            assert calls == [(4 if block else runs, fast)], (logs, runs, block)
    for bad in (-1, True, 2.5):
        with pytest.raises(ValueError, match="block = "):
            run_batch(batch, cfg, mi, block=bad)
