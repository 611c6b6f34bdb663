"""Elementwise costs of the transcendentals the closed loop uses, float64 and float32, and
ptauv's polynomial sin/cos and float64 log (``ptauv.model.trig``, as a batch in its fast form
traces them) beside XLA's (issue 23).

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


def _poly(f):
    """f traced with ptauv's float64 polynomials on (what a batch in its fast form uses)."""
    def g(v):
        from ptauv.model import trig

        with trig.float64_polynomials():
            return f(v)
    return g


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
           "sin and cos (ptauv.model.trig)": _poly(trig.sincos),
           "log (ptauv.model.trig)": _poly(trig.log),
           "exp(0.4 log x) (XLA)": lambda v: jnp.exp(0.4 * jnp.log(v)),
           "exp(0.4 log x) (trig's log)": _poly(lambda v: jnp.exp(0.4 * trig.log(v)))}
    for dtype in (np.float64, np.float32):
        x = np.random.default_rng(0).uniform(0.1, 3.0, n).astype(dtype)
        with jax.enable_x64(dtype == np.float64):
            xs = jnp.asarray(x)
            for name, f in ops.items():
                print(f"{np.dtype(dtype).name:8s} {name:32s} "
                      f"{_best(jax.jit(f), xs) / n * 1e9:6.2f} ns per element")


if __name__ == "__main__":
    main()
