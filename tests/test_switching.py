"""Results that do not hang on the last bit (reliability issue III, item 6): the ``ptsmo``
observer's switching term L_o·sign(e) under classical RK4 had false fixed points picked by the
sign of a rounding residue; its sign is now discretised implicitly (``ptauv.control.pt.switch``,
Acary & Brogliato 2010), so a one-ulp change of the initial state moves the result by no more
than the non-Lipschitz |x|^½ terms make of an ulp."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import integrate

from ptauv.control.pt import switch


def test_switch_is_the_implicit_euler_selection_of_the_sign():
    h, L = 1e-3, 40.0
    x = jnp.array([-1.0, -0.05, -0.02, 0.0, 0.01, 0.04, 2.0])
    s = switch(x, h * L)
    np.testing.assert_array_equal(s, np.clip(np.asarray(x) / (h * L), -1, 1))
    # one implicit Euler step of ẋ = −L s, s ∈ Sgn(x⁺): inside the band it lands on 0 exactly
    x_next = x - h * L * s
    inside = np.abs(np.asarray(x)) <= h * L
    assert np.all(np.asarray(x_next)[inside] == 0)
    np.testing.assert_allclose(np.abs(np.asarray(x_next)[~inside]),
                               np.abs(np.asarray(x)[~inside]) - h * L)
    np.testing.assert_array_equal(switch(x, 0.0), jnp.sign(x))  # continuous time: the sign
    # Lipschitz with constant 1/band (sign is not): an ulp in, an ulp-sized change out
    tiny = 1e-300  # (XLA flushes subnormals to zero)
    assert abs(float(switch(tiny, h * L)) - float(switch(0.0, h * L))) <= tiny / (h * L) * 1.01
    assert float(jnp.sign(tiny)) - float(jnp.sign(0.0)) == 1.0


def test_rk4_with_the_implicit_sign_has_no_rounding_chosen_equilibria():
    """ė = f − k e − L·s(e) under RK4 with h = 1 ms from e = 0 and from e = ±1 ulp: with sign(e)
    the runs settle on different spurious equilibria (O(h·L) apart, chosen by the first
    rounding residue); with the implicit selection they agree to the perturbation's size."""
    h, k, L, f = 1e-3, 5.0, 40.0, 0.0

    def run(s_fn, e0):
        g = lambda t, e: f - k * e - L * s_fn(e)
        return np.asarray(integrate(g, jnp.asarray(e0), h, 2000))

    for e0 in (1e-300, -1e-300, 1e-17):
        sign_runs = run(jnp.sign, e0), run(jnp.sign, 0.0)
        implicit = run(lambda e: switch(e, h * L), e0), run(lambda e: switch(e, h * L), 0.0)
        assert np.abs(sign_runs[0] - sign_runs[1]).max() > 1e-3  # the defect, for the record
        assert np.abs(implicit[0] - implicit[1]).max() <= 2 * abs(e0)


@pytest.mark.slow
def test_a_one_ulp_change_of_the_bluerov2_start_moves_the_ptsmo_run_by_at_most_1e_8():
    """Measured over 30 s (docs/decisions.md, "Switching terms"): before the implicit sign, a
    one-ulp change of x, y or ψ(0) moved η by 2.2e-6 m, and by 6e-7 m for the rest of the run
    (another equilibrium of the observer, F_r 0.49 N apart); now by at most 1.0e-7 m in the
    first second — the observer starts at e = 0, where the PT term's |e|^½ turns an ulp into
    1e-8 and the loop's gains amplify it — and by at most 6.5e-9 m after 2 s. Checked here over
    the regression run's 10 s (the same compiled program as ``tests/test_regression.py``)."""
    import ptauv
    from ptauv.scenario import load_scenario

    spec = load_scenario("bluerov2_heavy").with_config(t_final=10.0, log_interval=0.1)
    assert spec.scenario.observer.kind == "ptsmo"  # PT sliding mode + ptsmo, eight thrusters
    scn = spec.scenario
    eta0, nu0 = np.asarray(scn.eta0, dtype=float), np.asarray(scn.nu0, dtype=float)
    variants = []
    for i in (0, 1, 2, 5):  # north, east, down, yaw: each one ulp away
        e = eta0.copy()
        e[i] = np.nextafter(e[i], np.inf)
        variants.append(dataclasses.replace(scn, eta0=e))
    n = nu0.copy()
    n[0] = 1e-300  # (ν(0) = 0: the smallest normal step away)
    variants.append(dataclasses.replace(scn, nu0=n))
    base = ptauv.simulate(scn, spec.config)["eta"].values
    after = np.arange(base.shape[0]) * 0.1 >= 2.0
    for j, v in enumerate(variants):
        d = np.abs(ptauv.simulate(v, spec.config)["eta"].values - base)
        assert np.all(np.isfinite(d))
        assert d.max() <= 2e-7, (j, d.max())  # the start through |e|^½ (2.2e-6 before)
        assert d[after].max() <= 1e-8, (j, d[after].max())  # 6e-7 before: another equilibrium
