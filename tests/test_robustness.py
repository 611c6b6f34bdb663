"""``ptauv reproduce robustness`` on a short horizon (one observer, fewer levels)."""

import numpy as np
import pytest

from ptauv.reproduce.robustness import compare_spec, conditions, run_robustness


def test_study_definition():
    spec = compare_spec()
    assert set(spec["controllers"]) == {"pt_smc", "pt_backstepping", "bl_smc"}
    assert len(spec["scenarios"]) == 3 * (4 + 5 + 1)  # observers × conditions
    conds = {c[0]: c[3] for c in conditions()}
    assert "sensors" not in conds["noise0"]
    np.testing.assert_allclose(conds["noise10"]["sensors"]["position_sigma"], [3.0, 3.0])
    assert conds["rate20"]["simulation"]["control_period"] == 0.05
    assert conds["current"]["current"]["velocity"] == [0.0, 0.3, 0.0]
    obs = {k.split("-")[0] for k in spec["scenarios"]}
    assert obs == {"levant", "ptsmo", "ndo"}


@pytest.mark.slow
def test_quick_study_writes_its_report(tmp_path):
    rows = run_robustness(tmp_path, t_final=2.0, progress=False, log=lambda s: None, workers=0,
                          quick=True)
    assert len(rows) == 2 * 4 and set(rows["observer"]) == {"levant"}
    assert set(rows["controller"]) == {"pt_smc", "bl_smc"}
    report = (tmp_path / "robustness.md").read_text()
    assert "Where each predefined-time claim stops holding" in report
    assert "| pt_smc | levant | 15 |" in report and "| bl_smc | levant" not in report.split(
        "## Every run")[0]  # the baseline has no bound to lose
    assert (tmp_path / "figures" / "robustness_noise.png").is_file()
    assert (tmp_path / "figures" / "robustness_rate.png").is_file()
    assert (tmp_path / "compare" / "table.md").is_file()
    noisy = rows[(rows["condition"] == "noise3") & (rows["controller"] == "pt_smc")]
    quiet = rows[(rows["condition"] == "noise0") & (rows["controller"] == "pt_smc")]
    assert len(noisy) == 1 and len(quiet) == 1
