"""Batching with the run axis last: a batch's per-run vectors laid out component-major.

Under ``jax.vmap`` JAX puts the run axis first wherever two operands disagree on where it is
(``broadcast_batcher``, ``concatenate``, ``select_n``, ``stack`` with an unbatched operand,
``cond``), while its ``stack`` rule puts it last when every operand is batched alike. The
closed loop builds most 5-vectors by stacking per-run scalars, so a batch's program mixes
component-major (``[5, runs]``) and run-major (``[runs, 5]``) arrays, and XLA's CPU kernels
read one of them with a stride wherever they meet: 57 % of a float64 Case 1 batch's time, 70 %
in float32, was spent in kernels that read a transposed operand
(``benchmarks/profile_kernels.py``; ``benchmarks/RESULTS.md``, issue 23, tenth and eleventh
parts).

:func:`run_axis_last` swaps those five batching rules, while a batch's closed loop is traced,
for rules that put the run axis last instead (the semantics of each operation are unchanged:
only where the run axis sits in the arrays differs). The simulator then carries the batch's
state as ``(state, runs)`` (:func:`ptauv.sim.engine.simulate_pure`), and the loop's kernels
read contiguous rows. Results agree with the run-major program to rounding (Case 1, 128 runs ×
30 s: η within 2.4e-22 m, observer states within 2.7e-15, every integer equal).

The rules replaced are JAX internals (``jax._src.interpreters.batching``). :func:`available`
checks, once per process, that this JAX has them with the signatures written for (jax 0.10)
and, on a JAX version the test suite has not checked (:data:`TESTED_JAX`), that a probe
function batched under the new rules equals its ordinary ``vmap`` exactly; anywhere else the
simulator keeps the ordinary form (slower, same results to rounding).
``PTAUV_RUN_AXIS_LAST=0`` switches it off.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np

_STATE: dict[str, Any] = {}

TESTED_JAX = frozenset({"0.10.2"})
"""JAX versions whose batching internals ``tests/test_run_axis.py`` checks these rules against
(there :func:`available` trusts them; any other version runs the probe first, ~0.7 s)."""


def _internals() -> dict[str, Any] | None:
    """The JAX internals the rules need, or None where this JAX differs from jax 0.10's."""
    try:
        from jax._src import core
        from jax._src.interpreters import batching
        from jax._src.lax import lax
        from jax._src.lax.control_flow import conditionals
    except ImportError:
        return None
    table = getattr(batching, "fancy_primitive_batchers", None)
    needed = ("broadcast_batcher", "moveaxis", "batch_jaxpr", "batch_jaxpr_axes")
    prims = [getattr(lax, n, None) for n in ("concatenate_p", "select_n_p", "stack_p")]
    cond_p = getattr(conditionals, "cond_p", None)
    if (not isinstance(table, dict) or any(not hasattr(batching, n) for n in needed)
            or any(p is None for p in prims) or cond_p is None
            or any(p not in table for p in (*prims, cond_p))):
        return None
    params = list(inspect.signature(batching.broadcast_batcher).parameters)
    if params[:4] != ["prim", "axis_data", "args", "dims"]:
        return None
    return {"core": core, "batching": batching, "lax": lax, "cond_p": cond_p, "table": table}


def _to_last(lax: Any, batching: Any, x: Any, d: int | None, size: int | None) -> Any:
    """``x`` with its run axis moved to the end; unbatched: a trailing axis of ``size`` (or of
    length 1 where ``size`` is None, for the primitive's own broadcasting)."""
    if d is not None:
        return batching.moveaxis(x, d, np.ndim(x) - 1)
    if size is None:
        return lax.expand_dims(x, (np.ndim(x),))
    return lax.broadcast_in_dim(x, np.shape(x) + (size,), tuple(range(np.ndim(x))))


