"""One Case 1 sweep batch, alone in its process: µs per run-step and the ratio to the C loop.

``bench_core.py`` times many programs one after another in one process, and on the 2-core VM
the figures of one program then depend on what ran before it (measured: ±10 % between runs of
the same code). This script compiles and times a single program, so two versions of ptauv
can be compared by alternating processes on one core::

    taskset -c 1 python benchmarks/bench_batch.py [--n 128] [--horizon 2] [--precision float64]
    PYTHONPATH=/path/to/other/src taskset -c 1 python benchmarks/bench_batch.py   # the other

The batch is the paper's Case 1 scenario with initial states drawn around IC1 (seed 0), metrics
only (no trajectories), as one chunk of ``ptauv sweep`` runs it; best of ``--repeat`` calls after
the compiling one (``--logged``: with the trajectories instead). ``--c`` also runs the C
yardstick (``bench_core.c_reference``). ``bench_core.py`` runs its Case 1 batches through this
script, one process each.
"""

from __future__ import annotations

import argparse
import dataclasses
import time


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=128, help="runs in the batch")
    ap.add_argument("--horizon", type=float, default=2.0, help="simulated seconds per run")
    ap.add_argument("--precision", default="float64", choices=("float64", "float32"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--share", action="store_true", help="pass shared leaves once")
    ap.add_argument("--logged", action="store_true",
                    help="keep the trajectories (every log instant) instead of metrics only")
    ap.add_argument("--c", action="store_true", help="also time the C reference loop")
    ap.add_argument("--block", type=int, default=None,
                    help="runs per block (run_batch's block; default the library's, 0: none)")
    ap.add_argument("--xla-defaults", action="store_true",
                    help="XLA's default flags, not the ptauv command's (use_fast_compile_flags)")
    ap.add_argument("--study", action="store_true",
                    help="the study commands' flags (ptauv sweep / compare / worker: every loop "
                         "one kernel)")
    args = ap.parse_args()
    if not args.xla_defaults:  # what the ptauv command (--study: a sweep's workers) runs with
        from ptauv.jax_config import use_fast_compile_flags

        use_fast_compile_flags(study=args.study)

    import jax
    import numpy as np

    import ptauv
    from ptauv import stack
    from ptauv.sim.online import metric_inputs

    scn = ptauv.Scenario()
    n = args.n
    rng = np.random.default_rng(0)
    batch = stack([scn] * n)
    batch = dataclasses.replace(batch, eta0=np.asarray(batch.eta0)
                                + rng.uniform(-0.2, 0.2, (n, 5)))
    mi = metric_inputs([scn] * n, (0.01, 0.01, 0.01, 0.005, 0.005))
    cfg = ptauv.SimConfig(t_final=args.horizon, log_interval=args.horizon / 10,
                          precision=args.precision)

    def call() -> None:
        kw = {} if args.logged else {"metrics": mi, "logs": False, "share": args.share}
        jax.block_until_ready(ptauv.run_batch(batch, cfg, block=args.block, **kw))

    t0 = time.perf_counter()
    call()
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    us = best / (n * cfg.n_steps) * 1e6
    what = "logged" if args.logged else "metrics only" + (", shared leaves" if args.share else "")
    what += "" if args.block is None else f", block {args.block}"
    what += ", study flags" if args.study else ""
    line = (f"ptauv {ptauv.__version__} ({ptauv.__file__}): Case 1 batch {n} x "
            f"{args.horizon:g} s, {what}, {args.precision}: {us:.3f} us per run-step "
            f"(first call {first:.2f} s)")
    if args.c:
        from bench_core import c_reference

        c_us = c_reference()
        if c_us is not None:
            line += f"; C {c_us:.2f} us/step -> {c_us / us:.2f}x the C's steps/s"
    print(line)


if __name__ == "__main__":
    main()
