"""Predefined-time helpers: sig/PT, the C¹ φ, Lemma 1 and Lemma 2 against ODE integration."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ptauv import ParameterError
from ptauv.control import pt


def test_sig_and_pair():
    x = jnp.array([-2.0, -0.3, 0.0, 0.4, 3.0])
    p = 0.3
    lo, hi, pw = pt.sig_pair(x, p)
    np.testing.assert_allclose(lo, np.sign(x) * np.abs(x) ** (1 - p), rtol=1e-14)
    np.testing.assert_allclose(hi, np.sign(x) * np.abs(x) ** (1 + p), rtol=1e-14)
    np.testing.assert_allclose(pw, np.abs(x) ** p, rtol=1e-14)
    np.testing.assert_allclose(pt.sig(x, 1 - p), lo, rtol=1e-14)


def test_pt_term_value():
    x, T, p, c = 0.7, 3.0, 0.4, 2.0
    expect = math.pi / (2 * p * T) * (x ** (1 - p) + c * x ** (1 + p))
    assert float(pt.pt_term(jnp.asarray(x), T, p, c)) == pytest.approx(expect, rel=1e-14)


@pytest.mark.parametrize("p", [1 / 5, 7 / 13, 0.9])
def test_phi_is_C1_and_matches_sig_outside(p):
    eps = 1e-3
    x = jnp.array([-0.5, -2 * eps, 2 * eps, 0.8])
    np.testing.assert_allclose(pt.phi(x, p, eps), np.sign(x) * np.abs(x) ** (1 - p), rtol=1e-13)
    for xe in (eps, -eps):
        left = float(pt.phi(jnp.asarray(xe * (1 - 1e-12)), p, eps))
        right = float(pt.phi(jnp.asarray(xe * (1 + 1e-12)), p, eps))
        assert left == pytest.approx(right, rel=1e-9)
        dl = float(pt.dphi(jnp.asarray(xe * (1 - 1e-12)), p, eps))
        dr = float(pt.dphi(jnp.asarray(xe * (1 + 1e-12)), p, eps))
        assert dl == pytest.approx(dr, rel=1e-8)
    # φ' is the derivative of φ everywhere, including the inner region and 0
    xs = jnp.array([-0.3, -eps / 2, 0.0, eps / 3, 0.2])
    grad = jax.vmap(jax.grad(lambda v: pt.phi(v, p, eps)))(xs)
    np.testing.assert_allclose(grad, pt.dphi(xs, p, eps), rtol=1e-12)
    f, d = pt.phi_pair(xs, p, eps)
    np.testing.assert_allclose(f, pt.phi(xs, p, eps), rtol=1e-14)
    np.testing.assert_allclose(d, pt.dphi(xs, p, eps), rtol=1e-14)


def test_phi_finite_value_and_gradient_at_zero():
    p, eps = 7 / 13, 1e-3
    assert float(pt.phi(jnp.asarray(0.0), p, eps)) == 0.0
    g = float(jax.grad(lambda v: pt.phi(v, p, eps))(0.0))
    assert math.isfinite(g) and g == pytest.approx((1 + p) * eps ** (-p))
    assert np.isfinite(float(jax.grad(lambda v: pt.pt_term(v, 1.0, p, 1.0))(0.0)))
    bound = float(jnp.max(pt.dphi(jnp.linspace(-1, 1, 20001), p, eps)))
    assert bound <= (1 + p) * eps ** (-p) + 1e-9  # φ' bounded


@pytest.mark.parametrize("V0,T,p", [(0.01, 5.0, 0.2), (4.0, 10.0, 7 / 13), (1e4, 2.0, 0.5),
                                    (1e8, 15.0, 0.9)])
def test_lemma1_settling_time_matches_ode(V0, T, p):
    ts = float(pt.lemma1_settling_time(V0, T, p))
    assert ts < T

    def rhs(t, v):
        return pt.lemma1_rate(v, T, p)

    hit = lambda t, v: v[0] - 1e-12
    hit.terminal = True
    sol = solve_ivp(rhs, (0, 2 * T), [V0], events=hit, rtol=1e-10, atol=1e-14, method="LSODA")
    t_hit = sol.t_events[0][0]
    # reaching 1e-12 instead of exactly 0 ends a little earlier than t_s
    t_tail = float(pt.lemma1_settling_time(1e-12, T, p))
    assert t_hit == pytest.approx(ts - t_tail, abs=1e-5 * T)


def test_lemma2_paper_numbers():
    # Γ2 = 2ω1 + 2ω2 + 1 with ω = 1e-3, p1 = 7/13, T_c1 = 15/√2 (SPEC section 8)
    r = pt.lemma2_residual(1.004, 15 / math.sqrt(2), 7 / 13)
    assert r == pytest.approx(2.774, abs=5e-4)
    assert pt.lemma2_time_bound(15 / math.sqrt(2)) == pytest.approx(15.0)


@pytest.mark.parametrize("V0,eps,T,p", [(50.0, 0.5, 3.0, 0.5), (1e6, 1.0, 10.0, 7 / 13),
                                        (0.5, 0.05, 2.0, 0.2)])
def test_lemma2_residual_reached_by_sqrt2_T(V0, eps, T, p):
    def rhs(t, v):
        return pt.lemma1_rate(v, T, p) + eps

    Tp = pt.lemma2_time_bound(T)
    sol = solve_ivp(rhs, (0, Tp), [V0], rtol=1e-10, atol=1e-14, method="LSODA", dense_output=True)
    res = pt.lemma2_residual(eps, T, p)
    assert sol.y[0, -1] <= res
    assert pt.lemma2_equilibrium(eps, T, p) <= res


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.2, 1.5])
def test_invalid_p_rejected(bad):
    with pytest.raises(ParameterError, match="p = "):
        pt.lemma1_settling_time(1.0, 1.0, bad)


@pytest.mark.parametrize("bad", [0.0, -3.0, float("inf")])
def test_invalid_T_rejected(bad):
    with pytest.raises(ParameterError, match="T = "):
        pt.lemma1_settling_time(1.0, bad, 0.5)


def test_materialized_is_an_identity_behind_a_conditional_in_a_fast_batch():
    """pt.materialized: outside fusion_boundaries the very value (nothing traced); inside, the
    same values through one conditional (bit for bit, also under vmap), NaN in its floats and
    its integers kept for a NaN time; the value's tree structure and dtypes kept."""
    x = {"a": jnp.asarray([1.5, -2.0, 3e-300]), "k": jnp.asarray([3, 4], dtype=jnp.int32)}
    assert pt.materialized(x) is x

    def f(t, v):
        with pt.fusion_boundaries(t == t):
            return pt.materialized(v)

    text = jax.jit(f).lower(0.0, x).as_text()
    assert text.count("stablehlo.case") == 1
    got = jax.jit(f)(0.0, x)
    assert jax.tree_util.tree_structure(got) == jax.tree_util.tree_structure(x)
    np.testing.assert_array_equal(got["a"], x["a"])
    np.testing.assert_array_equal(got["k"], x["k"])
    assert got["k"].dtype == jnp.int32
    nan = jax.jit(f)(jnp.nan, x)
    assert np.all(np.isnan(nan["a"])) and np.array_equal(nan["k"], x["k"])
    many = jnp.stack([x["a"], 2.0 * x["a"]])
    out = jax.jit(jax.vmap(lambda v: f(0.5, v)))(many)
    np.testing.assert_array_equal(out, many)
