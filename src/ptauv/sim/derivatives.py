"""Derivatives of the closed loop for the tuner and the falsifier: forward mode for a few
inputs, reverse mode for many (issue 23).

Forward mode computes one Jacobian–vector product per input direction, batched by ``vmap``;
the loop runs forward once, carrying the tangents, and nothing is stored. Reverse mode runs
the loop forward, storing one carry per step (``jax.checkpoint`` recomputes each step's
stages), then backward through a reversed scan. The cost of forward mode grows with the number
of inputs, that of reverse mode does not; XLA compiles the forward-mode program in about half
the time. ``benchmarks/bench_gradient.py`` (the tuner's problems, one core, 2026-12-21):
forward mode took 0.43× reverse mode's time a gradient with 2 inputs, 0.85–1.02× with 4,
1.72× with 6, hence :data:`FORWARD_MAX` (``docs/decisions.md``).

Both modes compute the same pathwise derivative: on a smooth loop they agree to ~1e-15 of the
gradient's size; in a loop that chatters (the sliding mode with the paper's oracle) they differ
by rounding amplified through the switching (3e-3 of the gradient's size there), as two
compilations of one loop do (``tests/test_derivatives.py``, ``tests/test_falsify.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

FORWARD_MAX = 4
"""Forward mode for at most this many input directions (reverse mode above: its cost does not
grow with them; measured crossover between 4 and 6)."""


def forward_mode(n_directions: int) -> bool:
    """Whether :func:`value_and_jvps` (forward mode) is used for ``n_directions`` inputs."""
    return 0 < int(n_directions) <= FORWARD_MAX


def value_and_jvps(fun: Callable[[Any], tuple[Any, Any]], x: Any, directions: Any
                   ) -> tuple[tuple[Any, Any], Any]:
    """``fun(x) -> (y, aux)``; returns ``((y, aux), dy)`` with ``dy[k]`` the derivative of
    ``y`` along ``directions[k]`` (an array shaped like ``x`` on a leading axis): y and aux once,
    the tangents of all directions in one batched forward pass."""
    y, dy, aux = jax.vmap(lambda d: jax.jvp(fun, (x,), (d,), has_aux=True),
                          out_axes=(None, 0, None))(jnp.asarray(directions))
    return (y, aux), dy


def per_run_directions(runs: int, d: int) -> np.ndarray:
    """The ``d`` directions (d, runs, d) that move every run's k-th coordinate at once: with
    independent runs, :func:`value_and_jvps` along them gives column k of each run's gradient
    (the falsifier's points, one row per run)."""
    out = np.zeros((d, runs, d))
    out[np.arange(d), :, np.arange(d)] = 1.0
    return out


def value_and_grad(fun: Callable[..., tuple[Any, Any]], n: int
                   ) -> Callable[..., tuple[tuple[Any, Any], Any]]:
    """The value and gradient in θ of a scalar ``fun(theta, *args, remat) -> (value, aux)``
    of ``n`` inputs, as :func:`jax.value_and_grad` with ``has_aux=True`` returns them (a
    function of ``(theta, *args)``, not jitted): forward mode for at most
    :data:`FORWARD_MAX` inputs (``remat=False``), reverse mode above (``remat=True``: one
    checkpoint per RK4 step)."""
    if not forward_mode(n):
        return jax.value_and_grad(lambda th, *args: fun(th, *args, True), has_aux=True)

    def forward(theta: Any, *args: Any) -> tuple[tuple[Any, Any], Any]:
        return value_and_jvps(lambda th: fun(th, *args, False), theta,
                              jnp.eye(n, dtype=jnp.result_type(theta)))

    return forward
