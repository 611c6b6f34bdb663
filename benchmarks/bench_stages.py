"""The RK4 stages as one loop over a single copy of the closed loop (``rk4_step(loop=True)``,
single runs) against the written-out stages (``loop=False``, batches), issue 23.

    taskset -c 1 python benchmarks/bench_stages.py [--presets case1_ic1_tc15,bluerov2_heavy]
        [--batch]

Run it once with and once without ``XLA_FLAGS=--xla_cpu_use_fusion_emitters=false`` (the
CLI's and the test suite's flag): per preset, the first call (trace + compile + a 4 s run, no
compilation cache) and the best of 5 runs of 4 s, both forms in this process; ``--batch``
adds the example sweep's first metrics-only chunk (125 runs × 30 s) in both forms.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", "")  # measure compiles, not cache loads


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--presets", default="case1_ic1_tc15,bluerov2_heavy")
    ap.add_argument("--batch", action="store_true")
    args = ap.parse_args()
    import functools

    import jax

    import ptauv
    from ptauv import integrate
    from ptauv.scenario import load_scenario
    from ptauv.sim import engine

    print(f"XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
    for loop in (True, False):
        # every RK4 step of the engine in one form (single runs and batches alike)
        engine.rk4_step = functools.partial(lambda *a, lp, **k: integrate.rk4_step(
            *a, **{**k, "loop": lp}), lp=loop)
        engine.run_compiled.clear_cache()
        engine._run_batch.clear_cache()
        form = "loop" if loop else "written out"
        for name in args.presets.split(","):
            spec = load_scenario(name)
            cfg = dataclasses.replace(spec.config, t_final=4.0)
            t0 = time.perf_counter()
            jax.block_until_ready(ptauv.run(spec.scenario, cfg))
            first = time.perf_counter() - t0
            best = 1e9
            for _ in range(5):
                t0 = time.perf_counter()
                jax.block_until_ready(ptauv.run(spec.scenario, cfg))
                best = min(best, time.perf_counter() - t0)
            print(f"{form:12s} {name}: first call {first:.2f} s, run "
                  f"{best / cfg.n_steps * 1e6:.2f} us/step", flush=True)
        if args.batch:
            from ptauv.sweep import load_sweep
            from ptauv.sweep.worker import run_chunk

            sw = load_sweep(os.path.join(os.path.dirname(__file__), "..", "examples",
                                         "sweep_case1_1000.toml"))
            cell, a, b = sw.chunks()[1]
            run_chunk(sw, cell, a, b)  # compile
            t0 = time.perf_counter()
            run_chunk(sw, cell, a, b)
            print(f"{form:12s} sweep chunk {a}-{b}: {time.perf_counter() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main()
