"""Gain tuning (``ptauv tune``): it lowers the held-out cost, keeps T_c and the constraints, writes
a runnable preset; the reparametrisation holds the constraints for any θ; file validation."""

import json
import textwrap

import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from ptauv.cli import app
from ptauv.control import PTBackstepping, PTSlidingMode
from ptauv.scenario import load_scenario
from ptauv.tune import TuneError, cost_terms, gains_of, theta0, tunable, tune_from_dict


def _files(tmp_path):
    (tmp_path / "base.toml").write_text('name = "b"\nbase = "case1_ic1_tc15"\n'
                                        '[observer]\nkind = "ndo"\n')
    f = tmp_path / "t.toml"
    f.write_text(textwrap.dedent("""\
        name = "t"
        base = "base.toml"
        seed = 4
        t_final = 4.0
        log_interval = 0.05
        train = 3
        held_out = 3
        steps = 6
        learning_rate = 0.1
        [sample.initial]
        kind = "box"
        half_width = [0.3, 0.3, 0.05, 0.1, 0.1]
        """))
    return f


@pytest.mark.slow
def test_tune_lowers_the_held_out_cost_and_keeps_the_bound(tmp_path):
    f = _files(tmp_path)
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["tune", str(f), "--out", str(out)])
    assert r.exit_code == 0, r.output
    s = json.loads((out / "tune.json").read_text())
    held = {row["gains"]: row for row in s["table"] if row["set"] == "held_out"}
    train = {row["gains"]: row for row in s["table"] if row["set"] == "train"}
    assert held["tuned"]["cost"] < held["paper"]["cost"]
    assert train["tuned"]["cost"] < train["paper"]["cost"]
    g = s["gains_tuned"]
    assert g["T_s"] + g["T_f"] == pytest.approx(15.0, abs=1e-12)
    assert 0 < g["p1"] < 1 and 0 < g["p2"] < 1 and g["C1"] > 0 and g["k_chi"] >= 0
    assert s["bound_s"]["tuned"] == pytest.approx(s["bound_s"]["paper"], abs=1e-12)
    preset = load_scenario(out / "preset.toml")  # validated like any scenario file
    assert float(preset.scenario.controller.C1) == pytest.approx(g["C1"], rel=1e-12)
    assert preset.scenario.observer.kind == "ndo"
    assert "observer.k1" in s["tuned"]  # an implementable observer's gains are tuned too
    assert float(preset.scenario.observer.k1) == pytest.approx(g["observer.k1"], rel=1e-12)
    assert g["observer.k1"] > 0
    for name in ("table.md", "table.csv", "history.csv", "report.md", "figures/cost.png",
                 "provenance.json"):
        assert (out / name).is_file(), name
    assert "lower the held-out cost" in (out / "report.md").read_text()


@pytest.mark.parametrize("theta", [-50.0, -3.0, 0.0, 3.0, 50.0])
def test_reparametrisation_keeps_the_constraints(theta):
    smc = PTSlidingMode()
    names = tuple(tunable(smc, None))
    assert names == ("split", "C1", "p1", "p2", "k_chi")  # derived from the declarations
    g = gains_of(smc, names, jnp.full(5, theta))
    assert float(g["T_s"] + g["T_f"]) == pytest.approx(smc.bound(), abs=1e-12)
    assert 0 < float(g["T_s"]) < smc.bound() and 0 < float(g["T_f"])
    assert 0 < float(g["p1"]) < 1 and 0 < float(g["p2"]) < 1
    assert float(g["C1"]) >= 0 and float(g["k_chi"]) >= 0
    bs = PTBackstepping()
    b = gains_of(bs, tuple(tunable(bs, None)), jnp.full(4, theta))
    assert float(b["c2"]) >= 0 and float(b["c1"]) >= 0 and float(b["T1"]) >= 0
    assert 0 < float(b["p1"]) < 1


def test_reparametrisation_starts_at_the_given_gains():
    smc = PTSlidingMode()
    names = tuple(tunable(smc, None))
    g = gains_of(smc, names, jnp.asarray(theta0(smc, names)))
    for k in ("T_s", "T_f", "C1", "p1", "p2", "k_chi"):
        assert float(g[k]) == pytest.approx(float(getattr(smc, k)), rel=1e-12)


def test_cost_terms_in_closed_form():
    """The trapezoidal rule of every metric integral: exact for the linear ITAE integrand."""
    t = np.arange(5) * 0.5
    e = np.zeros((5, 5))
    e[:, 0] = 0.01  # one tolerance in x throughout
    tau = np.zeros((5, 5))
    tau[2, 1] = 200.0  # 2 × τ_max in sway at one instant
    terms = cost_terms(t, e, tau, np.full(5, 0.01), np.full(5, 100.0), 0.05, False)
    assert float(terms["itae"]) == pytest.approx(2.0 ** 2 / 2)  # ∫₀² t dt
    assert float(terms["energy"]) == pytest.approx(0.5)  # a hat of height 1 and base 1 s
    assert float(terms["saturation"]) == pytest.approx(1 / 5)
    assert float(terms["chattering"]) == pytest.approx(4.0)  # up 2, down 2


@pytest.mark.parametrize("change, message", [
    ({"steps": 0}, "steps"),
    ({"tune": ["c1"]}, "not a gain of the smc controller"),
    ({"base": "case1_ic1_pd"}, "cannot be tuned"),
    ({"train": 3, "cost": {"energy": -1.0}}, "cost.energy"),
    ({"extra": 1}, "extra: unknown key"),
    ({"tune": ["observer.k1"]}, "the oracle observer 'paper' has no tunable gains"),
    ({"tune": []}, "nothing to tune"),
])
def test_invalid_files_name_the_field(change, message):
    raw = {"base": "case1_ic1_tc15", "t_final": 2.0, **change}
    with pytest.raises(TuneError, match=message):
        tune_from_dict(raw, "bad.toml")


@pytest.mark.slow
def test_backstepping_tuning_keeps_the_gains_admissible_and_the_bound(tmp_path):
    """PT backstepping (Case 2, the paper's oracle observer: observer gains are not tunable):
    c1, c2, T1, p1 tuned from the paper's (c2 = 1); gains stay admissible, √2·T_c1 unchanged."""
    from ptauv.tune import run_tune

    tn = tune_from_dict({"base": "case2_ic1_tc15", "t_final": 3.0, "log_interval": 0.05,
                         "train": 2, "held_out": 2, "steps": 4, "learning_rate": 0.2,
                         "sample": {"initial": {"kind": "box",
                                                "half_width": [0.2, 0.2, 0.05, 0.05, 0.05]}}},
                        "bs.toml")
    assert tn.names == ("c1", "c2", "T1", "p1")
    s = run_tune(tn, tmp_path / "out", figures=False, log=lambda _: None)
    g = s["gains_tuned"]
    assert g["c2"] > 0 and g["c1"] > 0 and g["T1"] > 0 and 0 < g["p1"] < 1
    assert s["bound_s"]["tuned"] == pytest.approx(s["bound_s"]["paper"], abs=1e-12)
    train = {r["gains"]: r["cost"] for r in s["table"] if r["set"] == "train"}
    assert train["tuned"] <= train["paper"]  # the best iterate is kept (the start included)
