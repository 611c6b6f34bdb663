"""Property-based: a valid scenario or sweep mapping with one invalid value at a random place is
refused cleanly — a ScenarioError / SweepError (never another exception) naming that field as it
is written in the file."""

from __future__ import annotations

import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ptauv import registry
from ptauv.blocks import Option, Param, fields_of, to_plain
from ptauv.scenario import PLAIN_TABLES, REGISTRY_TABLES, ScenarioError, load_scenario, validate
from ptauv.sim.scenario import Scenario

BASE = load_scenario("case1_ic1_tc15").to_dict()
BAD_SCALARS = (float("nan"), float("inf"), -float("inf"), "text", True, [1.0], {"a": 1})


def _violations(spec: Param) -> list[float]:
    out = []
    for key, v in spec.bounds().items():
        out += {"gt": [v, v - 1.0], "ge": [v - 1.0, v - 1e-9 * max(1, abs(v))],
                "lt": [v, v + 1.0], "le": [v + 1.0]}[key]
    return out


def _candidates() -> list[tuple[tuple[str, ...], dict | None, object]]:
    """(path in the file, table replacing BASE's (for another kind) or None, invalid value)."""
    out = []

    def add(path, spec, table=None):
        if isinstance(spec, Option):
            out.append((path, table, "bogus-choice" if spec.choices is not None else "yes"))
            return
        bad = list(BAD_SCALARS[:4]) + _violations(spec)
        if spec.size is None:
            out.extend((path, table, v) for v in bad)
        else:
            for v in bad[:4] + _violations(spec):
                for i in sorted({0, min(3, spec.size - 1)}):  # 3 vectors have no [3]
                    out.append((path + (i,), table, v))
            out.append((path, table, [0.1, 0.2]))
            out.append((path, table, "text"))

    for table, cls in PLAIN_TABLES.items():
        for name, spec in fields_of(cls):
            if isinstance(spec, type):  # nested block (actuator.fault)
                for n2, s2 in fields_of(spec):
                    add((table, name, n2), s2)
            else:
                add((table, name), spec)
    for table in REGISTRY_TABLES:
        for _kind, cls in registry.items(table):
            for name, spec in fields_of(cls):
                if isinstance(spec, (Param, Option)):
                    add((table, name), spec, to_plain(cls()))
        out.append(((table, "kind"), None, "no-such-kind"))
    for name in ("eta0", "nu0"):
        add(("initial", name), dict(fields_of(Scenario))[name])
    out.append((("initial", "eta0", 3), None, math.pi / 2))
    out.append((("simulation", "unknown_key"), None, 1.0))
    out.append((("schema_version",), None, 99))
    out.append((("name",), None, "spaces are not allowed"))
    return out


CANDIDATES = _candidates()


def _set(d: dict, path: tuple, value: object) -> None:
    for p in path[:-1]:
        d = d.setdefault(p, {}) if isinstance(d, dict) else d[p]
    d[path[-1]] = value


def _written(path: tuple) -> str:
    """The field as the message must name it: dotted, list indices included as in the file."""
    return ".".join(str(p) for p in path if not isinstance(p, int))


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(CANDIDATES))
def test_one_invalid_value_in_a_scenario_is_refused_naming_it(case):
    _assert_refused(case)


def _assert_refused(case: tuple) -> None:
    path, table, value = case
    data = copy.deepcopy(BASE)
    if table is not None:
        data[path[0]] = dict(table)
    _set(data, path, value)
    with pytest.raises(ScenarioError) as info:
        validate(data, "invalid.toml")
    msg = str(info.value)
    assert _written(path) in msg, (path, value, msg)
    assert "Traceback" not in msg


def test_every_field_of_every_block_is_covered():
    paths = {c[0][:2] for c in CANDIDATES}
    assert ("controller", "T_s") in paths and ("observer", "L_o") in paths
    assert ("actuator", "fault") in paths and ("reference", "yaw_tangent") in paths
    assert len(CANDIDATES) > 500


