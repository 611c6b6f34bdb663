"""Predefined-time building blocks (SPEC section 5).

``sig^a(x) = |x|^a sign(x)`` componentwise, and the predefined-time term
``PT_T(x; p, c) = π/(2pT) [sig^{1−p}(x) + c sig^{1+p}(x)]``. Fractional powers are computed once
as |x|^p and reused (sig^{1−p} = x/|x|^p, sig^{1+p} = x|x|^p), with the double-``where`` form so
values and gradients stay finite at x = 0.

In a batch the powers are computed behind a conditional (:func:`fusion_boundaries`, set by the
simulator while it traces a batch's closed loop in its fast form, ``sim.blocking.fast_form``):
XLA's CPU fusion otherwise copies the ``exp``/``log`` into every kernel that reads the power, and a
Case 1 sweep batch ran 25–30 % slower (``benchmarks/RESULTS.md``). Single runs compute them inline
(their program is unchanged).
"""

from __future__ import annotations

import contextlib
import contextvars
import math
from collections.abc import Iterator
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ..blocks import ParameterError
from ..model import trig


def _check_p(p: float, name: str = "p") -> None:
    if not (0.0 < float(p) < 1.0):
        raise ParameterError(name, p, "0 < p < 1", "the predefined-time exponent")


def _check_T(T: float, name: str = "T") -> None:
    if not (float(T) > 0.0 and math.isfinite(float(T))):
        raise ParameterError(name, T, "T > 0 s (finite)", "a predefined time")


_BOUNDARY: contextvars.ContextVar[Any] = contextvars.ContextVar("ptauv_pt_boundary",
                                                                default=None)


@contextlib.contextmanager
def fusion_boundaries(predicate: Any) -> Iterator[None]:
    """While tracing inside this context, every fractional power is computed behind
    ``lax.cond(predicate, …)``: ``predicate`` must be an always-true boolean that is the same
    for every run of a batch (the simulator passes ``t == t`` of the stage's time, false only
    for a NaN time, when the power is NaN), so that under ``vmap`` the conditional stays a
    conditional — a boundary XLA's fusion does not cross — instead of becoming a select.
    ``None``: inline (the default)."""
    token = _BOUNDARY.set(predicate)
    try:
        yield
    finally:
        _BOUNDARY.reset(token)


def _nan_like(tree: Any) -> Any:
    return jax.tree_util.tree_map(
        lambda a: a * jnp.nan if jnp.issubdtype(a.dtype, jnp.inexact) else a, tree)


def materialized(x: Any) -> Any:
    """``x`` (arrays or a pytree of them), inside :func:`fusion_boundaries` passed through an
    identity conditional: computed once into memory and read from there by every kernel that
    uses it, instead of recomputed inside each of them (XLA's CPU fusion copies cheap
    elementwise producers into every consumer, and in a batch each copy is a vector op per run;
    measured on the actuator chain in ``benchmarks/RESULTS.md``). Outside the context: ``x``.
    The value is the same bit for bit (an identity; NaN for a NaN time, as the powers)."""
    pred = _BOUNDARY.get()
    if pred is None:
        return x
    return jax.lax.cond(pred, lambda v: v, _nan_like, x)


def _pow_inline(safe: Array, p: Array | float) -> Array:
    return jnp.exp(p * trig.log(safe))


def _pow_nan(safe: Array, p: Array | float) -> Array:
    return jnp.full_like(safe * p, jnp.nan)


def _pow(safe: Array, p: Array | float) -> Array:
    """safe**p for safe > 0 as exp(p·log(safe)): about twice as fast as XLA's generic pow when
    the exponent is a traced value (measured on x86-64, see benchmarks/RESULTS.md); behind a
    conditional inside :func:`fusion_boundaries`. The log is :func:`ptauv.model.trig.log`:
    in a float64 batch's fast form fdlibm's, vectorised (XLA's is a scalar libm call)."""
    pred = _BOUNDARY.get()
    if pred is None:
        return _pow_inline(safe, p)
    return jax.lax.cond(pred, _pow_inline, _pow_nan, safe, jnp.asarray(p, safe.dtype))


