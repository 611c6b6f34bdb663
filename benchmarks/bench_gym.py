"""Gymnasium environment throughput (issue 24): environment steps per second of the single
environment (a Python loop of ``env.step``, random actions and a ptauv controller as the
policy) and of the vector environment (one compiled, vmap-ed step with the autoreset inside)
for several numbers of copies. One environment step is 20 RK4 steps of the plant (50 Hz,
dt = 1 ms); episodes are drawn from examples/sweep_case1_1000.toml (30 s: the 200 steps
measured, 4 s, autoreset no copy).

    taskset -c 0 python benchmarks/bench_gym.py [--copies 1,16,64,256,1024] [--steps 200]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import date


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--copies", default="1,16,64,256,1024")
    ap.add_argument("--steps", type=int, default=200)
    args = ap.parse_args()
    import gymnasium as gym
    import jax
    import numpy as np

    import ptauv
    import ptauv.interop.gymnasium_env as ge
    from ptauv.jax_config import use_fast_compile_flags

    use_fast_compile_flags()
    sweep = os.path.join(os.path.dirname(__file__), "..", "examples", "sweep_case1_1000.toml")
    print(f"{date.today()} {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs visible, affinity {sorted(os.sched_getaffinity(0))}, "
          f"jax {jax.__version__}, gymnasium {gym.__version__}")
    rng = np.random.default_rng(0)

    env = ge.AUVTrackingEnv(sweep=sweep)
    env.reset(seed=1)
    env.step(np.zeros(5))  # compile
    t0 = time.perf_counter()
    for _ in range(args.steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 5))
        if term or trunc:
            env.reset()
    dt = (time.perf_counter() - t0) / args.steps
    print(f"single env, random actions: {1 / dt:8.0f} env steps/s ({dt * 1e3:.2f} ms/step)")

    env = ge.AUVTrackingEnv(scenario="case1_ic1_tc15_levant")
    pol = ge.ControllerPolicy()
    obs, _ = env.reset(seed=1)
    pol.reset(env)
    for _ in range(2):  # compile start() and step()
        obs, *_ = env.step(pol(obs))
    t0 = time.perf_counter()
    for _ in range(args.steps):
        obs, *_ = env.step(pol(obs))
    dt = (time.perf_counter() - t0) / args.steps
    print(f"single env, PT sliding mode + Levant policy: {1 / dt:8.0f} env steps/s "
          f"({dt * 1e3:.2f} ms/step, the policy's discrete step included)")

    for n in (int(c) for c in args.copies.split(",")):
        venv = gym.make_vec("ptauv/AUVTracking-v0", num_envs=n, sweep=sweep)
        venv.reset(seed=1)
        t0 = time.perf_counter()
        venv.step(np.zeros((n, 5)))
        first = time.perf_counter() - t0
        acts = rng.uniform(-1, 1, (args.steps, n, 5))
        t0 = time.perf_counter()
        for a in acts:
            venv.step(a)
        dt = (time.perf_counter() - t0) / args.steps
        print(f"vector env, {n:5d} copies: {n / dt:10.0f} env steps/s "
              f"({n * 20 / dt / 1e6:6.2f} M plant RK4 steps/s; {dt * 1e3:7.2f} ms per call; "
              f"first call {first:.1f} s)")
    del ptauv


if __name__ == "__main__":
    main()
