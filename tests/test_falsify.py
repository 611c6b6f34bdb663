"""Worst-case search (``ptauv falsify``): gradients against finite differences, a toy case with a
known worst case, the outputs, CMA-ES on a known function, and file validation."""

import dataclasses
import json
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest
from _cases import STILL
from typer.testing import CliRunner

import ptauv
from ptauv.cli import app
from ptauv.control import NDObserver
from ptauv.falsify import CMAES, FalsifyError, Problem, falsify_from_dict, objective
from ptauv.scenario import load_scenario
from ptauv.sim import derivatives
from ptauv.sim.engine import simulate_pure

LOW = [0.0, 1.0, -0.2, -0.1, 0.0]
HIGH = [1.0, 2.0, 0.3, 0.1, 0.5]

SEARCH = {"initial": {"eta0": {"low": [0.3, 1.3, -0.1, 0.1, 0.2],
                               "high": [0.7, 1.7, 0.0, 0.25, 0.5]}},
          "fault": {"k": {"low": [0.1, 0.0, 0.0, 0.1, 0.1], "high": [0.3, 0.2, 0.0, 0.3, 0.3]}}}


def _problem(observer=None, t_final=3.0, window=1.0):
    raw = {"base": "case1_ic1_tc15_levant", "t_final": t_final, "log_interval": 0.05,
           "batch": 2, "search": SEARCH,
           "objective": {"window_start": window, "temperature": 20.0}}
    fz = falsify_from_dict(raw, "test")
    if observer is not None:
        scn = dataclasses.replace(fz.base.scenario, observer=observer)
        fz = dataclasses.replace(fz, base=dataclasses.replace(fz.base, scenario=scn))
    return Problem(fz)


def _fd(prob, P, eps):
    fd = np.zeros_like(P)
    for j in range(P.shape[1]):
        Pp, Pm = P.copy(), P.copy()
        Pp[:, j] += eps
        Pm[:, j] -= eps
        fd[:, j] = (prob.forward(Pp)[1] - prob.forward(Pm)[1]) / (2 * eps)
    return fd


@pytest.mark.slow
def test_gradients_agree_with_finite_differences_where_the_loop_is_smooth(monkeypatch):
    """PT sliding mode with the (smooth) nonlinear disturbance observer, 3 s with the paper's
    faults: the search's gradient in forward mode (ptauv.sim.derivatives; forced: its 8
    coordinates would take reverse mode, which the other tests here run) ≡ central differences
    of the smoothed objective in the initial state and the fault severities, and so does
    reverse mode through the simulator (jax.checkpoint per step) in the gain C1."""
    monkeypatch.setattr(derivatives, "FORWARD_MAX", 64)
    prob = _problem(NDObserver())
    assert derivatives.forward_mode(len(prob.dims)) and len(prob.dims) > 4
    P = np.random.default_rng(0).uniform(size=(2, len(prob.dims)))
    _, _, g = prob.gradient(P)
    fd = _fd(prob, P, 1e-5)
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6 * np.abs(g).max())
    assert np.abs(g).max() > 1.0  # a real dependence, not a flat objective
    scn, cfg = prob.scn, prob.cfg

    def f(c1):
        s = dataclasses.replace(scn, controller=dataclasses.replace(scn.controller, C1=c1))
        r = simulate_pure(s, cfg, None, True, None, None, True)
        return objective("robustness", r.logs["eta_e"], r.logs["tau_c"],
                         jnp.asarray(prob.scored), prob.tol, prob.tau_max, 20.0)[1]

    c1 = float(scn.controller.C1)
    ad = float(jax.jit(jax.grad(f))(jnp.asarray(c1)))
    fj = jax.jit(f)  # one compiled program for both evaluations
    fd_c1 = (float(fj(jnp.asarray(c1 + 1e-5))) - float(fj(jnp.asarray(c1 - 1e-5)))) / 2e-5
    assert ad == pytest.approx(fd_c1, rel=1e-5), (ad, fd_c1)


@pytest.mark.slow
def test_the_levant_observer_makes_the_objective_non_smooth():
    """Where they do not agree: the Levant differentiator's sign(e0) term switches inside the
    horizon, so the smoothed objective is piecewise smooth at the step's resolution and central
    differences see the switches the pathwise derivative does not (docs/falsify.md): the
    disagreement is orders of magnitude above the smooth loop's (< 1e-6 above)."""
    prob = _problem()
    P = np.random.default_rng(0).uniform(size=(2, len(prob.dims)))
    _, _, g = prob.gradient(P)
    err = np.abs(g - _fd(prob, P, 1e-4)).max() / np.abs(g).max()
    assert err > 1e-3, err


def _toy_files(tmp_path, budget=160):
    (tmp_path / "still.toml").write_text(STILL)
    f = tmp_path / "toy.toml"
    f.write_text(textwrap.dedent(f"""\
        name = "toy"
        base = "still.toml"
        seed = 3
        t_final = 2.0
        log_interval = 0.05
        budget = {budget}
        batch = 8
        [search.initial]
        eta0 = {{ low = {LOW}, high = {HIGH} }}
        [objective]
        window_start = 1.0
        [gradient]
        learning_rate = 0.5
        cost = 3.0
        """))
    return f


