"""Trajectories of every preset and of three runs of the example sweep against the values
recorded with ptauv 0.1.0 before the design refactor (tests/data/regression/, 20 s of each preset
logged every 0.1 s; 10 s of the sweep runs); the baseline presets added in 0.3.0 against values
recorded with 0.3.0 (``presets_v0.3.0.npz``, same format); the BlueROV2 Heavy presets added in
0.7.0 (6-DOF, eight thrusters) against values recorded with 0.7.0 (``presets_v0.7.0.npz``, 10 s
logged every 0.1 s: their compile dominates, and 10 s covers the approach and settling). The
presets with the ``ptsmo`` observer (``case1_ic1_tc15_ptsmo`` and every BlueROV2 preset) are
recorded again with 0.8.0 (``presets_v0.8.0.npz``): its switching term's sign is discretised
implicitly since (``ptauv.control.pt.switch``), which removed an observer bias that rounding
chose (reliability issue III, item 6: η moved by at most 9.7e-5 m, F_r by 0.36 N, no settling
time moved; the table is in ``docs/decisions.md``, "Switching terms").

The refactor itself reproduced them bit for bit. The flat loop carry of 0.2.0 (one state
vector instead of one per component, for speed) changes the fusion of the RK4 arithmetic and so
the last bits; the criterion since then: Case 1 η, ν within 1e-10 (forces within 1e-9; 1e-8
since the RK4 stages became one loop over a single copy of the closed loop, see ``TOL``), Case 2
within the tolerances of the golden test (η 1e-8; inputs 5e-3 N: the paper-law run's τ_c samples
a non-Lipschitz term), and settling times equal on the log grid."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ptauv
from ptauv.scenario import load_scenario, preset_names
from ptauv.sim.metrics import settling_time
from ptauv.sweep import load_sweep

ROOT = Path(__file__).parent
_V010 = np.load(ROOT / "data" / "regression" / "presets_v0.1.0.npz")
_V030 = np.load(ROOT / "data" / "regression" / "presets_v0.3.0.npz")  # presets added in 0.3.0
_P070 = ROOT / "data" / "regression" / "presets_v0.7.0.npz"  # BlueROV2 presets, 0.7.0
_V070 = np.load(_P070) if _P070.is_file() else {}  # missing: test_every_preset_is_covered fails
_P080 = ROOT / "data" / "regression" / "presets_v0.8.0.npz"  # ptsmo presets, 0.8.0
_V080 = np.load(_P080) if _P080.is_file() else {}
DATA = {**{k: f[k] for f in (_V010, _V030) for k in f.files},
        **{k: _V070[k] for k in getattr(_V070, "files", [])},
        **{k: _V080[k] for k in getattr(_V080, "files", [])}}
VARS = ("eta", "nu", "tau_c", "tau_sat", "F_r", "f_l")
HORIZON = {"bluerov2": 10.0}
"""Recorded horizon [s] per preset family (default 20 s)."""


TOL = {"case1": {"eta": 1e-10, "nu": 1e-10, "tau_c": 1e-8, "tau_sat": 1e-8, "F_r": 1e-8,
                  "f_l": 1e-8},
       "case2": {"eta": 1e-8, "nu": 5e-7, "tau_c": 0.02, "tau_sat": 0.02, "F_r": 0.02,
                 "f_l": 0.02},
       "bluerov2": {"eta": 1e-8, "nu": 5e-7, "tau_c": 1e-3, "tau_sat": 1e-3, "F_r": 1e-3,
                    "f_l": 1e-3}}
"""Case 1's forces: 1e-8 N (was 1e-9) since the four RK4 stages are one loop iteration each
over a single copy of the closed loop (``ptauv.integrate.rk4_step``, issue 23: 40 % less
compile time): XLA fuses the stage's arithmetic differently, which changes last bits (1.1e-16 m
in η after 4 s) that the sliding mode's switching amplifies to at most 1.2e-9 N in Case 1's
τ_c and 5.8e-9 N in the NFTSMC baseline's over 20 s (measured 2026-12-17; η and ν stay within
1e-10, the forces are tens to thousands of N).

