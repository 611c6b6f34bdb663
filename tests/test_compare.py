"""``ptauv compare``: every row, rows equal single runs, resume, invalid files."""

import json
import textwrap

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from ptauv.cli import app
from ptauv.compare import CompareError, load_compare, run_compare
from ptauv.runner import run_spec
from ptauv.scenario import load_scenario

runner = CliRunner()
DOFS = ("x", "y", "z", "theta", "psi")

SMALL = """
name = "small"
seed = 3
chunk_size = 2
t_final = 2.0
log_interval = 0.05

[common.observer]
kind = "levant"

[controllers.pt_smc]
from = "case1_ic1_tc15"
[controllers.pd]
from = "case1_ic1_pd"
[controllers.pd_slow]
kind = "pd"
kp = [4.0, 4.0, 4.0, 4.0, 4.0]
kd = [4.0, 4.0, 4.0, 4.0, 4.0]

[scenarios.ic1]
base = "case1_ic1_tc15"

[scenarios.faults]
base = "case1_ic1_tc15"
description = "heavy faults from 1 s"
[scenarios.faults.actuator.fault]
k = [0.5, 0.5, 0.0, 0.2, 0.2]
onset = [1.0, 1.0, 1.0, 1.0, 1.0]

[scenarios.mc]
base = "case1_ic1_tc15"
runs = 3
[scenarios.mc.sample.initial]
kind = "box"
half_width = [0.2, 0.2, 0.05, 0.05, 0.05]
"""


def _file(tmp_path, text=SMALL, name="cmp.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("compare")
    cmp = load_compare(_file(tmp))
    table = run_compare(cmp, tmp / "out", workers=0, progress=False, log=lambda s: None)
    return cmp, tmp, table


@pytest.mark.slow
def test_every_row_and_output(small):
    cmp, tmp, table = small
    out = tmp / "out"
    assert len(table) == 3 * (1 + 1 + 3)
    agg = pd.read_csv(out / "table.csv")
    assert len(agg) == 9
    assert set(zip(agg["scenario"], agg["controller"])) == {
        (s, c) for s in ("ic1", "faults", "mc") for c in ("pt_smc", "pd", "pd_slow")}
    assert (agg.loc[agg["scenario"] == "mc", "runs"] == 3).all()
    assert agg.loc[agg["controller"] == "pd", "bound_s"].isna().all()
    assert (agg.loc[agg["controller"] == "pt_smc", "bound_s"] == 15.0).all()
    md = (out / "table.md").read_text()
    assert md.count("\n| ") >= 9 and "no bound" in md
    report = (out / "report.md").read_text()
    assert "## Ranking per metric" in report and "### pd_slow (`pd`)" in report
    for name in ("errors_ic1.png", "path3d_ic1.png", "path3d_faults.png",
                 "metric_iae_position.png", "metric_control_energy_total.png"):
        assert (out / "figures" / name).is_file(), name
    assert not (out / "figures" / "path3d_mc.png").exists()  # Monte Carlo: no single path
    assert (out / "provenance.json").is_file()
    assert all(pd.read_parquet(out / "compare.parquet")["scenario"].notna())
    assert (table["observer"] == "levant").all()  # [common] reached every scenario


def _assert_row_equals(row, m):
    assert row["settling_overall_s"] == pytest.approx(
        np.nan if m["settling_time_overall_s"] is None else m["settling_time_overall_s"],
        abs=1e-12, nan_ok=True)
    np.testing.assert_allclose([row[f"settling_{d}_s"] for d in DOFS],
                               [np.nan if v is None else v for v in m["settling_time_s"]],
                               atol=1e-12)
    np.testing.assert_allclose([row[f"max_tau_c_{d}"] for d in DOFS],
                               m["max_abs_tau_commanded"], rtol=1e-9)
    np.testing.assert_allclose([row[f"final_err_{d}"] for d in DOFS], m["final_abs_error"],
                               rtol=1e-6, atol=1e-12)
    for key in ("iae_position", "itae_attitude", "control_energy_total",
                "total_variation_normalised", "peak_tau_c_normalised",
                "saturation_fraction_any"):
        assert row[key] == pytest.approx(m[key], rel=1e-9), key
    np.testing.assert_allclose([row[f"energy_{d}"] for d in DOFS], m["control_energy"],
                               rtol=1e-9)


@pytest.mark.slow
def test_rows_equal_single_runs(small, tmp_path):
    """A nominal row equals `ptauv run` of the scenario file compare wrote for it; a Monte
    Carlo row equals the run of its expanded scenario."""
    cmp, tmp, table = small
    idx = table.set_index(["scenario", "controller_label", "sample"])
    path = tmp / "out" / "scenarios" / "faults" / "pd.toml"
    r = runner.invoke(app, ["run", str(path), "--out", str(tmp_path / "o"), "--figures", "none"])
    assert r.exit_code == 0, r.output
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())["runs"][0]
    _assert_row_equals(idx.loc[("faults", "pd", 0)], m)
    for scen, ctrl, sample in [("ic1", "pt_smc", 0), ("mc", "pd_slow", 2), ("mc", "pt_smc", 1)]:
        res = run_spec(cmp.pair(scen, ctrl, sample), raise_on_failure=False)
        _assert_row_equals(idx.loc[(scen, ctrl, sample)], res.metrics)
    spec = load_scenario(tmp / "out" / "scenarios" / "ic1" / "pd_slow.toml")
    assert list(spec.controller.kp) == [4.0] * 5 and spec.observer.kind == "levant"


