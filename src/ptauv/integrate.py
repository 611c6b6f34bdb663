"""Classical fixed-step RK4 on pytrees (the one integrator ptauv uses)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
from jax import Array

Deriv = Callable[[Array, Any], tuple[Any, Any]]


def axpy(a: Array | float, x: Any, y: Any) -> Any:
    """y + a·x on matching pytrees."""
    return jax.tree_util.tree_map(lambda xi, yi: yi + a * xi, x, y)


def rk4_step(f: Deriv, t: Array, x: Any, dt: float,
             f_rest: Callable[[Any], Deriv] | None = None) -> tuple[Any, Any]:
    """One classical RK4 step of ``ẋ = f(t, x)``; ``f`` returns ``(ẋ, aux)``.

    Returns ``(x(t + dt), aux at stage 1)``. With ``f_rest``, stages 2–4 use ``f_rest(aux1)``
    instead of ``f`` (e.g. a sampled controller holding the command chosen at stage 1).
    """
    k1, aux = f(t, x)
    g = f if f_rest is None else f_rest(aux)
    k2, _ = g(t + 0.5 * dt, axpy(0.5 * dt, k1, x))
    k3, _ = g(t + 0.5 * dt, axpy(0.5 * dt, k2, x))
    k4, _ = g(t + dt, axpy(dt, k3, x))
    xn = jax.tree_util.tree_map(
        lambda xi, a, b, c, e: xi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + e), x, k1, k2, k3, k4)
    return xn, aux