The BlueROV2 tolerances are set by the 6-DOF loop's conditioning (the NFTSMC's fractional
powers, the active-set allocator, the ptsmo observer's sign terms): the same presets compiled
with XLA's two CPU loop emitters (with and without the suite's
`--xla_cpu_use_fusion_emitters=false`) differ by 5.7e-12 m in η, 1.9e-8 m/s in ν and 7.1e-5 N
in τ_c (NFTSMC; measured 2026-12-17), so η 1e-8, ν 5e-7, forces 1e-3 N (of a 50 N box); the
data are recorded with the suite's flags. They hold on an AVX-512 CPU only with OpenBLAS's AVX2
kernels, which tests/conftest.py pins (``ptauv.blas_kernels``): with its AVX-512 kernels the
allocator's LAPACK eigendecomposition rounds differently and η moved by up to 4.9e-5 m, τ_c by
0.49 N (measured 2026-12-21).

Case 2's ν tolerance is set by the loop's own conditioning: near 2.1–2.3 s the heave error
crosses zero through the non-Lipschitz sig^{1−p1} term, and a one-ulp change of η(0) or of a
vehicle coefficient moves the heave velocity there by 1.74e-7 m/s (measured 2026-12-17) — the
difference found between the AVX-512 machine that recorded the data and an AMD EPYC machine
without AVX-512. The same happens to isolated force samples whenever a heave error crosses zero
(one at 9.2 s differs by 7.9e-3 N between those machines): forces to 0.02 N (of 100 N). The
states η agree to 4e-9 everywhere."""


CASE2_WINDOW = (1.0, 3.0)
CASE2_WINDOW_FORCE_TOL = 0.2
"""Between 1 and 3 s Case 2's filter error σ1 and z2 reach zero through the non-Lipschitz
sig^{1−p1}: a one-ulp change of η(0) moves the logged heave τ_c there by 0.093 N (measured
2026-12-17, as the golden test says), so forces are compared to 0.2 N there and to the table's
tolerance elsewhere."""


def record(name: str):
    """The regression run of preset ``name``: (Dataset, spec)."""
    spec = load_scenario(name).with_config(t_final=HORIZON.get(name.split("_")[0], 20.0),
                                           log_interval=0.1)
    return ptauv.simulate(spec.scenario, spec.config), spec


@pytest.mark.slow
@pytest.mark.parametrize("name", preset_names())
def test_preset_trajectories_are_unchanged(name):
    case = name.split("_")[0]
    ds, spec = record(name)
    t = ds.time.values
    window = (t >= CASE2_WINDOW[0]) & (t < CASE2_WINDOW[1]) if case == "case2" else t < -1
    for var, atol in TOL[case].items():
        got, want = ds[var].values, DATA[f"{name}/{var}"]
        if var in ("tau_c", "tau_sat", "F_r", "f_l") and window.any():
            np.testing.assert_allclose(got[window], want[window], rtol=0,
                                       atol=CASE2_WINDOW_FORCE_TOL, err_msg=var)
            got, want = got[~window], want[~window]
        np.testing.assert_allclose(got, want, rtol=0, atol=atol, err_msg=var)
    eta_d = ds["eta_d"].values
    old = settling_time(ds.time.values, DATA[f"{name}/eta"] - eta_d, spec.metrics.tol)
    new = settling_time(ds.time.values, ds["eta_e"].values, spec.metrics.tol)
    np.testing.assert_array_equal(new, old)


@pytest.mark.slow
def test_example_sweep_samples_are_unchanged():
    sw = load_sweep(ROOT.parent / "examples" / "sweep_case1_1000.toml")
    for s in (0, 1, 7):
        spec = sw.scenario(0, s).with_config(t_final=10.0, log_interval=0.1)
        ds = ptauv.simulate(spec.scenario, spec.config)
        for var in ("eta", "nu", "tau_c"):
            np.testing.assert_allclose(ds[var].values,
                                       DATA[f"sweep_case1_1000_c00-s{s:06d}/{var}"], rtol=0,
                                       atol=TOL["case1"][var])


def test_every_preset_is_covered():
    recorded = {k.split("/")[0] for k in DATA if not k.startswith("sweep_")}
    assert recorded == set(preset_names())


if __name__ == "__main__":  # record new presets: python tests/test_regression.py VERSION NAME…
    import sys

    from ptauv.jax_config import use_fast_compile_flags

    use_fast_compile_flags()  # the compiler flags the suite runs with (tests/conftest.py)
    version, names = sys.argv[1], sys.argv[2:]
    out = {f"{n}/{v}": record(n)[0][v].values for n in names for v in VARS}
    np.savez_compressed(ROOT / "data" / "regression" / f"presets_{version}.npz", **out)