# ---- sweeps -------------------------------------------------------------------------------
SWEEP = {
    "name": "h", "base": "case1_ic1_tc15", "runs": 3, "seed": 1, "chunk_size": 2,
    "t_final": 1.0, "log_interval": 0.05, "trajectories": ["c00-s000000"],
    "sample": {"initial": {"kind": "box", "half_width": [0.1, 0.1, 0.0, 0.05, 0.05]},
               "fault": {"k": {"low": [0.0] * 5, "high": [0.3] * 5}},
               "disturbance": {"amplitude_scale": {"low": 0.5, "high": 2.0}}},
    "grid": {"T_c": [15.0], "controller": ["smc"], "observer": ["paper"], "aux": ["paper"]},
}

SWEEP_CANDIDATES = [
    (("runs",), v, "runs") for v in (0, -1, 1.5, "many", float("nan"), 10**9)
] + [
    (("seed",), v, "seed") for v in (-1, "x", 0.5)
] + [
    (("chunk_size",), v, "chunk_size") for v in (0, -3, "x")
] + [
    (("t_final",), v, "t_final") for v in (0.0, -1.0, float("nan"), float("inf"), 1e9, "x")
] + [
    (("log_interval",), v, "log_interval") for v in (0.0, -0.05, float("nan"), "x", 0.0123)
] + [
    (("schema_version",), 7, "schema_version"), (("name",), "bad name", "name"),
    (("base",), "no_such_preset", "base"), (("base",), 3, "base"),
    (("plugins",), "not-a-list", "plugins"),
    (("trajectories",), ["c0-s1"], "trajectories"),
    (("trajectories",), ["c05-s000000"], "c05-s000000"),
    (("sample", "initial", "kind"), "cube", "sample.initial.kind"),
    (("sample", "initial", "half_width"), [0.1, 0.1], "sample.initial.half_width"),
    (("sample", "initial", "half_width", 3), float("nan"), "sample.initial.half_width"),
    (("sample", "initial", "half_width", 0), -1.0, "sample.initial.half_width"),
    (("sample", "initial", "half_width", 3), 2.0, "sample.initial.half_width[3]"),
    (("sample", "fault", "k", "high", 1), 1.0, "sample.fault"),
    (("sample", "fault", "k", "low", 0), -0.1, "sample.fault"),
    (("sample", "fault", "k", "high", 2), float("nan"), "sample.fault.k.high"),
    (("sample", "fault", "k", "low"), [0.5] * 5, "sample.fault.k"),
    (("sample", "disturbance", "amplitude_scale", "low"), "x",
     "sample.disturbance.amplitude_scale.low"),
    (("sample", "disturbance", "amplitude_scale", "high"), 0.1,
     "sample.disturbance.amplitude_scale"),
    (("sample", "oops"), {}, "sample.oops"),
    (("grid", "T_c"), [-1.0], "grid.T_c"),
    (("grid", "T_c"), [float("nan")], "grid.T_c"),
    (("grid", "controller"), ["nope"], "grid.controller"),
    (("grid", "observer"), ["kalman"], "grid.observer"),
    (("grid", "aux"), ["magic"], "grid.aux"),
    (("grid", "aux"), ["antiwindup"], "controller.aux"),  # valid name, invalid for a cell
    (("colour",), "red", "colour"),
]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(SWEEP_CANDIDATES))
def test_one_invalid_value_in_a_sweep_is_refused_naming_it(case):
    from ptauv.sweep import SweepError, sweep_from_dict

    path, value, fragment = case
    data = copy.deepcopy(SWEEP)
    if path == ("grid", "aux") and value == ["antiwindup"]:
        data["grid"].update(controller=["pd"], T_c=[])  # a controller without an aux system
    _set(data, path, value)
    with pytest.raises(SweepError) as info:
        sweep_from_dict(data, "hypothesis-sweep.toml")
    assert fragment in str(info.value), (path, value, str(info.value))


