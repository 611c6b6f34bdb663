"""6-DOF vehicle benchmark: the BlueROV2 Heavy loop beside the paper's 5-DOF loop.

Prints, per loop, the first call (trace + compile + run) and the best-of-N throughput of a
single logged run and of a metrics-only batch, all at dt = 1 ms, with the ratio to the
hand-written C Case 1 loop of ``../shared/bench/`` when it can be built (that loop is the
5-DOF paper vehicle: for the 6-DOF rows the ratio is a yardstick, not a like-for-like
comparison). The loops:

- ``5dof``: the paper's Case 1, IC1, PT sliding mode + ``ptsmo`` observer (preset
  ``case1_ic1_tc15_ptsmo``);
- ``6dof``: the ``bluerov2_heavy`` preset without its thrusters (per-DOF torque box only);
- ``6dof+thr``: the ``bluerov2_heavy`` preset with its eight thrusters (fault-tolerant
  allocation every step).

The loops are compiled first and then timed alternately, so a noisy machine slows all of them
alike. Run: ``python benchmarks/vehicle6.py [--horizon 5] [--batch 32] [--repeat 5]`` (under
``taskset -c 0`` for per-core figures).
"""

from __future__ import annotations

import argparse
import platform
import time
from typing import Any


def scenarios() -> dict[str, Any]:
    """The three loops (name → :class:`~ptauv.scenario.ScenarioSpec`)."""
    from ptauv.scenario import load_scenario, parse_scenario

    d = load_scenario("bluerov2_heavy").to_dict()
    d.pop("thrusters")
    return {"5dof": load_scenario("case1_ic1_tc15_ptsmo"),
            "6dof": parse_scenario(d, "bluerov2_heavy without thrusters"),
            "6dof+thr": load_scenario("bluerov2_heavy")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--horizon", type=float, default=5.0, help="simulated seconds per run")
    ap.add_argument("--batch", type=int, default=32, help="runs in the metrics-only batch")
    ap.add_argument("--repeat", type=int, default=5, help="timed repetitions (best is kept)")
    args = ap.parse_args()

    import jax
    from bench_core import c_reference

    from ptauv.blocks import stack
    from ptauv.sim.config import SimConfig
    from ptauv.sim.engine import run, run_batch
    from ptauv.sim.online import metric_inputs

    cfg = SimConfig(t_final=args.horizon)
    steps = cfg.n_steps
    specs = scenarios()
    scns = {k: s.scenario for k, s in specs.items()}
    batches = {k: stack([s] * args.batch) for k, s in scns.items()}
    mis = {k: metric_inputs([s.scenario] * args.batch, s.metrics.tol) for k, s in specs.items()}

    def single(k: str) -> None:
        jax.block_until_ready(run(scns[k], cfg))

    def batch(k: str) -> None:
        jax.block_until_ready(run_batch(batches[k], cfg, mis[k], logs=False))

    first: dict[str, tuple[float, float]] = {}
    for k in scns:
        t0 = time.perf_counter()
        single(k)
        t1 = time.perf_counter()
        batch(k)
        first[k] = (t1 - t0, time.perf_counter() - t1)
    best = {k: [float("inf"), float("inf")] for k in scns}
    for _ in range(args.repeat):
        for k in scns:
            for j, fn in enumerate((single, batch)):
                t0 = time.perf_counter()
                fn(k)
                best[k][j] = min(best[k][j], time.perf_counter() - t0)
    c_us = c_reference(args.horizon)
    print(f"machine: {platform.machine()} {platform.processor() or ''}, Python "
          f"{platform.python_version()}, JAX {jax.__version__} ({jax.default_backend()}); "
          f"{steps} RK4 steps per run; batch {args.batch}")
    print(f"C Case 1 yardstick: {c_us:.2f} µs/step" if c_us else "C yardstick: not built")
    print("| loop | first call single / batch [s] | single [µs/step] | batch [µs/run-step] "
          "| single / C | batch / C |\n|---|---|---|---|---|---|")
    for k in scns:
        s_us = best[k][0] / steps * 1e6
        b_us = best[k][1] / steps / args.batch * 1e6
        r = (f"{s_us / c_us:.1f}× | {b_us / c_us:.1f}×" if c_us else "— | —")
        print(f"| {k} | {first[k][0]:.1f} / {first[k][1]:.1f} | {s_us:.1f} | {b_us:.1f} | {r} |")


if __name__ == "__main__":
    main()
