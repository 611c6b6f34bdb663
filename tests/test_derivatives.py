"""Forward against reverse mode (ptauv.sim.derivatives): the tuner's and the falsifier's
gradients. Through the simulator: tests/test_falsify.py (forward mode against central
differences on a smooth loop, reverse mode in C1) and tests/test_tune.py."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from ptauv.sim import derivatives


def _loop(theta, x0, remat):
    """A small smooth RK4-like loop with an auxiliary output (a stand-in for the simulator)."""
    def step(x, _):
        f = lambda y: -theta[0] * y + theta[1] * jnp.sin(y) * theta[-1]  # noqa: E731
        y = x + 0.01 * f(x + 0.005 * f(x))
        return y, jnp.sum(y ** 2)

    step = jax.checkpoint(step) if remat else step
    x, traj = jax.lax.scan(step, x0, None, length=200)
    return jnp.sum(x ** 2) + 1e-3 * jnp.sum(traj) + jnp.sum(theta ** 3), (x, traj[-1])


@pytest.mark.parametrize("n", [2, derivatives.FORWARD_MAX, derivatives.FORWARD_MAX + 1])
def test_value_and_grad_equals_reverse_mode_either_side_of_the_switch(n):
    theta = jnp.linspace(0.3, 1.1, n)
    x0 = jnp.asarray([0.5, -1.0, 2.0])
    want = jax.value_and_grad(lambda th: _loop(th, x0, False), has_aux=True)(theta)
    vg = derivatives.value_and_grad(_loop, n)
    got = jax.jit(vg)(theta, x0)
    assert derivatives.forward_mode(n) == (n <= derivatives.FORWARD_MAX)
    (j, (x, last)), g = got
    (j0, (x0_, last0)), g0 = want
    assert float(j) == pytest.approx(float(j0), rel=1e-14)
    np.testing.assert_allclose(np.asarray(x), np.asarray(x0_), rtol=1e-14)
    np.testing.assert_allclose(np.asarray(last), np.asarray(last0), rtol=1e-14)
    np.testing.assert_allclose(np.asarray(g), np.asarray(g0), rtol=1e-12, atol=1e-14)
    assert np.abs(np.asarray(g)).min() > 1e-3  # every input matters


def test_jvps_along_given_directions_and_the_switch():
    """Directions need not be a basis: per-run columns, as the falsifier uses them."""
    P = jnp.asarray([[0.2, 0.7], [0.9, 0.1], [0.4, 0.4]])

    def per_run(P_):
        y = jnp.sin(P_[:, 0]) * P_[:, 1] ** 2
        return y, (y, P_.sum())

    basis = derivatives.per_run_directions(3, 2)
    assert basis.shape == (2, 3, 2) and (basis.sum(axis=(1, 2)) == 3).all()
    assert (basis[:, :, 0] == [[1, 1, 1], [0, 0, 0]]).all()
    (y, (y_aux, s)), dy = derivatives.value_and_jvps(per_run, P, basis)
    jac = np.asarray(jax.vmap(jax.grad(lambda p: jnp.sin(p[0]) * p[1] ** 2))(P))
    np.testing.assert_allclose(np.asarray(dy).T, jac, rtol=1e-15)
    np.testing.assert_array_equal(np.asarray(y), np.asarray(y_aux))
    assert float(s) == pytest.approx(float(P.sum()))
    assert not derivatives.forward_mode(0)  # nothing to differentiate: not forward mode
