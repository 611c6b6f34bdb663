"""Sweep benchmark: the example 1,000-run Case 1 sweep (30 s at dt = 1 ms each), in-process and on
a LocalCluster of 2 worker processes. Prints runs/s and simulated steps/s (wall clock, compile
included, as a user experiences it).

Run: ``python benchmarks/bench_sweep.py [--file examples/sweep_case1_1000.toml] [--modes 0,2]``
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--file", default=str(Path(__file__).parents[1] / "examples" /
                                           "sweep_case1_1000.toml"))
    ap.add_argument("--modes", default="0,2", help="worker counts; 0 = in-process")
    args = ap.parse_args()

    import jax

    import ptauv
    from ptauv.sweep import load_sweep, run_sweep

    sw = load_sweep(args.file)
    cfg_steps = sw.base.config.n_steps
    print(f"# ptauv {ptauv.__version__}, jax {jax.__version__}, python "
          f"{platform.python_version()}, {os.cpu_count()} CPUs; sweep {sw.spec.name}: "
          f"{sw.n_runs} runs x {cfg_steps} steps, chunk {sw.spec.chunk_size}")
    for w in [int(x) for x in args.modes.split(",")]:
        out = Path(tempfile.mkdtemp(prefix="ptauv-bench-sweep-"))
        try:
            t0 = time.perf_counter()
            table = run_sweep(sw, out, workers=w, progress=False, log=lambda s: None)
            el = time.perf_counter() - t0
        finally:
            shutil.rmtree(out, ignore_errors=True)
        label = "in-process" if w == 0 else f"LocalCluster {w} workers"
        n = len(table)
        print(f"{label}: {n} runs in {el:.1f} s -> {n / el:.2f} runs/s, "
              f"{n * cfg_steps / el:,.0f} steps/s; within bound {table['within_bound'].mean():.3f}")


if __name__ == "__main__":
    main()