@pytest.mark.slow
def test_resume_and_refusals(small, tmp_path):
    cmp, tmp, table = small
    again = run_compare(cmp, tmp / "out", workers=0, progress=False, resume=True,
                        log=lambda s: None)  # every chunk is on disk: nothing re-runs
    pd.testing.assert_frame_equal(again, table)
    with pytest.raises(CompareError, match="--resume"):
        run_compare(cmp, tmp / "out", workers=0, progress=False, log=lambda s: None)
    other = load_compare(_file(tmp_path, SMALL.replace("seed = 3", "seed = 4")))
    with pytest.raises(CompareError, match="different comparison"):
        run_compare(other, tmp / "out", workers=0, progress=False, resume=True,
                    log=lambda s: None)


@pytest.mark.parametrize("patch,fragment,field", [
    ("seed = 3", "seed = -3", "seed"),
    ('from = "case1_ic1_pd"', 'from = "no_such_preset"', "controllers.pd.from"),
    ("kp = [4.0, 4.0, 4.0, 4.0, 4.0]", "kp = [4.0, -1.0, 4.0, 4.0, 4.0]",
     "controllers.pd_slow.kp"),  # the key as the file writes it
    ('kind = "pd"\n', 'kind = "nope"\n', "controllers.pd_slow.kind"),
    ("runs = 3", "runs = 0", "scenarios.mc.runs"),
    ("half_width = [0.2, 0.2, 0.05, 0.05, 0.05]", "half_width = [0.2, 0.2, 0.05, 1.6, 0.05]",
     "scenarios.mc.sample.initial.half_width"),
    ("k = [0.5, 0.5, 0.0, 0.2, 0.2]", "k = [1.5, 0.5, 0.0, 0.2, 0.2]", "actuator.fault.k"),
    ("[scenarios.ic1]", "[scenarios.ic1]\nbogus = 1", "bogus"),
    ('[controllers.pt_smc]\nfrom = "case1_ic1_tc15"', "[controllers.pt_smc]\nlam = 1",
     "controllers.pt_smc"),
    ("[scenarios.ic1]", "[scenarios.'bad name']\nbase = 'case1_ic1_tc15'\n[scenarios.ic1]",
     "scenarios.bad name"),
])
def test_invalid_compare_files_exit_2(tmp_path, patch, fragment, field):
    assert patch in SMALL
    p = _file(tmp_path, SMALL.replace(patch, fragment))
    r = runner.invoke(app, ["compare", str(p), "--out", str(tmp_path / "o"), "--workers", "0"])
    assert r.exit_code == 2, r.output
    assert field in r.output, r.output
    assert not (tmp_path / "o").exists()  # refused before anything is written


def test_example_compare_file_is_valid():
    from pathlib import Path

    cmp = load_compare(Path(__file__).parents[1] / "examples" / "compare_paper.toml")
    assert {s.label for s in cmp.scenarios} >= {"ic1", "ic2", "heavy_faults", "mc_ic1",
                                                 "mismatch"}
    assert cmp.scenario("mc_ic1").runs == 200
    for s in cmp.scenarios:
        for cell in s.sweep.cells:
            assert cell.spec.observer.kind == "levant"
            assert cell.spec.config.control_period == pytest.approx(0.02)
    heavy = cmp.pair("heavy_faults", cmp.controllers[0]).scenario.actuator.fault
    np.testing.assert_allclose(heavy.k[:2], [0.5, 0.5])
    np.testing.assert_allclose(heavy.tau_a, [6.0, 10.0, 10.0, 2.0, 2.0])
    np.testing.assert_allclose(heavy.onset, 10.0)
    assert cmp.pair("mismatch", cmp.controllers[0]).scenario.controller_model is not None


@pytest.mark.slow
def test_dask_localcluster_equals_inprocess(small, tmp_path, monkeypatch):
    """Several scenarios on one Dask client (a scattered dict payload once collided across
    scenarios and hung the third); run from a folder holding stdlib-named modules, which the
    cluster's worker imports none of (reliability issue III, item 1)."""
    from helpers import imported, plant_markers

    cmp, tmp, table = small
    folder, markers = tmp_path / "archive", tmp_path / "markers"
    folder.mkdir()
    plant_markers(folder, markers)
    monkeypatch.chdir(folder)
    t = run_compare(cmp, tmp_path / "d", workers=1, progress=False, figures=False,
                    log=lambda s: None)
    pd.testing.assert_frame_equal(t, table)
    assert imported(markers) == []