@pytest.mark.slow
def test_every_candidate_is_refused_exhaustively():
    """The same property over every candidate (the random test above samples them)."""
    for case in CANDIDATES:
        _assert_refused(case)


# ---- the optional layers, booleans where numbers are meant (issue 21) ----------------------
def _layer_candidates() -> list[tuple[tuple[str, ...], dict | None, object]]:
    from ptauv.schema import file_fields
    from ptauv.sim.scenario import LAYERS

    out = []
    for table, cls in LAYERS.items():
        if table == "thrusters":
            continue  # its own table format: below
        for name, spec in file_fields(cls):
            if isinstance(spec, Option):
                out += [((table, name), None, v) for v in ("yes", 1, "bogus-choice")]
            elif isinstance(spec, Param):
                bad = [True, "text", float("nan"), *_violations(spec)]
                if spec.integer:
                    bad.append(1.5)
                if spec.size is None:
                    out += [((table, name), None, v) for v in bad]
                else:
                    out += [((table, name, 0), None, v) for v in bad]
                    out.append(((table, name), None, [0.1] * (spec.size + 1)))
    for name, v in (("fault_aware", "yes"), ("fault_aware", 1), ("detection_delay", True),
                    ("detection_delay", -1.0), ("priority", [1.0, 1.0]), ("layout", 3),
                    ("weight", [True] * 8)):
        out.append((("thrusters", name), None, v))
    return out


_LB = {**copy.deepcopy(load_scenario("case1_ic1_tc15_levant").to_dict()),
       "controller_model": {}, "current": {}, "sensors": {}, "thrusters": {"layout": "auv8"}}
_LB["actuator"]["fault"].update(k=[0.0] * 5, tau_a=[0.0] * 5)
LAYER_BASE = validate(_LB, "layers.toml").to_dict()  # every key of every layer, resolved
LAYER_CANDIDATES = _layer_candidates()


def test_the_layer_base_is_valid():
    spec = validate(copy.deepcopy(LAYER_BASE), "layers.toml")
    assert spec.scenario.sensors is not None and spec.scenario.thrusters is not None


@pytest.mark.parametrize("case", LAYER_CANDIDATES, ids=lambda c: ".".join(map(str, c[0])) +
                         "=" + repr(c[2])[:12])
def test_one_invalid_value_in_an_optional_table_is_refused_naming_it(case):
    path, _, value = case
    data = copy.deepcopy(LAYER_BASE)
    _set(data, path, value)
    with pytest.raises(ScenarioError) as info:
        validate(data, "invalid.toml")
    assert _written(path) in str(info.value), (path, value, str(info.value))


# ---- compare, falsify and tune files ------------------------------------------------------
COMPARE = {"name": "c", "seed": 1, "t_final": 1.0, "log_interval": 0.05, "chunk_size": 4,
           "controllers": {"smc": {"from": "case1_ic1_tc15"}, "pd": {"kind": "pd"}},
           "scenarios": {"nominal": {"base": "case1_ic1_tc15"},
                         "mc": {"base": "case1_ic1_tc15", "runs": 3,
                                "sample": {"fault": {"k": {"low": [0.0] * 5,
                                                           "high": [0.2] * 5}}}}}}
COMPARE_CANDIDATES = [
    (("runs_x",), 1, "runs_x"), (("seed",), True, "seed"), (("seed",), 1.5, "seed"),
    (("chunk_size",), True, "chunk_size"), (("t_final",), True, "t_final"),
    (("log_interval",), "x", "log_interval"), (("name",), "bad name", "name"),
    (("scenarios", "mc", "runs"), True, "scenarios.mc.runs"),
    (("scenarios", "mc", "runs"), 0, "scenarios.mc.runs"),
    (("scenarios", "mc", "sample", "fault", "k", "high", 1), 1.0, "scenarios.mc.sample.fault"),
    (("scenarios", "mc", "sample", "fault", "k", "high", 1), True, "scenarios.mc.sample"),
    (("scenarios", "mc", "sample", "oops"), {}, "scenarios.mc.sample.oops"),
    (("scenarios", "nominal", "base"), "no_such", "no_such"),
    (("controllers", "pd", "kp"), [True] * 5, "controllers.pd.kp"),  # as the file writes it
    (("controllers", "pd", "kind"), "nope", "controllers.pd.kind"),
    (("controllers", "smc", "from"), 3, "controllers.smc.from"),
]