@pytest.mark.slow
def test_falsify_finds_the_known_worst_case_and_writes_a_runnable_scenario(tmp_path):
    """The still vehicle: e(t) = η(0) − η_d(t), convex in η(0), so the worst ρ over the box is at
    a vertex: max_i max_t max(|low_i − η_d,i|, |high_i − η_d,i|)/tol_i − 1, computed here from
    the reference on the same grid. The search must reach it and be at least as bad as the
    Monte Carlo sweep of the same cost. (The gradient's cost is pinned, so the test does not
    depend on this machine's timing.)"""
    f = _toy_files(tmp_path)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["falsify", str(f), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "falsify.json").read_text())
    spec = load_scenario(out / "worst.toml")
    times = spec.config.times
    t = times[times >= 1.0 - 1e-9]
    ref = np.stack([np.asarray(spec.scenario.reference(ti)[0]) for ti in t])
    tol = np.asarray(spec.metrics.tol)
    worst = max(float(np.max(np.maximum(np.abs(lo - ref[:, i]), np.abs(hi - ref[:, i]))))
                / tol[i] - 1.0 for i, (lo, hi) in enumerate(zip(LOW, HIGH)))
    assert s["search_best"]["objective"] == pytest.approx(worst, rel=1e-9)
    assert s["search_best"]["objective"] >= s["monte_carlo_best"]["objective"]
    assert s["falsified"] and s["worst_from"] == "search"
    # the worst case re-runs to the same objective; its η(0) lies in the box
    assert s["worst_objective_rerun"] == pytest.approx(s["search_best"]["objective"], rel=1e-12)
    eta0 = np.asarray(spec.scenario.eta0)
    assert np.all(eta0 >= np.array(LOW) - 1e-12) and np.all(eta0 <= np.array(HIGH) + 1e-12)
    h = pd.read_csv(out / "history.csv")
    assert set(h.phase) == {"gradient", "cmaes", "monte_carlo"}
    assert {"objective", "smoothed", "cost", "initial.eta0[0]"} <= set(h.columns)
    assert (h[h.phase == "monte_carlo"].shape[0]) == s["monte_carlo_runs"]
    assert s["monte_carlo_runs"] >= s["search_cost_simulations"]
    for name in ("report.md", "figures/history.png", "provenance.json", "worst/metrics.json"):
        assert (out / name).is_file(), name
    assert "at least as bad as" in (out / "report.md").read_text()
    r2 = CliRunner().invoke(app, ["run", str(out / "worst.toml"), "--out", str(tmp_path / "w")])
    assert r2.exit_code == 0, r2.output
    r3 = CliRunner().invoke(app, ["falsify", str(f), "--out", str(out)])
    assert r3.exit_code == 2 and "--overwrite" in r3.output


def test_cmaes_finds_the_maximum_of_a_known_function():
    target = np.array([0.2, 0.9, 0.55, 0.0])
    es = CMAES(np.full(4, 0.5), 0.3, 12, np.random.default_rng(1))
    for _ in range(120):
        x = es.ask()
        es.tell(x, -np.sum((x - target) ** 2, axis=1))
    np.testing.assert_allclose(es.mean, target, atol=1e-4)


def test_objective_exact_and_smoothed():
    e = np.zeros((4, 5))
    e[2, 1] = 0.03  # 3 × tol in y at t index 2
    tol = np.array([0.01, 0.01, 0.01, 0.005, 0.005])
    scored = np.array([False, True, True, True])
    exact, smooth = objective("robustness", e, np.zeros((4, 5)), scored, tol, np.ones(5), 50.0)
    assert float(exact) == pytest.approx(2.0)
    assert float(exact) <= float(smooth) <= float(exact) + np.log(15) / 50.0
    e[2, 1] = 0.0
    e[0, 0] = 1.0  # outside the window: not scored
    assert float(objective("robustness", e, e, scored, tol, np.ones(5), 50.0)[0]) == -1.0
    tau = np.zeros((4, 5))
    tau[0, 3] = 120.0  # 2.4 × τ_max = 50 N·m in pitch, outside the window: still counted
    peak, _ = objective("peak_input", e, tau, scored, tol, np.full(5, 50.0), 50.0)
    assert float(peak) == pytest.approx(2.4)
    e = np.zeros((4, 5))
    e[1:, 0] = 0.02  # 2 tolerances in x over the whole window
    rms, rms_s = objective("residual", e, tau, scored, tol, np.ones(5), 50.0)
    assert float(rms) == pytest.approx(2.0) and float(rms_s) == float(rms)


@pytest.mark.parametrize("change, message", [
    ({"budgett": 3}, "budgett: unknown key"),
    ({"search": {"initial": {"eta0": {"low": [1.0] * 5, "high": [0.0] * 5}}}},
     "high[0] = 0.0 is below low[0] = 1.0"),
    ({"search": {"fault": {"k": {"low": [0.0] * 5, "high": [1.0] * 5}}}}, "within [0, 1)"),
    ({"search": {}}, "nothing to search"),
    ({"objective": {"window_start": 50.0}}, "must be below the horizon"),
    ({"base": "nope"}, "neither a preset"),
    ({"batch": 1}, "batch"),
    ({"objective": {"kind": "worst"}}, "objective.kind"),
])
def test_invalid_files_name_the_field(change, message):
    raw = {"base": "case1_ic1_tc15_levant", "t_final": 20.0, "search": SEARCH, **change}
    with pytest.raises(FalsifyError, match=message.replace("[", r"\[").replace("(", r"\(")
                       .replace(")", r"\)")):
        falsify_from_dict(raw, "bad.toml")


def test_invalid_file_exits_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('base = "case1_ic1_tc15"\nbudget = 0\n[search.initial]\n'
                 'eta0 = { low = [0.0, 0, 0, 0, 0], high = [1.0, 0, 0, 0, 0] }\n')
    r = CliRunner().invoke(app, ["falsify", str(f), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "budget" in r.output, r.output
    assert ptauv.__version__
