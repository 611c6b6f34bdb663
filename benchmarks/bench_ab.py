"""Paired in-process A/B of a batch with and without one of issue 23's trace-time changes::

    taskset -c 1 python benchmarks/bench_ab.py [--change log|materialized] [--pairs 30]
        [--preset NAME] [--n 128] [--horizon 2] [--precision float64] [--study]

``--change log``: XLA's float64 ``log`` against ``ptauv.model.trig.log`` (fdlibm's, in JAX
operations) behind the fractional powers; ``--change materialized``: a fast-form batch without
against with ``ptauv.control.pt.materialized`` (τ_c, sat(τ_c) and f_l computed once). The
batch: ``--preset`` (default: the paper's Case 1, IC1) with its initial state drawn ±0.2 around
the preset's (seed 0), metrics only, as one chunk of ``ptauv sweep`` runs it; it must be larger
than ``ptauv.sim.blocking.SMALL_RUN_STEPS`` run-steps to be in the fast form the changes live in.

Both programs are compiled ahead of time (``jax.jit(...).lower(...).compile()``, JAX's caches
cleared in between: ``lax.cond`` caches its branches' jaxprs, so a second trace would reuse the
first's), then called alternately ``--pairs`` times. On the 2-core VM a process's speed swings
by up to 2.5× within seconds (the C yardstick measured 2.9–8.5 µs per step within one hour), so
timings of separate processes cannot resolve a 10 % change; the ratio of two calls a second
apart can. Prints the minimum, 10th percentile and median µs per run-step of each, the median
and quartiles of the paired ratios (the change's program over the one without), and the largest
difference between their results.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--change", default="log", choices=("log", "materialized"))
    ap.add_argument("--pairs", type=int, default=30)
    ap.add_argument("--preset", default=None, help="a preset's name (default: Case 1, IC1)")
    ap.add_argument("--n", type=int, default=128, help="runs in the batch")
    ap.add_argument("--horizon", type=float, default=2.0, help="simulated seconds per run")
    ap.add_argument("--precision", default="float64", choices=("float64", "float32"))
    ap.add_argument("--study", action="store_true", help="the study commands' flags")
    args = ap.parse_args()
    from ptauv.jax_config import use_fast_compile_flags

    use_fast_compile_flags(study=args.study)
    import jax
    import jax.numpy as jnp
    import numpy as np

    import ptauv
    from ptauv import stack
    from ptauv.control import pt
    from ptauv.model import trig
    from ptauv.scenario import load_scenario
    from ptauv.sim import blocking, engine
    from ptauv.sim.online import metric_inputs

    n = args.n
    if args.preset is None:
        scn, tol = ptauv.Scenario(), (0.01, 0.01, 0.01, 0.005, 0.005)
    else:
        spec = load_scenario(args.preset)
        scn, tol = spec.scenario, spec.metrics.tol
    rng = np.random.default_rng(0)
    batch = stack([scn] * n)
    eta0 = np.asarray(batch.eta0)
    batch = dataclasses.replace(batch, eta0=eta0 + rng.uniform(-0.2, 0.2, eta0.shape))
    mi = metric_inputs([scn] * n, tol)
    cfg = ptauv.SimConfig(t_final=args.horizon, log_interval=args.horizon / 10,
                          precision=args.precision)
    if not blocking.fast_form(n, engine.compiled_config(cfg).n_steps):
        raise SystemExit(f"{n} runs × {cfg.n_steps} steps is a small batch (single run's form, "
                         "without either change): raise --n or --horizon")
    jitted, static = engine._run_batch, (1, 3, 4, 5, 6)

    class Ahead:
        """Stands in for ``engine._run_batch``: compiles on its first call, then runs that."""

        def __init__(self) -> None:
            self.compiled = None

        def __call__(self, *a, **k):
            if self.compiled is None:
                jax.clear_caches()
                self.compiled = jitted.lower(*a, **k).compile()
            return self.compiled(*[x for i, x in enumerate(a) if i not in static])

    module, attr = (trig, "log") if args.change == "log" else (pt, "materialized")
    own = getattr(module, attr)
    without = jnp.log if args.change == "log" else (lambda x: x)
    variants = {"without": (without, Ahead()), "with": (own, Ahead())}

    def call():
        return jax.block_until_ready(ptauv.run_batch(batch, cfg, metrics=mi, logs=False))

    out = {}
    try:
        for name, (fn, ahead) in variants.items():
            setattr(module, attr, fn)
            engine._run_batch = ahead
            t0 = time.perf_counter()
            out[name] = call()
            print(f"{name} {args.change}: first call (trace + compile) "
                  f"{time.perf_counter() - t0:.2f} s")
        setattr(module, attr, own)
        us: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.pairs):
            for name, (_, ahead) in variants.items():
                engine._run_batch = ahead
                t0 = time.perf_counter()
                call()
                us[name].append((time.perf_counter() - t0) / (n * cfg.n_steps) * 1e6)
    finally:
        setattr(module, attr, own)
        engine._run_batch = jitted
    for name, v in us.items():
        v = sorted(v)
        print(f"{name} {args.change}: min {v[0]:.3f}, p10 {v[len(v) // 10]:.3f}, median "
              f"{statistics.median(v):.3f} µs per run-step")
    r = sorted(b / a for a, b in zip(us["without"], us["with"]))
    print(f"paired ratio with / without {args.change}: median {statistics.median(r):.3f}, "
          f"quartiles {r[len(r) // 4]:.3f} … {r[3 * len(r) // 4]:.3f} ({args.pairs} pairs, "
          f"{args.preset or 'Case 1'}, {n} × {args.horizon:g} s, {args.precision}"
          f"{', study flags' if args.study else ''})")
    with np.errstate(invalid="ignore"):  # inf − inf where a metric is infinite in both
        diff = max(float(np.nanmax(np.abs(np.asarray(a, float) - np.asarray(b, float)),
                                   initial=0.0))
                   for a, b in zip(*(jax.tree_util.tree_leaves(o) for o in out.values()))
                   if np.size(a) and np.asarray(a).dtype.kind == "f")
    print(f"largest difference between their results: {diff:.3g}")


if __name__ == "__main__":
    main()
