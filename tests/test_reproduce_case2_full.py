"""The full 100 s reproduction of Case 2 (marked slow)."""

import numpy as np
import pytest

from ptauv.reproduce import reproduce_case2


@pytest.mark.slow
def test_full_case2_reproduction(tmp_path):
    doc = reproduce_case2(tmp_path, progress=False, log=lambda s: None)
    runs = {m["name"]: m for m in doc["runs"]}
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
    for m in runs.values():
        assert np.all(np.array(m["max_abs_tau_applied"]) <= np.array(m["tau_max"]) * (1 + 1e-12))
    assert "reference_case1" in doc
