"""Elementwise costs of the transcendentals the closed loop uses, float64 and float32, and
ptauv's float32 polynomial sin/cos (``ptauv.model.trig``) beside XLA's (issue 23).

    taskset -c 1 python benchmarks/bench_elementwise.py [--n 1048576]

Prints ns per element (best of 5, one jitted call on n uniform values in [0.1, 3]).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _best(fn, x, repeat: int = 5) -> float:
    import jax

    jax.block_until_ready(fn(x))
    best = 1e9
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(x))
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1 << 20)
    n = ap.parse_args().n
    import jax
    import jax.numpy as jnp

    import ptauv  # noqa: F401  (x64)
    from ptauv.model import trig

    ops = {"exp": jnp.exp, "log": jnp.log, "sin": jnp.sin, "x^0.7": lambda v: v ** 0.7,
           "multiply-add": lambda v: v * 1.1 + 0.3,
           "sin and cos (XLA)": lambda v: (jnp.sin(v), jnp.cos(v)),
           "sin and cos (ptauv.model.trig)": trig.sincos}
    for dtype in (np.float64, np.float32):
        x = np.random.default_rng(0).uniform(0.1, 3.0, n).astype(dtype)
        with jax.enable_x64(dtype == np.float64):
            xs = jnp.asarray(x)
            for name, f in ops.items():
                print(f"{np.dtype(dtype).name:8s} {name:32s} "
                      f"{_best(jax.jit(f), xs) / n * 1e9:6.2f} ns per element")


if __name__ == "__main__":
    main()
