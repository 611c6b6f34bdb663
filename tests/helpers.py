"""Test helpers (not part of the package)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import numpy as np

from ptauv.sim.integrate import rk4_step


def integrate(f: Callable[[Any, Any], Any], x0: Any, dt: float, n_steps: int,
              t0: float = 0.0) -> Any:
    """Integrate ẋ = f(t, x) with ptauv's RK4 step for ``n_steps``; returns the states after each
    step stacked on a leading axis (x(t0 + dt), …, x(t0 + n·dt))."""
    g = lambda t, x: (f(t, x), None)

    def step(carry: tuple[Any, Any], _: None) -> tuple[tuple[Any, Any], Any]:
        k, x = carry
        xn, _ = rk4_step(g, t0 + k * dt, x, dt)
        return (k + 1, xn), xn

    return jax.lax.scan(step, (0, x0), None, length=n_steps)[1]


CASE1_TOL = (0.01, 0.01, 0.01, 0.005, 0.005)
"""Settling tolerances of the Case 1 batches below (m, m, m, rad, rad)."""


def case1_batch(n: int) -> tuple[Any, Any]:
    """n Case 1 runs around IC1 (seed 0) as a stacked batch and its metric inputs; run 2
    starts at 69° pitch (it stops at a 60° limit)."""
    from ptauv import Scenario
    from ptauv.blocks import stack
    from ptauv.sim.online import metric_inputs

    scn = Scenario()
    rng = np.random.default_rng(0)
    eta0 = np.asarray(stack([scn] * n).eta0) + rng.uniform(-0.2, 0.2, (n, 5))
    eta0[2, 3] = 1.2
    batch = dataclasses.replace(stack([scn] * n), eta0=eta0)
    return batch, metric_inputs([scn] * n, CASE1_TOL)
