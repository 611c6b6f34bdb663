"""Every refusal names the key as the file writes it (reliability issue III, item 4): each kind
of input file — scenario, sweep, comparison, falsification, tuning, thruster layout — with a
malformed value at every nesting level (top-level key, table, nested table, inline table, list
element, array of tables), through the command a user runs: exit 2, the file and the dotted key
in the message, no prefix doubled, no traceback, and nothing written."""

from __future__ import annotations

import re
import textwrap

import pytest
from typer.testing import CliRunner

from ptauv.cli import app

runner = CliRunner()

SCENARIO = [  # (file body, the key as written)
    ("name = 5\n", "name"),
    ("colour = 1\n", "colour"),
    ("[simulation]\ndt = -1.0\n", "simulation.dt"),
    ("[controller]\nT_s = -2.0\n", "controller.T_s"),
    ("[actuator.fault]\nk = [0.3, 2.0, 0.0, 0.0, 0.0]\n", "actuator.fault.k"),
    ('[actuator.fault]\nk = [0.3, "x", 0.0, 0.0, 0.0]\n', "actuator.fault.k"),
    ("[initial]\neta0 = [0, 0, 0, 0]\n", "initial.eta0"),
    (
        'base = "bluerov2_heavy"\n[vehicle]\nadded_mass = [-100, 0, 0, 0, 0, 0]\n',
        "vehicle.added_mass",
    ),
    ('base = "bluerov2_heavy"\n[vehicle]\nm = 1e308\n', "vehicle.m"),
    ('base = "bluerov2_heavy"\n[vehicle]\nm = 1e308\nrho = 1e308\n', "vehicle.m"),
    ('base = "bluerov2_heavy"\n[vehicle]\ninertia = [1e308, 1e308, 1e308]\n',
     "vehicle.inertia"),  # M finite, its eigenvalues not computable: refused, not exit 3
    (
        'base = "bluerov2_heavy"\n[thrusters.fault]\nloss = [2, 0, 0, 0, 0, 0, 0, 0]\n',
        "thrusters.fault.loss",
    ),
    (
        'base = "bluerov2_heavy"\n[thrusters]\nnames = ["a", "a", "b", "c", "d", "e", "f", "g"]\n',
        "thrusters.names",
    ),
    ('base = "bluerov2_heavy"\n[thrusters]\nlayout = "auv8"\n', "thrusters.layout"),
]

SWEEP_HEAD = 'name = "k"\nbase = "case1_ic1_tc15"\nt_final = 0.2\n'
SWEEP = [
    ("runs = -1\n", "runs"),
    ("runs = 2\nchunk_size = 1.5\n", "chunk_size"),
    ('runs = 2\ntrajectories = ["c00-s000009"]\n', "trajectories"),
    (
        'runs = 2\n[sample.initial]\nkind = "box"\nhalf_width = "wide"\n',
        "sample.initial.half_width",
    ),
    (
        'runs = 2\n[sample.fault]\nk = { low = [0, 0, 0, 0, 0], high = "x" }\n',
        "sample.fault.k.high",
    ),
]

COMPARE_HEAD = "t_final = 0.2\n"
COMPARE = [
    (
        '[controllers.pd]\nkind = "pd"\nkp = "x"\n[scenarios.a]\nbase = "case1_ic1_tc15"\n',
        "controllers.pd.kp",
    ),
    ('[controllers.pd]\nkind = "pd"\n[scenarios.a]\nbase = 5\n', "scenarios.a.base"),
    (
        '[controllers.pd]\nkind = "pd"\n[scenarios.a]\nbase = "case1_ic1_tc15"\n'
        "[scenarios.a.simulation]\ndt = -1.0\n",
        "scenarios.a.simulation.dt",
    ),
    ('runs = 0\n[controllers.pd]\nkind = "pd"\n[scenarios.a]\nbase = "case1_ic1_tc15"\n', "runs"),
]

FALSIFY_HEAD = 'name = "f"\nbase = "case1_ic1_tc15"\nt_final = 16.0\n'
FALSIFY = [
    ("budget = -5\n", "budget"),
    (
        "budget = 32\n[search.fault]\n"
        "k = { low = [0, 0, 0, 0, 0], high = [2, 0.5, 0.5, 0.5, 0.5] }\n",
        "search.fault.k",
    ),
    (
        'budget = 32\n[objective]\nkind = "robustness"\ntemperature = "hot"\n',
        "objective.temperature",
    ),
]

TUNE_HEAD = 'name = "t"\nbase = "case1_ndo"\n'
TUNE = [
    ("steps = 0\n", "steps"),
    ("[cost]\nenergy = -1.0\n", "cost.energy"),
]

LAYOUT = [
    (
        '[[thruster]]\nname = "a"\nposition = [0, 0, 0]\ndirection = [1, 0, 0]\nf_min = "x"\n'
        "f_max = 1.0\n",
        "thruster.0.f_min",
    ),
    ("dofs = 7\nmatrix = [[1]]\nf_min = [-1]\nf_max = [1]\n", "dofs"),
    (
        '[[thruster]]\nname = "a"\nposition = [0, 0, 0]\ndirection = [1, 0, 0]\nf_min = -1\n'
        'f_max = 1.0\n[[thruster]]\nname = "a"\nposition = [0, 0, 0]\ndirection = [0, 1, 0]\n'
        "f_min = -1\nf_max = 1.0\n",
        "thruster 1",
    ),
]


def _check(r, path, key: str, out) -> None:
    text = r.output
    assert r.exit_code == 2, text
    assert "Traceback" not in text and "Warning" not in text, text
    assert path.name in text, text
    assert re.search(rf"(^|[\s'\"`]){re.escape(key)}\b", text), (key, text)
    first = key.split(".")[0]
    assert f"{first}.{first}." not in text, text  # no doubled prefix
    assert out is None or not out.exists(), "something was written"


def _cases(cases, head=""):
    return [pytest.param(head + body, key, id=key) for body, key in cases]


@pytest.mark.parametrize("body,key", _cases(SCENARIO))
def test_scenario_files(tmp_path, body, key):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    out = tmp_path / "o"
    for args in (["show", p], ["run", p, "--out", out]):
        _check(runner.invoke(app, [str(a) for a in args]), p, key, out)


@pytest.mark.parametrize(
    "kind,body,key",
    [
        *[("sweep", b, k) for b, k in [(SWEEP_HEAD + b, k) for b, k in SWEEP]],
        *[("compare", b, k) for b, k in [(COMPARE_HEAD + b, k) for b, k in COMPARE]],
        *[("falsify", b, k) for b, k in [(FALSIFY_HEAD + b, k) for b, k in FALSIFY]],
        *[("tune", b, k) for b, k in [(TUNE_HEAD + b, k) for b, k in TUNE]],
    ],
)
def test_study_files(tmp_path, kind, body, key):
    p = tmp_path / "bad.toml"
    p.write_text(textwrap.dedent(body))
    out = tmp_path / "o"
    extra = ["--workers", "0"] if kind in ("sweep", "compare") else []
    _check(runner.invoke(app, [kind, str(p), "--out", str(out), *extra]), p, key, out)


@pytest.mark.parametrize("body,key", _cases(LAYOUT))
def test_layout_files(tmp_path, body, key):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    _check(runner.invoke(app, ["thrusters", str(p)]), p, key, None)
