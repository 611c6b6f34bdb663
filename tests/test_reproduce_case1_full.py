"""The full 100 s reproduction of Case 1 (marked slow: about a minute on two cores)."""

import json

import numpy as np
import pytest

from ptauv.reproduce import reproduce_case1


@pytest.mark.slow
def test_full_case1_reproduction(tmp_path):
    doc = reproduce_case1(tmp_path, progress=False, log=lambda s: None)
    assert json.loads((tmp_path / "metrics.json").read_text()) == doc
    runs = {m["name"]: m for m in doc["runs"]}
    for name, m in runs.items():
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
    report = (tmp_path / "report.md").read_text()
    assert "**Does not reproduce.**" in report  # claim 3, stated honestly
    assert len(list((tmp_path / "figures").glob("*.png"))) >= 6
