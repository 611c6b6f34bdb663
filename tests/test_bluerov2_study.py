"""``ptauv reproduce bluerov2``: the study's definition, and a short run of two controllers in
two conditions through the whole pipeline (compare, summary, report)."""

import numpy as np
import pytest

from ptauv.reproduce.bluerov2 import (
    CONTROLLERS,
    F_MAX,
    F_MIN,
    compare_spec,
    conditions,
    run_bluerov2,
)
from ptauv.scenario import load_scenario


def test_study_definition():
    spec = compare_spec()
    assert set(spec["controllers"]) == set(CONTROLLERS) and len(CONTROLLERS) == 7
    conds = {c[0]: c for c in conditions()}
    assert len([c for c in conds.values() if c[1] == "b"]) == 24  # 8 thrusters × 3 faults
    f = conds["T3_stuck_rev"][2]["thrusters"]["fault"]
    assert f["stuck"] == [0, 0, 1, 0, 0, 0, 0, 0] and f["stuck_value"][2] == F_MIN
    assert conds["T8_stuck_fwd"][2]["thrusters"]["fault"]["stuck_value"][7] == F_MAX
    assert conds["T5_dead"][2]["thrusters"]["fault"]["loss"][4] == 1.0
    assert conds["rate50_delay"][2]["simulation"] == {"control_period": 0.02,
                                                      "control_delay": True}
    # the levant observer runs the conditions without a thruster fault; ptsmo all of them
    assert conds["T1_stuck_rev_aware"][2]["thrusters"]["fault_aware"] is True
    assert len(spec["scenarios"]) == 31 + 5
    lay = load_scenario("bluerov2_heavy").scenario.thrusters
    assert np.all(lay.f_max == F_MAX) and np.all(lay.f_min == F_MIN)
    for c in CONTROLLERS.values():  # every baseline preset exists and is on the BlueROV2
        if isinstance(c, str):
            assert type(load_scenario(c).scenario.vehicle).kind == "rigid6"


@pytest.mark.slow
def test_quick_study_writes_its_report(tmp_path):
    rows = run_bluerov2(tmp_path, t_final=6.0, progress=False, log=lambda s: None, workers=0,
                        quick=True)
    assert len(rows) == 2 * 2 and set(rows["condition"]) == {"healthy", "T1_stuck_fwd"}
    report = (tmp_path / "report.md").read_text()
    assert "Where the predefined-time guarantee holds" in report
    assert "**pt_smc** with `ptsmo` (bound 15 s)" in report
    assert "**pd**" not in report.split("## Every run")[0]  # no bound to lose
    assert (tmp_path / "bluerov2.csv").is_file() and (tmp_path / "compare" / "table.md").is_file()
    stuck = rows[(rows["condition"] == "T1_stuck_fwd") & (rows["controller"] == "pt_smc")]
    assert float(stuck["peak_thrust_N"].iloc[0]) <= F_MAX + 1e-6
    assert np.all(np.isfinite(rows["chattering"]))
