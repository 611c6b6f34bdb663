"""Extending ptauv, as a new maintainer would: a toy controller (a saturated PD with its own gain
names) is one file in-tree (found without editing an ``__init__``) and one file as a plugin, and
the plugin is tunable with no edit inside ptauv; a new sensor channel and auxiliary system are
one class each; ``register`` refuses what is not a block and registers nothing then."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

import ptauv
from ptauv import registry
from ptauv.blocks import param, pytree_block
from ptauv.cli import app

PLUGIN = Path(__file__).parent / "data" / "plugins" / "sat_pd.py"


def _python(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


@pytest.mark.slow
def test_an_in_tree_controller_is_one_file(tmp_path):
    """The same file dropped into the controllers folder (here: a folder added to that
    package's path, as a file in src/ptauv/control/controllers/ would be) is found by the
    registry: usable from a scenario file and listed by ``ptauv blocks``, no other edit."""
    folder = tmp_path / "controllers"
    folder.mkdir()
    shutil.copy(PLUGIN, folder / "sat_pd.py")
    out = _python(f"""
        import ptauv, ptauv.control.controllers as pkg
        pkg.__path__.append({str(folder)!r})
        from ptauv import registry
        from ptauv.scenario import parse_scenario
        from ptauv.catalog import describe
        spec = parse_scenario({{"base": "case1_ic1_tc15", "controller": {{"kind": "sat_pd"}},
                               "observer": {{"kind": "ndo"}}, "simulation": {{"t_final": 0.5}}}})
        res = ptauv.run(spec.scenario, spec.config)
        listed = "sat_pd" in describe("controller")
        print(type(spec.controller).__name__, int(res.fail_code), listed)
        """)
    assert out == "SaturatedPD 0 True"


def _tuning_files(tmp_path: Path) -> Path:
    (tmp_path / "base.toml").write_text(textwrap.dedent(f"""\
        name = "satpd"
        base = "case1_ic1_tc15"
        plugins = ["{PLUGIN.as_posix()}"]
        [controller]
        kind = "sat_pd"
        [observer]
        kind = "ndo"
        """))
    f = tmp_path / "tune.toml"
    f.write_text(textwrap.dedent("""\
        name = "satpd_tune"
        base = "base.toml"
        t_final = 2.0
        log_interval = 0.05
        train = 2
        held_out = 2
        steps = 3
        learning_rate = 0.2
        [sample.initial]
        kind = "box"
        half_width = [0.2, 0.2, 0.05, 0.05, 0.05]
        """))
    return f


@pytest.mark.slow
def test_a_plugin_controller_is_tunable_and_nothing_global_changes(tmp_path):
    import matplotlib

    matplotlib.use("svg")
    f = _tuning_files(tmp_path)
    r = CliRunner().invoke(app, ["tune", str(f), "--out", str(tmp_path / "out"),
                                 "--allow-plugins"])
    assert r.exit_code == 0, r.output
    assert matplotlib.get_backend().lower() == "svg"  # the figure is drawn without pyplot
    s = json.loads((tmp_path / "out" / "tune.json").read_text())
    assert s["controller"] == "sat_pd"
    assert s["tuned"] == ["k_p", "k_d", "observer.k1"]  # the plugin's own declarations
    g = s["gains_tuned"]
    assert g["k_p"] > 0 and g["k_d"] > 0 and g["k_p"] != 2.0
    preset = (tmp_path / "out" / "preset.toml").read_text()
    assert 'kind = "sat_pd"' in preset and f"k_p = {g['k_p']!r}" in preset
    assert (tmp_path / "out" / "figures" / "cost.png").is_file()


def test_register_refuses_what_is_not_a_block_and_registers_nothing():
    before = registry.names("controller")
    with pytest.raises(registry.RegistryError, match="not a block: apply"):
        @registry.register("controller", "undecorated")
        class Undecorated(ptauv.Controller):  # noqa: F841  (@pytree_block missing)
            pass
    with pytest.raises(registry.RegistryError, match="derives from"):
        @registry.register("controller", "not_a_controller")
        @pytree_block
        class NotAController:  # noqa: F841
            k: Any = param(1.0)
    with pytest.raises(registry.RegistryError, match="identifier"):
        registry.register("controller", "bad name")
    assert registry.names("controller") == before


@pytest.mark.slow
def test_a_sensor_channel_and_an_aux_system_are_one_class_each():
    """A compass channel (ψ, disabled by default: the attitude channel measures ψ already) and
    an auxiliary system are registered like any block; files see the channel's keys, and two
    enabled channels measuring ψ are refused."""
    out = _python("""
        import jax.numpy as jnp
        import ptauv
        from typing import Any
        from ptauv.blocks import option, param, pytree_block
        from ptauv.model.sensors import SensorChannel
        from ptauv.control.base import AuxSystem
        from ptauv.scenario import parse_scenario, ScenarioError

        @ptauv.register("sensor", "compass")
        @pytree_block
        class Compass(SensorChannel):
            measures = ("psi",)
            key = 5
            enabled: bool = option(False)
            rate: Any = param(10.0, units="Hz", gt=0)
            sigma: Any = param(0.01, units="rad", ge=0)
            bias: Any = param(0.0, units="rad")

        @ptauv.register("aux", "leaky")
        @pytree_block
        class Leaky(AuxSystem):
            uses_deficit = True
            @staticmethod
            def rate(chi, s, a, k_chi, chi0, pt_chi):
                return -k_chi * chi + a
            @staticmethod
            def surface(s, chi):
                return s - chi
            @staticmethod
            def terms(chi, pt, k_chi):
                return (k_chi * chi,)

        base = {"base": "case1_ic1_tc15_levant", "simulation": {"t_final": 0.5}}
        spec = parse_scenario({**base, "sensors": {"attitude_sigma": [0.0, 0.0],
                                                   "compass_rate": 20.0}})
        print("compass_enabled" in spec.to_dict()["sensors"])
        try:
            parse_scenario({**base, "sensors": {"compass_enabled": True}})
        except ScenarioError as exc:
            print("refused" if "compass_enabled" in str(exc) else str(exc))
        on = parse_scenario({**base, "sensors": {"compass_enabled": True,
                                                 "attitude_enabled": False}})
        print(float(on.scenario.sensors.sigma()[4]), float(on.scenario.sensors.sigma()[3]))
        leaky = parse_scenario({**base, "controller": {"aux": "leaky"}})
        print(int(ptauv.run(leaky.scenario, leaky.config).fail_code))
        """)
    assert out.splitlines() == ["True", "refused", "0.01 0.0", "0"]
