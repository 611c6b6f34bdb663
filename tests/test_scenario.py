"""Scenario files: presets, inheritance, round trip, and messages for malformed input."""

import textwrap

import numpy as np
import pytest

from ptauv.scenario import ScenarioError, load_scenario, parse_scenario, preset_names

CASE1 = ["case1_ic1_tc15", "case1_ic2_tc15", "case1_ic1_tc20", "case1_ic2_tc20",
         "case1_ic1_tc15_noaux", "case1_ic2_tc15_noaux", "case1_ic1_tc20_noaux",
         "case1_ic2_tc20_noaux"]


def test_every_case1_run_has_a_preset():
    names = preset_names()
    assert set(CASE1) <= set(names)
    for n in names:
        sf = load_scenario(n)
        assert sf.name == n
        scn, cfg = sf.build()
        # the paper's presets run its 100 s; the BlueROV2 presets 60 s (docs/bluerov2.md)
        assert cfg.dt == 1e-3 and cfg.t_final == (60.0 if n.startswith("bluerov2") else 100.0)


def test_preset_values():
    scn, _ = load_scenario("case1_ic2_tc20_noaux").build()
    np.testing.assert_allclose(scn.eta0, [1.6, 0.7, -0.01, np.pi / 6, np.pi / 6])
    assert scn.controller.aux == "none"
    assert scn.controller.T_s == pytest.approx(40 / 3)
    assert scn.controller.T_f == pytest.approx(20 / 3)
    np.testing.assert_allclose(scn.actuator.fault.k, [0.2, 0.1, 0, 0.2, 0.2])
    assert load_scenario("case1_ic1_tc15").bound_s() == 15.0


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_show_round_trip(tmp_path):
    sf = load_scenario("case1_ic1_tc20")
    p = _write(tmp_path, sf.to_toml())
    again = load_scenario(p)
    a, _ = sf.build()
    b, _ = again.build()
    assert a.to_dict() == b.to_dict()


def test_base_file_and_kind_replacement(tmp_path):
    _write(tmp_path, """
        name = "parent"
        base = "case1_ic1_tc15"
        [simulation]
        t_final = 10.0
        """, "parent.toml")
    p = _write(tmp_path, """
        name = "child"
        base = "parent.toml"
        [observer]
        kind = "ptsmo"
        L_o = 30.0
        [reference]
        kind = "circle"
        radius = 3.0
        """)
    sf = load_scenario(p)
    scn, cfg = sf.build()
    assert cfg.t_final == 10.0 and scn.observer.L_o == 30.0 and scn.reference.radius == 3.0
    assert sf.controller.kind == "smc"


@pytest.mark.parametrize("body,fragments", [
    ("[simulation]\ndt = -0.001\n", ["simulation.dt", "-0.001", "greater than 0"]),
    ("[actuator.fault]\nk = [0.2, 1.0, 0, 0, 0]\n", ["actuator.fault.k.1", "1.0", "less than 1"]),
    ("[actuator]\ntau_max = [50, 100, -1, 50, 50]\n", ["actuator.tau_max.2", "greater than 0"]),
    ("[actuator.fault]\nk = [0.2, 0.1]\n", ["actuator.fault.k", "5 values, one per DOF"]),
    ("[controller]\nT_s = 0\n", ["controller.T_s", "greater than 0"]),
    ("[controller]\np2 = 1.5\n", ["controller.p2", "less than 1"]),
    ("[controller]\naux = \"magic\"\n", ["controller.aux", "magic", "paper"]),
    ("[observer]\nkind = \"kalman\"\n", ["observer", "kalman"]),
    ("[simulation]\ndtt = 0.01\n", ["simulation.dtt", "unknown key"]),
    ("colour = \"red\"\n", ["colour", "unknown key"]),
    ("[vehicle]\nm = \"heavy\"\n", ["vehicle.m", "heavy"]),
    ("[initial]\neta0 = [0, 0, 0, 2.0, 0]\n", ["eta0[3]", "π/2"]),
    ("[vehicle]\nm = -5.0\n", ["vehicle.m", "-5.0", "m > 0"]),
    ("[simulation]\nlog_interval = 0.0015\n", ["simulation.log_interval", "multiple of dt"]),
])
def test_malformed_files_name_the_field(tmp_path, body, fragments):
    p = _write(tmp_path, 'name = "bad"\nbase = "case1_ic1_tc15"\n' + body)
    with pytest.raises(ScenarioError) as info:
        load_scenario(p).build()
    msg = str(info.value)
    for frag in fragments:
        assert frag in msg, (frag, msg)


def test_not_toml_and_missing(tmp_path):
    p = _write(tmp_path, "this is = = not toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(p)
    with pytest.raises(ScenarioError, match="no scenario file or preset"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ScenarioError, match="neither a preset"):
        parse_scenario({"base": "nope"})


def test_base_cycle(tmp_path):
    _write(tmp_path, 'base = "b.toml"\n', "a.toml")
    _write(tmp_path, 'base = "a.toml"\n', "b.toml")
    with pytest.raises(ScenarioError, match="cycle"):
        load_scenario(tmp_path / "a.toml")


def test_T_c_rescales_split():
    sf = parse_scenario({"controller": {"T_c": 30.0}})
    c = sf.controller
    assert c.T_s == pytest.approx(20.0) and c.T_f == pytest.approx(10.0)
    assert sf.bound_s() == pytest.approx(30.0)
