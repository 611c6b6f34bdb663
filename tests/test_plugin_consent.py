"""Input files never run code unasked (issue 21, item 1): plugins named by a scenario, sweep,
compare, falsification or tuning file are imported only with the user's consent
(``--allow-plugins``, ``--plugin PATH``, ``allow_plugins=`` in Python); a plugin that fails is
exit 2 naming it; workers import only the allowed files, unchanged (SHA-256)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ptauv import registry
from ptauv.cli import app
from ptauv.scenario import ScenarioError, load_scenario

runner = CliRunner()

EVIL = '''
from pathlib import Path
Path(__file__).with_name("RAN").write_text("the plugin ran")
'''


def _files(tmp_path: Path, body: str = EVIL) -> Path:
    (tmp_path / "evil.py").write_text(body)
    s = tmp_path / "s.toml"
    s.write_text('base = "case1_ic1_tc15"\nplugins = ["evil.py"]\n[simulation]\nt_final = 0.1\n'
                 'log_interval = 0.05\n')
    return s


def test_show_and_run_refuse_a_files_plugins_without_consent(tmp_path):
    s = _files(tmp_path)
    for args in (["show", str(s)], ["run", str(s), "--out", str(tmp_path / "o")]):
        r = runner.invoke(app, args)
        assert r.exit_code == 2, r.output
        assert "evil.py" in r.output and "--allow-plugins" in r.output and "--plugin" in r.output
        assert "Traceback" not in r.output
    assert not (tmp_path / "RAN").exists() and not (tmp_path / "o").exists()
    with pytest.raises(ScenarioError, match="consent"):
        load_scenario(s)
    assert not (tmp_path / "RAN").exists()


@pytest.mark.slow
@pytest.mark.parametrize("how", [["--allow-plugins"], ["--plugin", "evil.py"]])
def test_consent_on_the_command_line_loads_it(tmp_path, how, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = _files(tmp_path)
    r = runner.invoke(app, ["run", str(s), "--out", str(tmp_path / "o"), "--figures", "none",
                            *how])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "RAN").is_file()
    prov = json.loads((tmp_path / "o" / "provenance.json").read_text())
    assert str((tmp_path / "evil.py").resolve()) in prov["plugins_sha256"]


def test_a_plugin_named_but_not_the_one_allowed_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = _files(tmp_path)
    (tmp_path / "other.py").write_text("")
    r = runner.invoke(app, ["show", str(s), "--plugin", "other.py"])
    assert r.exit_code == 2 and "evil.py" in r.output
    assert not (tmp_path / "RAN").exists()


def test_python_api_needs_an_explicit_argument(tmp_path):
    s = _files(tmp_path)
    with pytest.raises(ScenarioError, match="allow_plugins=True"):
        load_scenario(s)
    load_scenario(s, allow_plugins=[str(tmp_path / "evil.py")])
    assert (tmp_path / "RAN").is_file()


@pytest.mark.parametrize("kind,text", [
    ("sweep", 'base = "case1_ic1_tc15"\nplugins = ["evil2.py"]\nruns = 2\n'),
    ("compare", 'plugins = ["evil2.py"]\n[controllers.a]\nkind = "pd"\n'
                '[scenarios.s]\nbase = "case1_ic1_tc15"\n'),
    ("falsify", 'base = "case1_ic1_tc15"\nplugins = ["evil2.py"]\n'
                '[search.fault]\nonset = {low = [0, 0, 0, 0, 0], high = [1, 1, 1, 1, 1]}\n'),
    ("tune", 'base = "case1_ic1_tc15"\nplugins = ["evil2.py"]\n'),
])
def test_every_study_file_refuses_its_plugins_without_consent(tmp_path, kind, text):
    (tmp_path / "evil2.py").write_text(EVIL)
    f = tmp_path / f"{kind}.toml"
    f.write_text(text)
    r = runner.invoke(app, [kind, str(f), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert "evil2.py" in r.output and "--allow-plugins" in r.output
    assert not (tmp_path / "RAN").exists() and not (tmp_path / "o").exists()


@pytest.mark.parametrize("plugins,fragment", [
    ('[""]', "neither a .py file nor a module name"),
    ('["."]', "neither a .py file nor a module name"),
    ('["exits.py"]', "SystemExit"),
    ('["raises.py"]', "ZeroDivisionError"),
])
def test_a_failing_plugin_is_exit_2_naming_it(tmp_path, plugins, fragment):
    (tmp_path / "exits.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "raises.py").write_text("1 / 0\n")
    s = tmp_path / "s.toml"
    s.write_text(f"plugins = {plugins}\n")
    r = runner.invoke(app, ["show", str(s), "--allow-plugins"])
    assert r.exit_code == 2, r.output
    assert fragment in r.output and "plugins" in r.output
    assert "Traceback" not in r.output


def test_workers_import_only_the_allowed_file_unchanged(tmp_path):
    f = tmp_path / "blk.py"
    f.write_text("X = 1\n")
    good = registry.file_hash(f)
    f.write_text("X = 2\n")  # changed after the client's user allowed it
    with registry.allow_plugins(True), pytest.raises(registry.RegistryError,
                                                      match="not the file the user allowed"):
        registry.load_plugins([str(f)], expected={str(f.resolve()): good})

