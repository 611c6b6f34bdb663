"""Trajectories of every preset and of three runs of the example sweep, bit for bit against the
values recorded with ptauv 0.1.0 before the design refactor (tests/data/regression/,
20 s of each preset logged every 0.1 s; 10 s of the sweep runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptauv
from ptauv.scenario import load_scenario, preset_names
from ptauv.sweep import load_sweep

ROOT = Path(__file__).parent
DATA = np.load(ROOT / "data" / "regression" / "presets_v0.1.0.npz")


@pytest.mark.parametrize("name", preset_names())
def test_preset_trajectories_are_unchanged(name):
    spec = load_scenario(name).with_config(t_final=20.0, log_interval=0.1)
    ds = ptauv.simulate(spec.scenario, spec.config)
    for var in ("eta", "nu", "tau_c", "tau_sat", "F_r", "f_l"):
        np.testing.assert_array_equal(ds[var].values, DATA[f"{name}/{var}"], err_msg=var)


def test_example_sweep_samples_are_unchanged():
    sw = load_sweep(ROOT.parent / "examples" / "sweep_case1_1000.toml")
    for s in (0, 1, 7):
        spec = sw.scenario(0, s).with_config(t_final=10.0, log_interval=0.1)
        ds = ptauv.simulate(spec.scenario, spec.config)
        for var in ("eta", "nu", "tau_c"):
            np.testing.assert_array_equal(ds[var].values,
                                          DATA[f"sweep_case1_1000_c00-s{s:06d}/{var}"])


def test_every_preset_is_covered():
    recorded = {k.split("/")[0] for k in DATA.files if not k.startswith("sweep_")}
    assert recorded == set(preset_names())
