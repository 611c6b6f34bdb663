"""A Case 1 batch with XLA's float64 ``log`` against ``ptauv.model.trig.log`` (fdlibm's, in JAX
operations), paired in one process (issue 23)::

    taskset -c 1 python benchmarks/bench_log_ab.py [--pairs 30] [--study] [--n 128]

Both programs are compiled ahead of time (``jax.jit(...).lower(...).compile()``, JAX's caches
cleared in between: ``lax.cond`` caches its branches' jaxprs, so a second trace would reuse the
first's log), then called alternately ``--pairs`` times. On the 2-core VM a process's speed
swings by up to 2× within seconds (the C yardstick measured 3.2–8.4 µs per step within one
hour), so timings of separate processes cannot resolve a 10 % change; the ratio of two calls a
second apart can. Prints the minimum, 10th percentile and median µs per run-step of each, the
median and quartiles of the paired ratios, and the largest difference between their results.
The batch is ``bench_batch.py``'s (Case 1 around IC1, 2 s, metrics only).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=30)
    ap.add_argument("--n", type=int, default=128, help="runs in the batch")
    ap.add_argument("--study", action="store_true", help="the study commands' flags")
    args = ap.parse_args()
    from ptauv.jax_config import use_fast_compile_flags

    use_fast_compile_flags(study=args.study)
    import jax
    import jax.numpy as jnp
    import numpy as np

    import ptauv
    from ptauv import stack
    from ptauv.model import trig
    from ptauv.sim import engine
    from ptauv.sim.online import metric_inputs

    n = args.n
    scn = ptauv.Scenario()
    rng = np.random.default_rng(0)
    batch = stack([scn] * n)
    batch = dataclasses.replace(batch, eta0=np.asarray(batch.eta0)
                                + rng.uniform(-0.2, 0.2, (n, 5)))
    mi = metric_inputs([scn] * n, (0.01, 0.01, 0.01, 0.005, 0.005))
    cfg = ptauv.SimConfig(t_final=2.0, log_interval=0.2)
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

    variants = {"XLA's log": (jnp.log, Ahead()), "trig.log": (trig.log, Ahead())}

    def call():
        return jax.block_until_ready(ptauv.run_batch(batch, cfg, metrics=mi, logs=False))

    own_log, out = trig.log, {}
    try:
        for name, (log, ahead) in variants.items():
            trig.log, engine._run_batch = log, ahead
            t0 = time.perf_counter()
            out[name] = call()
            print(f"{name}: first call (trace + compile) {time.perf_counter() - t0:.2f} s")
        trig.log = own_log
        us: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(args.pairs):
            for name, (_, ahead) in variants.items():
                engine._run_batch = ahead
                t0 = time.perf_counter()
                call()
                us[name].append((time.perf_counter() - t0) / (n * cfg.n_steps) * 1e6)
    finally:
        trig.log, engine._run_batch = own_log, jitted
    for name, v in us.items():
        v = sorted(v)
        print(f"{name}: min {v[0]:.3f}, p10 {v[len(v) // 10]:.3f}, median "
              f"{statistics.median(v):.3f} µs per run-step")
    r = sorted(b / a for a, b in zip(*us.values()))
    print(f"paired ratio trig.log / XLA's log: median {statistics.median(r):.3f}, quartiles "
          f"{r[len(r) // 4]:.3f} … {r[3 * len(r) // 4]:.3f} ({args.pairs} pairs"
          f"{', study flags' if args.study else ''})")
    diff = max(float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float))))
               for a, b in zip(*(jax.tree_util.tree_leaves(o) for o in out.values()))
               if np.size(a) and np.asarray(a).dtype.kind == "f")
    print(f"largest difference between their results: {diff:.3g}")


if __name__ == "__main__":
    main()
