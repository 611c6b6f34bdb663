"""Large batches run as cache-sized blocks of one compiled program (issue 23).

A batch of ``n`` runs steps every run together: each of the ~190 kernels of an RK4 step reads
and writes arrays of ``n`` values. Past ~128 float64 runs those arrays leave the core's L2
cache and every kernel waits on memory; below a few dozen runs the fixed cost of calling each
kernel is shared by too few runs. Measured on the project's 2-core AMD EPYC (one core, Case 1
metrics-only batches of 2 s, ``benchmarks/bench_batch.py``; ``benchmarks/RESULTS.md``): 16 runs
2.3–2.7 µs per run-step, 32 runs 1.8, 64 runs 1.4–1.5, 128 runs 1.4–1.9, 512 runs 1.9–2.0,
1,024 runs 1.8–2.0; a 1,024-run batch in blocks of 64 / 96 / 128 / 192 / 256: 1.54 / 1.45 /
1.41 / 1.58 / 1.61 against 1.95 unsplit (float32 in blocks of 128 / 256 / 512: 1.05 / 1.01 /
1.01 against 1.22).

So :func:`ptauv.sim.engine.run_batch` runs a batch larger than :func:`block_runs` as
consecutive, near-equal blocks of at most that many runs (``ceil(n / block_runs)`` blocks; the
last padded by repeating the batch's last run, whose results are dropped: at most one run per
block is padding, so a sweep chunk of 200 runs is two blocks of 100, not 2 × 128), all through
one compiled program, and joins the results on the host. The whole batch chooses the program's
form (:func:`fast_form`), so a split batch is computed as the unsplit one would be. The runs of
a batch are independent and a run's result does not depend on its place in a block (tested);
XLA vectorises some small reductions (the position/attitude norms of the online metrics)
differently for different batch sizes, which moves those metrics by at most an ulp against a
batch of another size, as before (measured). Joining holds a blocked batch's results about
twice (the blocks' and the joined copy, one leaf at a time).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

BLOCK_RUNS = 128
"""Runs per block of a float64 batch (the measured optimum above; a float32 block holds twice
as many, the same bytes). Machine-dependent: ``run_batch(..., block=N)`` overrides it."""


SMALL_RUN_STEPS = 2 ** 18
"""A batch program of at most this many run-steps (runs × compiled steps) is compiled in the
single run's form (see :func:`fast_form`)."""


def fast_form(size: int | None, n_steps: int) -> bool:
    """Whether a batch program of ``size`` runs and ``n_steps`` compiled steps is traced in the
    batch's fast form (the RK4 stages written out, vectorisable float64 sin/cos, the fractional
    powers behind conditionals: ``sim.engine.simulate_pure``) rather than in the single run's
    form (the stages as a loop over one copy of the closed loop, XLA's sin/cos, the powers
    inline). The fast form runs a Case 1 batch of 8–128 runs about twice as fast per run-step
    but compiles in about twice the time (Case 1 4.1–5.9 s against 2.0–2.9 s, the BlueROV2
    Heavy with its thrusters 15–18 s against 7.3 s, where the single run's form also runs
    faster; ``benchmarks/RESULTS.md``): below :data:`SMALL_RUN_STEPS` run-steps (8 runs × 32 s
    of Case 1 at 1 ms) the run costs at most ~0.5 s more on the project's machine, while the
    compile saves 2–10 s on every cold cache. ``run_batch`` asks with the whole batch's size
    and its compiled horizon's steps (:func:`ptauv.sim.engine.compiled_config`), logged or not,
    so a sweep chunk takes one form whether or not it keeps trajectories; ``simulate_pure``
    called directly (the tuner, the falsifier) with its own ``size`` and horizon.
    ``size=None`` (unknown): the fast form."""
    return size is None or size * n_steps > SMALL_RUN_STEPS


def batch_axes(batch: Any, varying: Any = ()) -> tuple[int | None, ...]:
    """Per leaf of a stacked batch: 0 where its runs differ, ``None`` where every run holds the
    same value (compared exactly; NaN counts as differing) and the leaf is not in ``varying``
    (leaf indices that are always treated as per run, so a chunk whose draws happen to be
    equal compiles to the same program as the others)."""
    force = set(varying)
    out = []
    for i, leaf in enumerate(jax.tree_util.tree_leaves(batch)):
        a = np.asarray(leaf)
        same = a.ndim > 0 and a.shape[0] > 0 and bool(np.all(a == a[:1]))
        out.append(None if same and i not in force else 0)
    return tuple(out)


def block_runs(cfg: Any) -> int:
    """Runs per block for ``cfg``'s precision: :data:`BLOCK_RUNS` for float64, twice that for
    float32 (half the bytes per value); 0 (one program for the whole batch) where JAX's default
    backend is not the CPU — a GPU wants every run in one program, and the cache argument above
    is the CPU's."""
    if jax.default_backend() != "cpu":
        return 0
    return BLOCK_RUNS * (2 if getattr(cfg, "precision", "float64") == "float32" else 1)


def _take(tree: Any, sel: np.ndarray) -> Any:
    """The runs ``sel`` of a tree whose every leaf has a leading run axis."""
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[sel], tree)


def run_in_blocks(fn: Callable[[Any, Any], Any], batch: Any, metrics: Any, size: int,
                  block: int) -> Any:
    """``fn(sub_batch, sub_metrics)`` on consecutive near-equal blocks of at most ``block`` runs
    of ``batch`` and ``metrics`` (leaves with a leading axis of ``size`` runs; ``metrics`` may be
    None), the last block padded with copies of the last run; returns the results joined along
    the run axis and cut to ``size`` runs, as JAX arrays. Every block is dispatched before any
    result is read, so the blocks run back to back."""
    if block <= 0 or size <= 0:
        raise ValueError(f"block ({block}) and size ({size}) must be positive")
    for leaf in jax.tree_util.tree_leaves((batch, metrics)):
        if np.ndim(leaf) == 0 or np.shape(leaf)[0] != size:
            raise ValueError(f"every leaf of a batch and of its metric inputs needs a leading "
                             f"axis of {size} runs; one has shape {np.shape(leaf)}")
    n_blocks = -(-size // block)
    per = -(-size // n_blocks)  # near-equal blocks: at most one padded run per block
    index = np.minimum(np.arange(n_blocks * per), size - 1)
    parts = [fn(_take(batch, sel), _take(metrics, sel)) for sel in np.split(index, n_blocks)]
    flat = [jax.tree_util.tree_flatten(p) for p in parts]
    tdef = flat[0][1]
    columns = [list(c) for c in zip(*(lv for lv, _ in flat))]
    del parts, flat
    joined = []
    for col in columns:  # one leaf at a time, each block's buffers released after it
        joined.append(jnp.asarray(np.concatenate([np.asarray(x) for x in col])[:size]))
        col.clear()
    return jax.tree_util.tree_unflatten(tdef, joined)
