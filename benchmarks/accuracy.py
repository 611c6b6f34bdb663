"""Accuracy per cost: step-halving self-convergence of the presets' closed loops.

For each preset (30 s horizon) the final and the worst η over the run, logged every 0.1 s, are
compared with a reference at dt = 0.25 ms; the cost is the measured µs per simulated second.
Run: ``python benchmarks/accuracy.py [PRESET ...]``.
"""

from __future__ import annotations

import sys
import time

import jax
import numpy as np


def main() -> None:
    import ptauv
    from ptauv.scenario import load_scenario

    names = sys.argv[1:] or ["case1_ic1_tc15", "case1_ic1_tc15_levant", "case1_ic1_tc15_ptsmo",
                             "case2_ic1_tc15"]
    dts = (4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4)
    print("| preset | dt [ms] | max ‖η − η_ref‖∞ over 30 s [m, rad] | run time per simulated s "
          "[ms] |\n|---|---|---|---|")
    for name in names:
        spec = load_scenario(name)
        runs = {}
        for dt in dts:
            cfg = spec.with_config(dt=dt, t_final=30.0, log_interval=0.1).config
            res = ptauv.run(spec.scenario, cfg)
            jax.block_until_ready(res)
            t0 = time.perf_counter()
            res = jax.block_until_ready(ptauv.run(spec.scenario, cfg))
            el = time.perf_counter() - t0
            runs[dt] = (np.asarray(res.logs["eta"]), el / 30.0 * 1e3)
        ref = runs[dts[-1]][0]
        for dt in dts[:-1]:
            eta, ms = runs[dt]
            print(f"| {name} | {dt * 1e3:g} | {np.max(np.abs(eta - ref)):.1e} | {ms:.1f} |")


if __name__ == "__main__":
    main()
