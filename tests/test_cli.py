"""The command-line interface end to end on short horizons."""

import json

import pytest
from _metrics_entry import check_entry
from typer.testing import CliRunner

from ptauv.cli import app

runner = CliRunner()


def test_help_everywhere():
    for args in ([], ["run"], ["reproduce"], ["scenarios"], ["show"], ["sweep"], ["compare"],
                 ["thrusters"], ["falsify"], ["tune"], ["blocks"]):
        r = runner.invoke(app, args + ["--help"])
        assert r.exit_code == 0, r.output
        assert "Usage" in r.output


def test_scenarios_and_show():
    r = runner.invoke(app, ["scenarios"])
    assert r.exit_code == 0 and "case1_ic2_tc20_noaux" in r.output
    r = runner.invoke(app, ["show", "case1_ic1_tc15"])
    assert r.exit_code == 0 and "[controller]" in r.output and "T_s = 10.0" in r.output
    r = runner.invoke(app, ["show", "no_such_preset"])
    assert r.exit_code == 2 and "no scenario file or preset" in r.output


@pytest.mark.slow
def test_show_prints_valid_toml_that_runs(tmp_path):
    import tomllib

    r = runner.invoke(app, ["show", "case2_ic1_tc15_paperlaw"])
    assert r.exit_code == 0
    data = tomllib.loads(r.output)  # long descriptions must not be wrapped
    assert data["controller"]["law"] == "paper"
    p = tmp_path / "s.toml"
    p.write_text(r.output)
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o"), "--t-final", "1"])
    assert r.exit_code == 0, r.output


@pytest.mark.slow
def test_run_end_to_end(tmp_path):
    out = tmp_path / "o"
    r = runner.invoke(app, ["run", "case1_ic1_tc15", "--out", str(out), "--t-final", "3"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["case"] == "custom" and len(doc["runs"]) == 1
    check_entry(doc["runs"][0])
    assert (out / "results" / "case1_ic1_tc15.nc").is_file()
    assert (out / "figures" / "case1_ic1_tc15_errors.png").is_file()


def test_run_rejects_bad_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[simulation]\ndt = -1\n')
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2
    assert "simulation.dt" in r.output


def test_unknown_case():
    r = runner.invoke(app, ["reproduce", "case9"])
    assert r.exit_code == 2


@pytest.mark.slow
def test_messages_say_what_was_written_and_what_ran(tmp_path):
    """--figures none does not claim figures; a run that never settles says so (not "None");
    a file that changes its base's blocks without a description of its own is labelled by the
    blocks that ran (the base's description describes the base)."""
    f = tmp_path / "pd.toml"
    f.write_text('name = "pd_ptsmo"\nbase = "case1_ic1_tc15"\n[controller]\nkind = "pd"\n'
                 '[observer]\nkind = "ptsmo"\n[simulation]\nt_final = 0.5\n')
    out = tmp_path / "o"
    r = runner.invoke(app, ["run", str(f), "--out", str(out), "--figures", "none"])
    assert r.exit_code == 0, r.output
    assert "figures/" not in r.output and not (out / "figures").exists()
    assert "never settles" in r.output and "None" not in r.output
    m = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert m["description"] == "pd controller, ptsmo observer"
    assert "sliding" not in m["description"]
    r = runner.invoke(app, ["run", str(f), "--out", str(tmp_path / "p"), "--figures", "png"])
    assert r.exit_code == 0 and (tmp_path / "p" / "figures").is_dir()


def test_blocks_lists_every_kind_with_its_parameters():
    r = runner.invoke(app, ["blocks"])
    assert r.exit_code == 0, r.output
    for kind in ("controller:", "observer:", "aux:", "sensor:", "reference:", "disturbance:"):
        assert kind in r.output
    assert "C1 = 1.0 [1/s]" in r.output and "[tune]" in r.output
    assert "onset" not in runner.invoke(app, ["blocks", "observer"]).output
    r = runner.invoke(app, ["blocks", "vehicles"])
    assert r.exit_code == 2 and "unknown block kind" in r.output
