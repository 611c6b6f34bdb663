"""``ptauv reproduce all`` at the paper's horizon (100 s), through the command line: the
paper's claims for Case 1 and Case 2 and everything the command writes, in one run (marked
slow: about two minutes of one core).

One test, not four: the claims (formerly checked on the library's ``reproduce_case1`` /
``reproduce_case2``) and the command's outputs (formerly checked on 3–4 s runs) are checked on
the same run, so the suite compiles and runs each reproduction once (issue 23)."""

import json

import numpy as np
import pytest
from _metrics_entry import check_entry
from typer.testing import CliRunner

from ptauv.cli import app


def _case1_claims(doc, out):
    runs = {m["name"]: m for m in doc["runs"]}
    assert {"case1_ic1_tc15", "case1_ic1_tc15_levant", "case1_ic1_tc15_ptsmo"} <= set(runs)
    assert {m["observer"] for m in doc["runs"]} >= {"paper (oracle)", "levant", "ptsmo"}
    for name, m in runs.items():
        check_entry(m)
        assert m["t_final"] == 100.0 and m["dt"] == 1e-3
        assert m["settled_within_bound"], name  # every run settles inside its T_c
        tau_max = np.array(m["tau_max"])
        assert np.all(np.array(m["max_abs_tau_applied"]) <= tau_max * (1 + 1e-12)), name
    for ic in ("ic1", "ic2"):
        assert (runs[f"case1_{ic}_tc20"]["settling_time_overall_s"]
                >= runs[f"case1_{ic}_tc15"]["settling_time_overall_s"])
        # the paper's auxiliary system changes nothing (SPEC 7): same peaks with and without
        np.testing.assert_allclose(runs[f"case1_{ic}_tc15"]["max_abs_tau_commanded"],
                                   runs[f"case1_{ic}_tc15_noaux"]["max_abs_tau_commanded"])
    # the commanded sway force exceeds its 100 N limit several times over (SPEC section 10)
    assert 400 < runs["case1_ic1_tc15"]["max_abs_tau_commanded"][1] < 700
    assert 1500 < runs["case1_ic2_tc15"]["max_abs_tau_commanded"][1] < 3000
    assert max(runs["case1_ic1_tc15"]["observer_error_max_after_Tc0"]) < 1e-6
    assert max(runs["case1_ic1_tc15_levant"]["observer_error_max_after_Tc0"]) < 0.5
    assert max(runs["case1_ic1_tc15_ptsmo"]["observer_error_max_after_Tc0"]) < 0.5
    report = (out / "report.md").read_text()
    assert "**Does not reproduce.**" in report  # claim 3, stated honestly
    assert "Comparison with the paper's claims" in report and "oracle" in report
    assert "path3d_case1.png" in report
    for n in range(4, 10):
        assert list((out / "figures").glob(f"fig{n}_*.png")), n
        assert list((out / "figures").glob(f"fig{n}_*.svg")), n
    assert (out / "figures" / "path3d_case1.png").is_file()
    assert (out / "results" / "case1_ic2_tc20_noaux.csv").is_file()


def _case2_claims(doc, out):
    runs = {m["name"]: m for m in doc["runs"]}
    for m in runs.values():
        check_entry(m)
        assert len(m["chattering_index"]["first_5s"]) == 5
        assert m["residual_bound_theorem4"]["paper_value"] == 0.038
        assert np.all(np.array(m["max_abs_tau_applied"]) <= np.array(m["tau_max"]) * (1 + 1e-12))
    std = runs["case2_ic1_tc15"]
    assert std["bound_s"] == pytest.approx(15.0) and std["settled_within_bound"]
    assert runs["case2_ic2_tc15"]["settled_within_bound"]
    assert (runs["case2_ic1_tc20"]["settling_time_overall_s"]
            >= std["settling_time_overall_s"])
    rb = std["residual_bound_theorem4"]
    assert rb["V2_bound"] == pytest.approx(2.774, abs=5e-4)
    assert rb["measured_eta_e_norm_max_after_bound"] < rb["eta_e_norm_bound"]
    paper = runs["case2_ic1_tc15_paperlaw"]
    # the eq 45 law leaves a residual attitude error of a few mrad (SPEC section 10)
    assert 1e-3 < max(paper["final_abs_error"][3:]) < 2e-2
    assert max(std["final_abs_error"]) < 1e-3
    assert "reference_case1" in doc
    for n in range(10, 14):
        assert list((out / "figures").glob(f"fig{n}_*.png")), n
    assert (out / "figures" / "path3d_case2.png").is_file()
    assert "exactly as printed" in (out / "report.md").read_text()


@pytest.mark.slow
def test_reproduce_all_at_the_papers_horizon(tmp_path):
    out = tmp_path / "all"
    r = CliRunner().invoke(app, ["reproduce", "all", "--out", str(out), "--no-progress"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["case"] == "all" and set(doc["cases"]) == {"case1", "case2"}
    c1 = json.loads((out / "case1" / "metrics.json").read_text())
    c2 = json.loads((out / "case2" / "metrics.json").read_text())
    assert doc["cases"]["case1"] == c1 and doc["cases"]["case2"] == c2  # one source of truth
    _case1_claims(c1, out / "case1")
    _case2_claims(c2, out / "case2")
    report = (out / "report.md").read_text()
    assert "Case 1" in report and "Case 2" in report and "case2/figures/" in report
    for m in c1["runs"] + c2["runs"]:  # the printed table lists every run that was written
        assert m["name"] in r.output