def _rules(m: dict[str, Any]) -> dict[Any, Any]:
    """The replacement rules, keyed by primitive."""
    core, batching, lax, cond_p = m["core"], m["batching"], m["lax"], m["cond_p"]
    table = m["table"]
    original_cond = table[cond_p]

    def broadcast(prim: Any, axis_data: Any, args: Any, dims: Any, **params: Any) -> Any:
        if all(d is None for d in dims):
            out = prim.bind(*args, **params)
            return (out, [None] * len(out)) if prim.multiple_results else (out, None)
        shape, dim = next((x.shape, d) for x, d in zip(args, dims) if d is not None)
        if all(core.definitely_equal_shape(shape, x.shape) and d == dim
               for x, d in zip(args, dims) if np.ndim(x)):
            out = prim.bind(*args, **params)
            return (out, (dim,) * len(out)) if prim.multiple_results else (out, dim)
        per_run = [np.ndim(x) - (d is not None) for x, d in zip(args, dims)]
        rank = max(per_run)
        new = []
        for x, d, r in zip(args, dims, per_run):
            if d is None and np.ndim(x) == 0:  # a scalar constant: the primitive broadcasts it
                new.append(x)
                continue
            y = _to_last(lax, batching, x, d, None)
            if r < rank:  # a lower per-run rank: leading axes of 1 (NumPy broadcasting)
                y = lax.expand_dims(y, tuple(range(rank - r)))
            new.append(y)
        out = prim.bind(*new, **params)
        return (out, (rank,) * len(out)) if prim.multiple_results else (out, rank)

    def concatenate(axis_data: Any, vals: Any, dims: Any, *, dimension: int) -> Any:
        if all(d is None for d in dims):
            return lax.concatenate_p.bind(*vals, dimension=dimension), None
        ops = [_to_last(lax, batching, x, d, axis_data.size) for x, d in zip(vals, dims)]
        return lax.concatenate(ops, dimension), ops[0].ndim - 1

    def stack(axis_data: Any, vals: Any, dims: Any, *, axis: int) -> Any:
        if all(d is None for d in dims):
            return lax.stack_p.bind(*vals, axis=axis), None
        ops = [_to_last(lax, batching, x, d, axis_data.size) for x, d in zip(vals, dims)]
        return lax.stack_p.bind(*ops, axis=axis), ops[0].ndim

    def select(axis_data: Any, vals: Any, dims: Any, **params: Any) -> Any:
        which, *cases = vals
        wd, *cds = dims
        if all(d is None for d in dims):
            return lax.select_n_p.bind(which, *cases, **params), None
        if all(wd == d for d in cds) and np.shape(which) == np.shape(cases[0]):
            return lax.select_n(which, *cases), wd
        per = next(tuple(np.delete(np.shape(c), d)) if d is not None else tuple(np.shape(c))
                   for c, d in zip(cases, cds))
        full = per + (axis_data.size,)

        def last(x: Any, d: int | None) -> Any:
            if d is None:  # unbatched: the per-run shape, or a scalar `which`
                return lax.broadcast_in_dim(
                    x, full, tuple(range(np.ndim(x))) if np.ndim(x) == len(per) else ())
            y = batching.moveaxis(x, d, np.ndim(x) - 1)
            if y.shape != full:  # a per-run scalar `which` with vector cases
                y = lax.broadcast_in_dim(y, full, (len(full) - 1,))
            return y

        which = which if (wd is None and np.ndim(which) == 0) else last(which, wd)
        return lax.select_n(which, *[last(c, d) for c, d in zip(cases, cds)]), len(per)

    def cond(axis_data: Any, args: Any, dims: Any, *, branches: Any, **params: Any) -> Any:
        index, *ops = args
        index_dim, *op_dims = dims
        if (index_dim is not None or "branches_platforms" in params
                or any(b.effects for b in branches)):  # JAX's own rule (and its effect checks)
            return original_cond(axis_data, args, dims, branches=branches, **params)
        batched = [d is not None for d in op_dims]
        outs = [batching.batch_jaxpr(j, axis_data, batched, False)[1] for j in branches]
        out_batched = [any(b) for b in zip(*outs)]
        dest = [a.ndim if b else None for a, b in zip(branches[0].out_avals, out_batched)]
        new = tuple(batching.batch_jaxpr_axes(j, axis_data, list(op_dims), dest)[0]
                    for j in branches)
        return cond_p.bind(index, *ops, branches=new, **params), dest

    rules: dict[Any, Any] = {}
    for prim, rule in table.items():
        if isinstance(rule, functools.partial) and rule.func is batching.broadcast_batcher:
            rules[prim] = functools.partial(broadcast, rule.args[0])
    rules[lax.concatenate_p] = concatenate
    rules[lax.stack_p] = stack
    rules[lax.select_n_p] = select
    rules[cond_p] = cond
    return rules


_LOCK = threading.RLock()
_DEPTH = [0]
_SAVED: dict[Any, Any] = {}


@contextlib.contextmanager
def _swapped(m: dict[str, Any], rules: dict[Any, Any]) -> Iterator[None]:
    """The rules swapped in for as long as any thread is inside (a depth count under a lock:
    JAX's own rules are saved by the first to enter and restored by the last to leave)."""
    table = m["table"]
    with _LOCK:
        if _DEPTH[0] == 0:
            _SAVED.clear()
            _SAVED.update({p: table[p] for p in rules})
            table.update(rules)
        _DEPTH[0] += 1
    try:
        yield
    finally:
        with _LOCK:
            _DEPTH[0] -= 1
            if _DEPTH[0] == 0:
                table.update(_SAVED)
                _SAVED.clear()


