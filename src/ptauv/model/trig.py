"""sin and cos for the closed loop: range reduction plus polynomial written in JAX operations,
which XLA vectorises: always in float32 (:mod:`ptauv.sim.precision`), in float64 for batches in
their fast form (:func:`float64_polynomials`, :func:`ptauv.sim.blocking.fast_form`); single
float64 runs and small batches keep XLA's ``sin``/``cos``.

XLA's CPU backend evaluates ``sin``/``cos`` element by element in both precisions (float64 sin
and cos together about 38 ns per element on the 2-core x86-64 VM, float32 about 21 ns; measured
in ``benchmarks/RESULTS.md``), while a Cody–Waite reduction plus a minimax polynomial is plain
multiply-add that XLA vectorises (float64 about 4 ns for both, float32 about 1.3 ns). The Case 1
loop evaluates 15 sines and cosines per run per RK4 stage (attitude, reference, disturbance).

**float64**: x = n·π/2 + r with n = round(2x/π) and π/2 split in three parts of 33 bits
(fdlibm's ``pio2_1``, ``pio2_2``, ``pio2_3`` from ``e_rem_pio2.c``: n·pio2_1 and n·pio2_2 are
exact for |n| < 2²⁰); sin r and cos r by fdlibm's ``__kernel_sin`` / ``__kernel_cos``
polynomials on [−π/4, π/4] (coefficients S1…S6 and C1…C6 of ``k_sin.c`` / ``k_cos.c``, Sun
Microsystems 1993, as in FreeBSD's msun; Remez error ≤ 2⁻⁵⁸), the quadrant chosen by selects
computed in floating point (n − 4⌊n/4⌋: no integer conversion, which AVX2 has no vector
instruction for). Error measured against NumPy (``tests/test_precision.py``): ≤ 2 ulp for
|x| ≤ 1e9 rad, absolute error ≤ 1.2e-16 for |x| ≤ 1e12 rad and ≤ 1e-14 at 1e15 rad (there an
angle's own spacing is 0.125 rad). ``sin(−0.0)`` is +0.0; non-finite x gives NaN.

**float32**: Cody–Waite with π/2 split in three float32 parts (Cephes' DP1, DP2, DP3 for π/4,
doubled; C1 and C2 have 8 and 11 significant bits, so k·C1 and k·C2 are exact for |k| < 2¹³,
|x| < 1.2e4 rad); the polynomials are Cephes' ``sinf`` / ``cosf`` minimax fits on
[−π/4, π/4] (S. L. Moshier, Cephes Math Library, ``sinf.c``; the same constants as
J. Pommier's ``sse_mathfun.h``). Error measured against NumPy's float64 values
(``tests/test_precision.py``): ≤ 3 float32 ulp on |x| ≤ 100 rad, absolute error ≤ 1e-7 on
|x| ≤ 1.2e4 rad. Beyond that the reduction loses accuracy (a float32 angle of 1e7 rad has no
phase left anyway: its spacing is 1 rad); the values are clipped to [−1, 1] for every x.

**float64 log** (:func:`log`, behind every fractional power |x|^p = exp(p·log|x|) of
:mod:`ptauv.control.pt`): XLA's CPU backend vectorises float64 ``exp`` but calls libm's scalar
``log`` element by element. :func:`log` inside :func:`float64_polynomials` is fdlibm's
``e_log.c`` (Sun Microsystems 1993) in JAX operations, in the branch-free form of musl's
``log.c``: x = 2^k (1 + f) with √2/2 ≤ 1 + f < √2 by integer addition and masking of the
float64 bits, k converted to floating point through the 2⁵² bit pattern (no int → float
conversion), s = f/(2 + f), log(1 + f) = f − (hfsq − s (hfsq + R(s²))) with fdlibm's Remez
polynomial R (coefficients Lg1…Lg7, error ≤ 2⁻⁵⁸·⁴⁵) and ln 2 split in ln2_hi + ln2_lo. Error
measured against NumPy (glibc) in ``tests/test_precision.py``: ≤ 1 ulp on 10⁻³⁰⁰ … 10³⁰⁰; log(1)
= 0, log(+∞) = +∞, log(0) = −∞, log(x < 0) and log(NaN) = NaN; subnormal x gives −∞, as XLA's
``log`` does (the CPU backend runs with denormals treated as zero). Its derivative is 1/x (a
custom JVP: the bit operations have none). In 2026-12-18's measurements (``benchmarks/RESULTS.md``,
sixth part) it made a batch slower: the log's code was then copied into every kernel that read
a power; since the powers are computed behind conditionals (``pt.fusion_boundaries``) and the
run axis is last (:mod:`ptauv.sim.run_axis`) it is faster (``benchmarks/RESULTS.md``, Issue
23, twelfth part).
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array, lax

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


# fdlibm (e_rem_pio2.c, k_sin.c, k_cos.c): 2/π, π/2 in three 33-bit parts, the kernels' fits
_INVPIO2 = 6.36619772367581382433e-01
_PIO2 = (1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624871116645580e-21)
_S64 = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
        2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C64 = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
        -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _sincos64(x: Array) -> tuple[Array, Array]:
    n = jnp.round(x * _INVPIO2)
    r = ((x - n * _PIO2[0]) - n * _PIO2[1]) - n * _PIO2[2]  # x − n·π/2 in [−π/4, π/4]
    z = r * r
    w = z * z
    S, C = _S64, _C64
    s = r + z * r * (S[0] + z * (S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5])))
    rc = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]))
    hz = 0.5 * z
    v = 1.0 - hz
    c = v + (((1.0 - v) - hz) + z * rc)  # fdlibm's compensated 1 − z/2 + z·rc
    q = n - 4.0 * jnp.floor(0.25 * n)  # the quadrant 0…3, exact in floating point
    odd = (q == 1.0) | (q == 3.0)
    sin = jnp.where(q >= 2.0, -1.0, 1.0) * jnp.where(odd, c, s)
    cos = jnp.where((q == 1.0) | (q == 2.0), -1.0, 1.0) * jnp.where(odd, s, c)
    return sin, cos


# fdlibm (e_log.c, Sun Microsystems 1993; as in musl's log.c): ln 2 = ln2_hi + ln2_lo (n·ln2_hi
# exact for |n| < 2000) and the Remez fit R(z) ≈ Lg1·z + … + Lg7·z⁷ of (log(1+s) − log(1−s) − 2s)/s
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_LG = (6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01,
       2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01,
       1.479819860511658591e-01)
_SQRT_HALF_HI = 0x3FE6A09E  # high word of √2/2: x's mantissa is reduced into [√2/2, √2)
_TWO52 = 4503599627370496.0


def _log64_values(x: Array) -> Array:
    u = lax.bitcast_convert_type(x, jnp.uint64) + np.uint64((0x3FF00000 - _SQRT_HALF_HI) << 32)
    # k = the biased exponent of u − 1023, as a float64 from the bit pattern 2⁵² + (u >> 52)
    kbits = (u >> np.uint64(52)) | np.uint64(0x4330000000000000)
    k = lax.bitcast_convert_type(kbits, jnp.float64) - (_TWO52 + 1023.0)
    m = lax.bitcast_convert_type((u & np.uint64(0x000FFFFFFFFFFFFF))
                                 + np.uint64(_SQRT_HALF_HI << 32), jnp.float64)
    f = m - 1.0  # x = 2^k (1 + f), √2/2 ≤ 1 + f < √2
    hfsq = 0.5 * f * f
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    t1 = w * (_LG[1] + w * (_LG[3] + w * _LG[5]))
    t2 = z * (_LG[0] + w * (_LG[2] + w * (_LG[4] + w * _LG[6])))
    r = s * (hfsq + (t2 + t1)) + k * _LN2_LO - hfsq + f + k * _LN2_HI
    return jnp.where(x > 0.0, jnp.where(x < jnp.inf, r, x),
                     jnp.where(x == 0.0, -jnp.inf, jnp.nan))


@jax.custom_jvp
def _log64(x: Array) -> Array:
    return _log64_values(x)


@_log64.defjvp
def _log64_jvp(primals: tuple[Array], tangents: tuple[Array]) -> tuple[Array, Array]:
    (x,), (dx,) = primals, tangents
    return _log64(x), dx / x


_POLY64 = contextvars.ContextVar("ptauv_float64_polynomials", default=False)


@contextlib.contextmanager
def float64_polynomials(on: bool = True) -> Iterator[None]:
    """While tracing inside this context, float64 :func:`sincos` / :func:`sin` / :func:`cos`
    and :func:`log` are this module's polynomials instead of XLA's ``sin``/``cos``/``log``
    (float32 always uses the sin/cos polynomials and XLA's own vectorised ``log``). The
    simulator turns it on for batches (:func:`ptauv.sim.engine.simulate_pure` with ``axes``, in
    their fast form: :func:`ptauv.sim.blocking.fast_form`), where the polynomials vectorise
    across runs (a Case 1 sweep batch: 9–12 % faster with the sin/cos, another 12–14 % with the
    log), and leaves single runs on XLA's (there the scalar polynomial gains nothing and costs
    ~25 % more compile time; measured in ``benchmarks/RESULTS.md``). The choice is made at trace
    time: it is part of the compiled program."""
    token = _POLY64.set(bool(on))
    try:
        yield
    finally:
        _POLY64.reset(token)


def sincos(x: Array) -> tuple[Array, Array]:
    """(sin x, cos x), x [rad]: the polynomials for float32, and for float64 inside
    :func:`float64_polynomials`; XLA's otherwise."""
    x = jnp.asarray(x)
    if x.dtype == jnp.float32:
        return _sincos32(x)
    if _POLY64.get():
        return _sincos64(x)
    return jnp.sin(x), jnp.cos(x)


def sin(x: Array) -> Array:
    """sin x (see :func:`sincos`)."""
    return sincos(x)[0]


def cos(x: Array) -> Array:
    """cos x (see :func:`sincos`)."""
    return sincos(x)[1]


def log(x: Array) -> Array:
    """Natural logarithm: fdlibm's algorithm in JAX operations for float64 inside
    :func:`float64_polynomials` (≤ 1 ulp; see the module's text); XLA's ``log`` otherwise
    (float32's is already a vectorised polynomial)."""
    x = jnp.asarray(x)
    if x.dtype == jnp.float64 and _POLY64.get():
        return _log64(x)
    return jnp.log(x)
