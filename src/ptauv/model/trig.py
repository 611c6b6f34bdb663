"""sin and cos for the closed loop: XLA's for float64 (the default loop is unchanged, bit for
bit), a vectorisable polynomial for the float32 loop (:mod:`ptauv.sim.precision`).

XLA's CPU backend evaluates float32 ``sin``/``cos`` element by element (about 10 ns each on
x86-64, measured in ``benchmarks/RESULTS.md``), while a range reduction plus polynomial written
in JAX operations is plain multiply-add that XLA vectorises (about 1.3 ns for both). The
reduction is Cody–Waite with π/2 split in three float32 parts (Cephes' DP1, DP2, DP3 for π/4,
doubled; C1 and C2 have 8 and 11 significant bits, so k·C1 and k·C2 are exact for |k| < 2¹³,
|x| < 1.2e4 rad); the polynomials are Cephes' ``sinf`` / ``cosf`` minimax fits on
[−π/4, π/4] (S. L. Moshier, Cephes Math Library, ``sinf.c``; the same constants as
J. Pommier's ``sse_mathfun.h``). Error measured against NumPy's float64 values
(``tests/test_precision.py``): ≤ 3 float32 ulp on |x| ≤ 100 rad, absolute error ≤ 1e-7 on
|x| ≤ 1.2e4 rad. Beyond that the reduction loses accuracy (a float32 angle of 1e7 rad has no
phase left anyway: its spacing is 1 rad); the values are clipped to [−1, 1] for every x.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax import Array

_TWO_OVER_PI = np.float32(2.0 / np.pi)
_C1 = np.float32(1.5703125)  # π/2 = C1 + C2 + C3 (C1 has 8 significant bits)
_C2 = np.float32(4.837512969970703125e-4)
_C3 = np.float32(7.549789954891882e-8)
_S = tuple(np.float32(c) for c in (-1.9515295891e-4, 8.3321608736e-3, -1.6666654611e-1))
_C = tuple(np.float32(c) for c in (2.443315711809948e-5, -1.388731625493765e-3,
                                   4.166664568298827e-2))


def _sincos32(x: Array) -> tuple[Array, Array]:
    k = jnp.round(x * _TWO_OVER_PI)
    r = ((x - k * _C1) - k * _C2) - k * _C3  # x − k·π/2 in [−π/4, π/4]
    z = r * r
    s = r + r * z * (_S[2] + z * (_S[1] + z * _S[0]))
    c = np.float32(1.0) - np.float32(0.5) * z + z * z * (_C[2] + z * (_C[1] + z * _C[0]))
    q = k.astype(jnp.int32) & 3  # the quadrant
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    one = np.float32(1.0)
    return jnp.clip(sin, -one, one), jnp.clip(cos, -one, one)


def sincos(x: Array) -> tuple[Array, Array]:
    """(sin x, cos x), x [rad]: XLA's for float64, the polynomial for float32."""
    x = jnp.asarray(x)
    if x.dtype == jnp.float32:
        return _sincos32(x)
    return jnp.sin(x), jnp.cos(x)


def sin(x: Array) -> Array:
    """sin x (see :func:`sincos`)."""
    x = jnp.asarray(x)
    return _sincos32(x)[0] if x.dtype == jnp.float32 else jnp.sin(x)


def cos(x: Array) -> Array:
    """cos x (see :func:`sincos`)."""
    x = jnp.asarray(x)
    return _sincos32(x)[1] if x.dtype == jnp.float32 else jnp.cos(x)
