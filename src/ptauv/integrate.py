"""Classical fixed-step RK4 on pytrees (the one integrator ptauv uses) and the trapezoidal rule
(the one quadrature of every metric integral)."""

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
             f_rest: Callable[[Any], Deriv] | None = None, *,
             with_aux: bool = True, loop: bool = True) -> tuple[Any, Any]:
    """One classical RK4 step of ``ẋ = f(t, x)``; ``f`` returns ``(ẋ, aux)``.

    Returns ``(x(t + dt), aux at stage 1)``. The stages are a loop (``lax.fori_loop``) over a
    single copy of ``f``: the program holds ``f`` once instead of four times, which XLA
    compiles in about 60 % of the time and runs as fast or faster (``benchmarks/RESULTS.md``,
    issue 23); the arithmetic is the classical tableau's, stage for stage,
    x + (dt/6)·(k1 + 2k2 + 2k3 + k4). ``with_aux=False`` (the simulator's): all four stages in
    the loop and ``aux`` returned as ``None``; otherwise stage 1 is evaluated before the loop
    (``f`` twice in the program) so that ``aux`` and its derivatives are stage 1's alone. With
    ``f_rest``, stages 2–4 use ``f_rest(aux1)`` instead of ``f`` (e.g. a sampled controller
    holding the command chosen at stage 1): then the stages are written out, as with
    ``loop=False`` (the simulator's batches: under ``vmap`` with the CLI's XLA flags the loop
    ran 23 % slower than the written-out stages, measured in ``benchmarks/RESULTS.md``).
    """
    if f_rest is not None or not loop:
        k1, aux = f(t, x)
        g = f if f_rest is None else f_rest(aux)
        k2, _ = g(t + 0.5 * dt, axpy(0.5 * dt, k1, x))
        k3, _ = g(t + 0.5 * dt, axpy(0.5 * dt, k2, x))
        k4, _ = g(t + dt, axpy(dt, k3, x))
        xn = jax.tree_util.tree_map(
            lambda xi, a, b, c, e: xi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + e),
            x, k1, k2, k3, k4)
        return xn, (aux if with_aux else None)
    import jax.numpy as jnp

    def offset(i: Any) -> Array:  # the stage's time offset: 0, dt/2, dt/2, dt
        return jnp.where(i == 0, 0.0, jnp.where(i == 3, dt, 0.5 * dt))

    def body(i: Array, c: tuple) -> tuple:
        acc, k = c
        first, last = i == 0, i == 3
        h = offset(i)
        xs = jax.tree_util.tree_map(lambda xi, ki: jnp.where(first, xi, xi + h * ki), x, k)
        ki = f(t + h, xs)[0]
        w = jnp.where(first | last, 1.0, 2.0)  # the weights 1, 2, 2, 1
        acc = jax.tree_util.tree_map(lambda a, b: jnp.where(first, b, a + w * b), acc, ki)
        return acc, ki

    if with_aux:
        k1, aux = f(t, x)
        acc, _ = jax.lax.fori_loop(1, 4, body, (k1, k1))
    else:
        aux = None
        shape = jax.eval_shape(lambda: f(t + offset(0), x)[0])  # as the loop calls f
        z = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shape)
        acc, _ = jax.lax.fori_loop(0, 4, body, (z, z))
    return jax.tree_util.tree_map(lambda xi, a: xi + (dt / 6.0) * a, x, acc), aux


def trapezoid_increment(t0: Any, t1: Any, y0: Any, y1: Any) -> Any:
    """The trapezoidal rule between two samples, ½ (y0 + y1)(t1 − t0): the one rule every metric
    integral uses (the logged metrics, the online accumulators, the tuner's cost). Works on
    NumPy and JAX arrays alike."""
    return 0.5 * (y1 + y0) * (t1 - t0)


def trapezoid(t: Any, y: Any, axis: int = 0) -> Any:
    """∫ y dt over the grid ``t`` along ``axis`` of ``y`` by :func:`trapezoid_increment`
    (0 for fewer than two samples; NaN anywhere gives NaN). NumPy or JAX arrays."""
    n = y.shape[axis]
    if n < 2:
        return (y * 0).sum(axis=axis)
    axis = axis % y.ndim
    lo = tuple(slice(None) if a != axis else slice(None, -1) for a in range(y.ndim))
    hi = tuple(slice(None) if a != axis else slice(1, None) for a in range(y.ndim))
    shape = tuple(n - 1 if a == axis else 1 for a in range(y.ndim))
    dt = (t[1:] - t[:-1]).reshape(shape)
    return trapezoid_increment(0.0, dt, y[lo], y[hi]).sum(axis=axis)