def _probe(m: dict[str, Any], rules: dict[Any, Any]) -> bool:
    """The new rules give what ``vmap`` gives (to rounding) on a function using each of them."""
    import jax
    import jax.numpy as jnp

    def f(s: Any, v: Any, w: Any) -> Any:
        a = jnp.stack([s * 2.0, s + 1.0, s - v[0], v[1] * s, jnp.zeros_like(s) + 0.5])
        b = a * v + w / a - 1.0
        c = jnp.concatenate([b, jnp.where(b > 0, b, -b), jnp.ones(2)])
        d = jax.lax.cond(s.sum() == s.sum(), lambda u: jnp.abs(u) * 3.0, lambda u: u, b)
        return c * s + jnp.sum(b), jnp.where(s > 0.5, a, w), d, jnp.maximum(d, v)

    rng = np.random.default_rng(7)
    s, v, w = rng.random(6), rng.random((6, 5)), rng.random((6, 5))
    with jax.ensure_compile_time_eval():  # (also when asked inside a trace)
        want = jax.jit(jax.vmap(f))(s, v, w)
        with _swapped(m, rules):  # traced (so batched) under the new rules, then compiled
            got = jax.jit(jax.vmap(f, in_axes=(0, 1, 1), out_axes=-1))(s, v.T, w.T)
    # compiled: the two programs may contract multiply-adds differently (an ulp); a wrong
    # axis would be off by far more
    return all(np.allclose(np.asarray(a), np.moveaxis(np.asarray(b), -1, 0), rtol=1e-12,
                           atol=1e-12) for a, b in zip(want, got))


def available() -> bool:
    """Whether :func:`run_axis_last` applies here (this JAX has the internals it replaces and
    its probe passes; not with ``PTAUV_RUN_AXIS_LAST=0``). Checked once per process."""
    if os.environ.get("PTAUV_RUN_AXIS_LAST", "1").strip() == "0":
        return False
    if "ok" not in _STATE:
        m = _internals()
        ok, rules = False, None
        if m is not None:
            try:
                import jax

                rules = _rules(m)
                # the jax versions the test suite checks these rules on skip the probe (0.7 s)
                ok = jax.__version__ in TESTED_JAX or _probe(m, rules)
            except Exception:  # noqa: BLE001 - any failure: keep JAX's own rules
                ok = False
        _STATE["ok"] = ok
        _STATE["m"] = m
        _STATE["rules"] = rules if ok else None
    return bool(_STATE["ok"])


@contextlib.contextmanager
def run_axis_last() -> Iterator[None]:
    """While tracing inside this context, ``vmap`` keeps the run axis last where operands
    disagree (see the module docstring). Outside :func:`available` a no-op. The rules are
    process-wide while any thread is inside (a vmap traced meanwhile by another thread keeps
    the run axis last too: the same values, another layout); they are restored when the last
    thread leaves. Conditionals with effects (callbacks, ``debug.print``), a batched index or
    platform branches keep JAX's own rule. Not for ``shard_map``'s varying-axis checks."""
    if not available():
        yield
        return
    with _swapped(_STATE["m"], _STATE["rules"]):
        yield


def rk4_advance(rhs: Any, tdef: Any, leaves: Any, axes: Any, size: int, dt: float) -> Any:
    """The RK4 step of a batch carried as ``(state, runs)``, for a continuous loop without
    sensors or currents: ``rhs(scenario, t, x, vc=(), meas=(), held=None)`` is the simulator's
    per-run derivative; ``leaves``/``axes`` the batch's scenario leaves and their run axes.
    The leaves with per-run vectors are moved run-axis-last once, here, outside the loop (XLA's
    loop-invariant code motion does not hoist a transpose on its own). Returns
    ``advance(scenario, k, x, hold, vc, meas)`` (the simulator's signature; all but ``k`` and
    ``x`` are those of the continuous loop and unused)."""
    import jax
    import jax.numpy as jnp

    from ..integrate import rk4_step

    moved = [(x, None) if ax is None else
             ((jnp.moveaxis(x, 0, -1), np.ndim(x) - 1) if np.ndim(x) >= 2 else (x, 0))
             for x, ax in zip(leaves, axes)]
    lv, in_axes = [m[0] for m in moved], [m[1] for m in moved]

    def one(lv_: Any, t: Any, x: Any) -> Any:
        return rhs(jax.tree_util.tree_unflatten(tdef, lv_), t, x, vc=(), meas=(), held=None)[0]

    batched = jax.vmap(one, in_axes=(in_axes, None, 1), out_axes=1, axis_size=size)

    def f(t: Any, x: Any) -> tuple[Any, None]:
        with run_axis_last():
            return batched(lv, t, x), None

    def advance(s_: Any, k: Any, x: Any, hold: Any, vc: Any, meas: Any) -> Any:
        return rk4_step(f, k * dt, x, dt, with_aux=False, loop=False)[0]
    return advance