def abs_pow(x: Array, p: Array | float) -> Array:
    """|x|^p with a finite value and zero gradient at x = 0 (for p > 0)."""
    ax = jnp.abs(x)
    nz = ax > 0
    safe = jnp.where(nz, ax, 1.0)
    return jnp.where(nz, _pow(safe, p), 0.0)


def sig(x: Array, a: Array | float) -> Array:
    """sig^a(x) = |x|^a sign(x) (finite at 0 for a > 0)."""
    return jnp.sign(x) * abs_pow(x, a)


def switch(x: Array, band: Array | float) -> Array:
    """The sign of a switching term, discretised implicitly: proj_[−1, 1](x / band), or
    sign(x) where ``band`` is 0 (continuous time).

    For ẋ = … − L·s, s ∈ Sgn(x), integrated with step h, the implicit (set-valued) Euler step
    selects s = proj_[−1, 1](x̃ / (h L)), x̃ the state the rest of the step would reach
    (Acary & Brogliato, "Implicit Euler numerical scheme and chattering-free implementation of
    sliding mode systems", Systems & Control Letters 59, 2010): inside the band |x| ≤ h L the
    selection is the equivalent control that brings x to 0 in one step, instead of ±1 chosen by
    the sign of a rounding residue. Evaluated at each RK4 stage with ``band`` = h L, the term is
    continuous (Lipschitz, constant 1/band), so a result no longer depends on the last bit of
    its inputs; outside the band it is sign(x) exactly, and as h → 0 it tends to sign(x)
    (``docs/decisions.md``, "Switching terms")."""
    band = jnp.asarray(band, dtype=jnp.result_type(x))
    positive = band > 0
    safe = jnp.where(positive, band, 1.0)
    return jnp.where(positive, jnp.clip(x / safe, -1.0, 1.0), jnp.sign(x))


def sig_pair(x: Array, p: Array | float) -> tuple[Array, Array, Array]:
    """(sig^{1−p}(x), sig^{1+p}(x), |x|^p) from a single power evaluation."""
    ax = jnp.abs(x)
    nz = ax > 0
    safe = jnp.where(nz, ax, 1.0)
    pw_safe = _pow(safe, p)
    pw = jnp.where(nz, pw_safe, 0.0)
    return jnp.where(nz, x / pw_safe, 0.0), x * pw, pw


def pt_term(x: Array, T: Array | float, p: Array | float, c: Array | float = 1.0) -> Array:
    """PT_T(x; p, c) = π/(2pT) [sig^{1−p}(x) + c sig^{1+p}(x)]."""
    lo, hi, _ = sig_pair(x, p)
    return jnp.pi / (2.0 * p * T) * (lo + c * hi)


def phi(x: Array, p: Array | float, eps: Array | float = 1e-3) -> Array:
    """C¹-regularised sig^{1−p} (SPEC section 5).

    φ(x) = sig^{1−p}(x) for |x| ≥ ε, else (1+p) ε^{−p} x − p ε^{−p−1} x|x|.
    """
    ax = jnp.abs(x)
    outer = ax >= eps
    safe = jnp.where(outer, ax, 1.0)
    big = jnp.sign(x) * _pow(safe, 1.0 - p)
    em = eps ** (-p)
    small = (1.0 + p) * em * x - p * em / eps * x * ax
    return jnp.where(outer, big, small)


def dphi(x: Array, p: Array | float, eps: Array | float = 1e-3) -> Array:
    """φ'(x): (1−p)|x|^{−p} for |x| ≥ ε, else (1+p) ε^{−p} − 2p ε^{−p−1} |x|. Bounded."""
    ax = jnp.abs(x)
    outer = ax >= eps
    safe = jnp.where(outer, ax, 1.0)
    big = (1.0 - p) * _pow(safe, -p)
    em = eps ** (-p)
    small = (1.0 + p) * em - 2.0 * p * em / eps * ax
    return jnp.where(outer, big, small)


