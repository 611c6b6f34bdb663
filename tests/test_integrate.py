"""ptauv.integrate.rk4_step: the four stages as one loop over a single copy of f (issue 23) are
the classical tableau: fourth order, stage 1's aux, its derivatives, integer times."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ptauv  # noqa: F401  (x64)
from ptauv.integrate import axpy, rk4_step


def _unrolled(f, t, x, dt):
    k1, aux = f(t, x)
    k2, _ = f(t + 0.5 * dt, axpy(0.5 * dt, k1, x))
    k3, _ = f(t + 0.5 * dt, axpy(0.5 * dt, k2, x))
    k4, _ = f(t + dt, axpy(dt, k3, x))
    return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4), aux


@pytest.mark.parametrize("with_aux", [True, False])
def test_the_stage_loop_is_the_classical_tableau(with_aux):
    """A time-varying nonlinear system: the loop equals the written-out stages to rounding, and
    halving dt divides one step's (local) error by 2⁵."""
    f = lambda t, x: (jnp.stack([x[1], -jnp.sin(x[0]) + 0.3 * jnp.cos(2.0 * t)]), x[0] * t)
    x0 = jnp.asarray([0.7, -0.2])
    for dt in (0.1, 0.013):
        a = jax.jit(lambda x, h=dt: rk4_step(f, 0.4, x, h, with_aux=with_aux))(x0)
        b = jax.jit(lambda x, h=dt: _unrolled(f, 0.4, x, h))(x0)
        np.testing.assert_allclose(np.asarray(a[0]), np.asarray(b[0]), rtol=0, atol=1e-15)
        c = jax.jit(lambda x, h=dt: rk4_step(f, 0.4, x, h, with_aux=with_aux, loop=False))(x0)
        np.testing.assert_array_equal(np.asarray(c[0]), np.asarray(b[0]))  # written out
        if with_aux:
            assert float(a[1]) == float(b[1]) == float(c[1])  # stage 1's aux, exactly
        else:
            assert a[1] is None
    g = lambda t, x: (x * jnp.cos(t), None)  # exact: x(t) = x0 exp(sin t)
    err = [abs(float(rk4_step(g, 0.2, 1.0, h, with_aux=with_aux)[0])
               - np.exp(np.sin(0.2 + h) - np.sin(0.2))) for h in (0.2, 0.1)]
    assert 28.0 < err[0] / err[1] < 36.0


def test_aux_gradient_is_stage_ones_and_integer_times_work():
    """With aux, only stage 1 produces it: its derivative stays finite where a later stage's
    input hits a point of infinite slope (√|x| at x = 0)."""
    f = lambda t, x: (-jnp.ones_like(x), jnp.sqrt(jnp.abs(x)))
    d = jax.grad(lambda x0: rk4_step(f, 0.0, x0, 0.1)[1])(0.05)
    assert np.isfinite(d) and abs(float(d) - 0.5 / np.sqrt(0.05)) < 1e-12
    xn, aux = rk4_step(lambda t, x: (x, t), 0, jnp.ones(2), 0.1)  # an integer t
    assert aux == 0 and np.allclose(np.asarray(xn), np.exp(0.1), atol=1e-6)
    xn2, _ = rk4_step(lambda t, x: (x, t), 0, jnp.ones(2), 0.1, with_aux=False)
    np.testing.assert_allclose(np.asarray(xn2), np.asarray(xn), rtol=0, atol=1e-15)
