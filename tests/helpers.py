"""Test helpers (not part of the package)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax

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
