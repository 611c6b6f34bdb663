"""Ocean current (constant, Gauss–Markov) and the ``none`` controller."""

import numpy as np
import pytest

import ptauv  # noqa: F401  (x64)
from ptauv.model.currents import OceanCurrent
from ptauv.scenario import ScenarioError, parse_scenario
from ptauv.sim.results import simulate

OPEN_LOOP = {"base": "case1_ic1_tc15_levant", "controller": {"kind": "none"},
             "observer": {"kind": "none"}, "disturbance": {"kind": "none"},
             "actuator": {"fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}},
             "initial": {"eta0": [0.0, 0.0, 0.0, 0.1, 0.0], "nu0": [0.5, 0.0, 0.0, 0.0, 0.0]}}


def _run(extra, t_final=200.0, log=0.1):
    spec = parse_scenario({**OPEN_LOOP, **extra,
                           "simulation": {"t_final": t_final, "log_interval": log}})
    return spec, simulate(spec.scenario, spec.config)


def test_constant_current_drifts_the_uncontrolled_vehicle():
    """τ_c ≡ 0 in a constant current: damping drives the velocity relative to the water to 0, so
    the velocity over ground tends to the current (the analytic limit) and the logged body
    velocity over ground to Rᵀ V_c."""
    vc = np.array([0.3, -0.2, 0.05])
    spec, ds = _run({"current": {"velocity": vc.tolist()}})
    assert np.all(ds["tau_c"].values == 0.0)
    eta, t = ds["eta"].values, ds.time.values
    v_ground = (eta[-1, :3] - eta[-101, :3]) / (t[-1] - t[-101])
    np.testing.assert_allclose(v_ground, vc, atol=1e-6)
    np.testing.assert_allclose(ds["nu_r"].values[-1], 0.0, atol=1e-6)
    th, ps = eta[-1, 3], eta[-1, 4]
    R = np.array([[np.cos(ps) * np.cos(th), -np.sin(ps), np.cos(ps) * np.sin(th)],
                  [np.sin(ps) * np.cos(th), np.cos(ps), np.sin(ps) * np.sin(th)],
                  [-np.sin(th), 0.0, np.cos(th)]])
    np.testing.assert_allclose(ds["nu"].values[-1, :3], R.T @ vc, atol=1e-6)
    np.testing.assert_array_equal(ds["current"].values[-1], vc)  # constant


@pytest.mark.slow
def test_still_water_current_matches_no_current():
    """V_c = 0 gives today's trajectories to rounding. Not bit for bit: the extra (zero) terms
    change XLA's fusion and floating-point contraction (measured 4e-18 m in η after 5 s); a
    scenario without [current] compiles to exactly the loop without it (same kernels)."""
    a = parse_scenario({"base": "case1_ic1_tc15_levant", "simulation": {"t_final": 3.0}})
    b = parse_scenario({"base": "case1_ic1_tc15_levant", "simulation": {"t_final": 3.0},
                        "current": {"velocity": [0.0, 0.0, 0.0]}})
    da, db = simulate(a.scenario, a.config), simulate(b.scenario, b.config)
    for v in ("eta", "nu", "tau_c", "F_r"):
        np.testing.assert_allclose(db[v].values, da[v].values, rtol=0, atol=1e-12, err_msg=v)
    np.testing.assert_allclose(db["f_l"].values, da["f_l"].values, rtol=0, atol=1e-10)


def test_gauss_markov_statistics_and_seed():
    """The exact discrete update: stationary mean and standard deviation, lag-one
    autocorrelation e^(−Δt/T); same seed same path, another seed another."""
    import jax
    import jax.numpy as jnp

    cur = OceanCurrent(model="gauss_markov", velocity=(0.2, -0.1, 0.0), sigma=(0.05, 0.02, 0.0),
                       time_constant=2.0, seed=7.0)
    dt, n = 0.01, 200_000

    @jax.jit
    def path(c):
        def body(v, k):
            v2 = c.advance(v, k, dt)
            return v2, v2
        return jax.lax.scan(body, c.initial(), jnp.arange(n))[1]

    v = np.asarray(path(cur))
    m, s = v.mean(axis=0), v.std(axis=0)
    # the correlation time is 200 steps: ~1000 independent samples → 3 % of σ on the mean
    np.testing.assert_allclose(m, [0.2, -0.1, 0.0], atol=3.5 * 0.05 / np.sqrt(n / 400))
    np.testing.assert_allclose(s[:2], [0.05, 0.02], rtol=0.1)
    assert s[2] == 0.0
    x = v[:, 0] - v[:, 0].mean()
    np.testing.assert_allclose(np.dot(x[1:], x[:-1]) / np.dot(x, x), np.exp(-dt / 2.0),
                               atol=2e-3)
    again = np.asarray(path(cur))
    other = np.asarray(path(OceanCurrent(model="gauss_markov", velocity=(0.2, -0.1, 0.0),
                                         sigma=(0.05, 0.02, 0.0), time_constant=2.0, seed=8.0)))
    np.testing.assert_array_equal(v, again)
    assert np.max(np.abs(v - other)) > 1e-3


def test_gauss_markov_in_the_loop_is_held_per_step():
    spec, ds = _run({"current": {"model": "gauss_markov", "velocity": [0.2, 0.0, 0.0],
                                 "sigma": [0.05, 0.05, 0.0], "time_constant": 5.0,
                                 "seed": 3}}, t_final=20.0, log=0.001)
    c = ds["current"].values
    assert np.all(np.diff(c[:, 0]) != 0)  # a new value every step (log = dt)
    assert np.all(c[:, 2] == 0.0) and int(ds["status"]) == 0


def test_refusals_and_round_trip():
    import tomllib

    with pytest.raises(ScenarioError, match="implementable observer"):
        parse_scenario({"base": "case1_ic1_tc15", "current": {"velocity": [0.1, 0.0, 0.0]}})
    with pytest.raises(ScenarioError, match="current.sigma"):
        parse_scenario({**OPEN_LOOP, "current": {"model": "gauss_markov",
                                                 "sigma": [-0.1, 0.0, 0.0]}})
    with pytest.raises(ScenarioError, match="current.model"):
        parse_scenario({**OPEN_LOOP, "current": {"model": "tidal"}})
    spec = parse_scenario({**OPEN_LOOP, "current": {"model": "gauss_markov",
                                                    "velocity": [0.3, 0.0, 0.0],
                                                    "sigma": [0.02, 0.02, 0.0], "seed": 5}})
    back = parse_scenario(tomllib.loads(spec.to_toml()))
    assert back.scenario.current.model == "gauss_markov"
    np.testing.assert_array_equal(back.scenario.current.velocity, [0.3, 0.0, 0.0])
    assert back.scenario.controller.kind == "none" and back.scenario.controller.bound() is None


@pytest.mark.slow
def test_tracking_in_a_current_with_an_implementable_observer():
    """PT sliding mode with the Levant observer in a 0.3 m/s cross current: the current's effect
    on the controller's model is part of the lumped disturbance, and the run still settles."""
    spec = parse_scenario({"base": "case1_ic1_tc15_levant", "simulation": {"t_final": 20.0},
                           "current": {"velocity": [0.0, 0.3, 0.0]}})
    ds = simulate(spec.scenario, spec.config)
    late = np.abs(ds["eta_e"].sel(time=slice(15.0, None))).max("time").values
    assert np.all(late < np.array([0.01, 0.01, 0.01, 0.005, 0.005])), late
