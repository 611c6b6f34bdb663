"""One registry per kind: a controller defined in this file, registered here, runs through a TOML
scenario and through a sweep grid on a 2-worker LocalCluster with no other change (the workers
load this file as a plugin)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from jax import Array

import ptauv
from ptauv import Controller, Logged, registry
from ptauv.blocks import param, pytree_block
from ptauv.model.plant import body_command
from ptauv.scenario import ScenarioError, load_scenario

HERE = Path(__file__).resolve()


@ptauv.register("controller", "test_mini_pd")
@pytree_block
class MiniPD(Controller):
    """a_des = η̈_d − kd η̇_e − kp η_e (a PD written as a third-party block)."""

    kp: Any = param((2.0,) * 5, units="1/s²", doc="proportional gain", ge=0)
    kd: Any = param((3.0,) * 5, units="1/s", doc="derivative gain", ge=0)

    logged: ClassVar[dict[str, Logged]] = {
        "a_fb": Logged("feedback acceleration", "m/s², m/s², m/s², rad/s², rad/s²")}

    def init_state(self, sig: Any, vehicle: Any) -> tuple[()]:
        return ()

    def command(self, state: Any, sig: Any, vehicle: Any, F_r: Array) -> tuple[Array, dict]:
        a_fb = -self.kd * sig.deta_e - self.kp * sig.eta_e
        return body_command(vehicle, sig.tr, sig.nu, sig.ddeta_d + a_fb, F_r), {"a_fb": a_fb}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()


def _scenario_file(tmp_path: Path) -> Path:
    p = tmp_path / "mini.toml"
    p.write_text(textwrap.dedent(f"""
        name = "mini"
        base = "case1_ic1_tc15"
        plugins = ["{HERE.as_posix()}"]
        [simulation]
        t_final = 3.0
        [controller]
        kind = "test_mini_pd"
        kp = [4.0, 4.0, 4.0, 4.0, 4.0]
        [observer]
        kind = "ptsmo"
        """))
    return p


def test_registered_block_appears_in_every_choice():
    assert "test_mini_pd" in registry.names("controller")
    assert registry.get("controller", "test_mini_pd") is MiniPD
    assert MiniPD.kind == "test_mini_pd"
    for kind in registry.KINDS:
        assert registry.names(kind), kind
    with pytest.raises(registry.RegistryError, match="registered controllers are"):
        registry.get("controller", "nope")


def test_taken_name_is_refused():
    with pytest.raises(registry.RegistryError, match="already registered"):
        @registry.register("controller", "smc")
        class Other(Controller):  # noqa: F841
            pass


@pytest.mark.slow
def test_plugin_controller_through_a_scenario_file(tmp_path):
    from ptauv.runner import run_spec

    spec = load_scenario(_scenario_file(tmp_path))
    assert isinstance(spec.controller, MiniPD)
    np.testing.assert_allclose(spec.controller.kp, 4.0)
    np.testing.assert_allclose(spec.controller.kd, 3.0)  # the block's default
    r = run_spec(spec)
    assert r.metrics["controller"] == "test_mini_pd"
    assert r.metrics["bound_s"] is None and r.metrics["settled_within_bound"] is None
    assert r.ds["a_fb"].attrs["long_name"] == "feedback acceleration"
    # its fields are validated with the file's path and the declared range
    bad = _scenario_file(tmp_path).read_text().replace("kp = [4.0,", "kp = [-1.0,")
    (tmp_path / "bad.toml").write_text(bad)
    with pytest.raises(ScenarioError, match=r"controller\.kp\.0 = -1\.0.*greater than or equal"):
        load_scenario(tmp_path / "bad.toml")
    # show prints it back, and the printed file loads to the same scenario
    (tmp_path / "shown.toml").write_text(spec.to_toml())
    again = load_scenario(tmp_path / "shown.toml")
    assert again.scenario.to_dict() == spec.scenario.to_dict()


def test_plugin_controller_through_the_cli(tmp_path):
    from typer.testing import CliRunner

    from ptauv.cli import app

    out = tmp_path / "o"
    r = CliRunner().invoke(app, ["run", str(_scenario_file(tmp_path)), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "no bound" in r.output
    assert (out / "metrics.json").is_file()


@pytest.mark.slow
def test_plugin_controller_through_a_sweep_grid_on_two_workers(tmp_path, monkeypatch):
    from helpers import imported, plant_markers

    from ptauv.sweep import load_sweep, run_sweep

    # run from a folder holding stdlib-named modules: the LocalCluster's worker processes (the
    # library API's run_sweep) import none of them (reliability issue III, item 1)
    folder, markers = tmp_path / "archive", tmp_path / "markers"
    folder.mkdir()
    plant_markers(folder, markers)
    monkeypatch.chdir(folder)

    p = tmp_path / "grid.toml"
    p.write_text(textwrap.dedent(f"""
        name = "grid"
        base = "case1_ic1_tc15"
        plugins = ["{HERE.as_posix()}"]
        runs = 2
        chunk_size = 2
        t_final = 2.0
        [sample.initial]
        kind = "box"
        half_width = [0.1, 0.1, 0.0, 0.0, 0.0]
        [grid]
        controller = ["smc", "test_mini_pd"]
        observer = ["ptsmo"]
        """))
    sw = load_sweep(p)
    table = run_sweep(sw, tmp_path / "out", workers=2, progress=False, log=lambda s: None)
    assert list(table["controller"]) == ["smc", "smc", "test_mini_pd", "test_mini_pd"]
    mini = table[table.controller == "test_mini_pd"]
    assert mini["bound_s"].isna().all() and mini["within_bound"].isna().all()
    assert (table[table.controller == "smc"]["bound_s"] == 15.0).all()
    assert "no bound" in (tmp_path / "out" / "summary.md").read_text()
    inproc = run_sweep(load_sweep(p), tmp_path / "in", workers=0, progress=False,
                       log=lambda s: None)
    np.testing.assert_array_equal(inproc["settling_overall_s"], table["settling_overall_s"])
    assert imported(markers) == []


def test_entry_point_plugins_are_loaded(monkeypatch):
    """Installed packages' entry points load with no consent (installing them was it)."""
    loaded = []

    class EP:
        name, value = "demo", "demo_module"

        def load(self):
            loaded.append(True)

    monkeypatch.setattr(registry, "_entry_points_loaded", False)
    monkeypatch.setattr(registry.importlib.metadata, "entry_points",
                        lambda group: [EP()] if group == registry.ENTRY_POINT_GROUP else [])
    registry.names("controller")
    assert loaded == [True]


def test_unknown_plugin_is_a_clear_error(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('plugins = ["no_such_plugin_module"]\n')
    with pytest.raises(ScenarioError, match="cannot import module 'no_such_plugin_module'"):
        load_scenario(p, allow_plugins=True)
    p.write_text('plugins = ["missing.py"]\n')
    with pytest.raises(ScenarioError, match="no plugin file 'missing.py'"):
        load_scenario(p)