def phi_pair(x: Array, p: Array | float, eps: Array | float = 1e-3) -> tuple[Array, Array]:
    """(φ(x), φ'(x)) sharing one power evaluation."""
    f, d, _, _ = phi_sig_set(x, p, eps)
    return f, d


def phi_sig_set(x: Array, p: Array | float, eps: Array | float = 1e-3
                ) -> tuple[Array, Array, Array, Array]:
    """(φ(x), φ'(x), sig^{1+p}(x), |x|^p) from a single power evaluation (the sliding surface
    needs all four)."""
    ax = jnp.abs(x)
    nz = ax > 0
    safe = jnp.where(nz, ax, 1.0)
    pw_safe = _pow(safe, p)  # |x|^p
    pw = jnp.where(nz, pw_safe, 0.0)
    outer = ax >= eps
    inv = 1.0 / pw_safe  # |x|^{-p} where x ≠ 0
    em = eps ** (-p)
    f_big = x * inv
    d_big = (1.0 - p) * inv
    f_small = (1.0 + p) * em * x - p * em / eps * x * ax
    d_small = (1.0 + p) * em - 2.0 * p * em / eps * ax
    return (jnp.where(outer, f_big, f_small), jnp.where(outer, d_big, d_small), x * pw, pw)


# ---------------------------------------------------------------------------------------------
# Lemma 1 and Lemma 2 (scalar Lyapunov bounds)
# ---------------------------------------------------------------------------------------------
def lemma1_rate(V: float | np.ndarray, T: float, p: float) -> np.ndarray:
    """V̇ = −π/(pT) (V^{1−p/2} + V^{1+p/2}) (Lemma 1, eq 10)."""
    V = np.maximum(np.asarray(V, dtype=float), 0.0)
    return -np.pi / (p * T) * (V ** (1 - p / 2) + V ** (1 + p / 2))


def lemma1_settling_time(V0: float | np.ndarray, T: float, p: float) -> np.ndarray:
    """Exact settling time of Lemma 1's system: t_s = (2T/π) atan(V0^{p/2}) < T [s].

    With W = V^{p/2} the system becomes Ẇ = −π/(2T) (1 + W²), so atan W falls at rate π/(2T).
    """
    _check_T(T)
    _check_p(p)
    V0 = np.asarray(V0, dtype=float)
    if np.any(V0 < 0):
        raise ParameterError("V0", V0, "V0 ≥ 0", "a Lyapunov function value")
    return 2.0 * T / np.pi * np.arctan(V0 ** (p / 2))


def lemma2_time_bound(T: float) -> float:
    """Upper bound on the settling time of Lemma 2's practical system: T_p = √2 T [s]."""
    _check_T(T)
    return math.sqrt(2.0) * T


def lemma2_residual(eps: float, T: float, p: float) -> float:
    """Residual set of Lemma 2 (eq 12): V ≤ min{(2εpT/π)^{2/(2−p)}, (2εpT/π)^{2/(2+p)}}."""
    _check_T(T)
    _check_p(p)
    if not float(eps) > 0:
        raise ParameterError("eps", eps, "eps > 0", "Lemma 2's perturbation bound")
    a = 2.0 * eps * p * T / math.pi
    return min(a ** (2.0 / (2.0 - p)), a ** (2.0 / (2.0 + p)))


def lemma2_equilibrium(eps: float, T: float, p: float) -> float:
    """The V* > 0 where π/(pT)(V^{1−p/2} + V^{1+p/2}) = ε: V(t) → V* in Lemma 2's system."""
    lo, hi = 0.0, 1.0
    f = lambda v: math.pi / (p * T) * (v ** (1 - p / 2) + v ** (1 + p / 2)) - eps
    while f(hi) < 0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)