FALSIFY = {"name": "f", "base": "case1_ic1_tc15_levant", "t_final": 20.0, "budget": 64,
           "batch": 4, "search": {"fault": {"k": {"low": [0.0] * 5, "high": [0.3] * 5}}}}
FALSIFY_CANDIDATES = [
    (("budget",), True, "budget"), (("budget",), 1.5, "budget"), (("batch",), True, "batch"),
    (("gradient", "cost"), True, "gradient.cost"), (("gradient", "share"), "half", "share"),
    (("objective", "kind"), "worst", "objective.kind"),
    (("objective", "temperature"), True, "objective.temperature"),
    (("search", "fault", "k", "high", 0), 1.0, "search.fault"),
    (("search", "fault", "k", "low", 0), True, "search.fault.k.low"),
    (("search", "disturbance", "phaze"), {"low": [0.0] * 5, "high": [1.0] * 5},
     "search.disturbance.phaze"),
    (("search", "initial", "eta0"), {"low": [0.0] * 5, "high": [0, 0, 0, 1.6, 0]},
     "search.initial.eta0[3]"),
    (("cmaes", "sigma"), True, "cmaes.sigma"), (("seed",), True, "seed"),
]

TUNE = {"name": "t", "base": "case1_ic1_tc15", "t_final": 2.0, "train": 2, "held_out": 2,
        "steps": 2, "sample": {"initial": {"kind": "box", "half_width": [0.1] * 5}}}
TUNE_CANDIDATES = [
    (("steps",), True, "steps"), (("steps",), 2.5, "steps"), (("train",), True, "train"),
    (("learning_rate",), True, "learning_rate"), (("cost", "energy"), True, "cost.energy"),
    (("cost", "energy"), -1.0, "cost.energy"), (("tune",), ["[/red]"], "[/red]"),
    (("tune",), "C1", "tune"), (("sample", "fault", "k", "high"), [1.0] * 5, "sample.fault"),
    (("held_out",), "8", "held_out"),
]


@pytest.mark.parametrize("kind,case", [("compare", c) for c in COMPARE_CANDIDATES]
                         + [("falsify", c) for c in FALSIFY_CANDIDATES]
                         + [("tune", c) for c in TUNE_CANDIDATES],
                         ids=lambda c: c if isinstance(c, str) else ".".join(map(str, c[0])))
def test_one_invalid_value_in_a_study_file_is_refused_naming_it(kind, case):
    from ptauv.compare import compare_from_dict
    from ptauv.falsify import falsify_from_dict
    from ptauv.sweep import SweepError
    from ptauv.tune import tune_from_dict

    load, raw = {"compare": (compare_from_dict, COMPARE), "falsify": (falsify_from_dict, FALSIFY),
                 "tune": (tune_from_dict, TUNE)}[kind]
    path, value, fragment = case
    data = copy.deepcopy(raw)
    _set(data, path, value)
    with pytest.raises(SweepError) as info:  # CompareError, FalsifyError, TuneError
        load(data, f"hypothesis-{kind}.toml")
    assert fragment in str(info.value), (path, value, str(info.value))


def test_the_study_bases_are_valid():
    from ptauv.compare import compare_from_dict
    from ptauv.falsify import falsify_from_dict
    from ptauv.tune import tune_from_dict

    compare_from_dict(copy.deepcopy(COMPARE))
    falsify_from_dict(copy.deepcopy(FALSIFY))
    tune_from_dict(copy.deepcopy(TUNE))
