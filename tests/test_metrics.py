"""Metrics on hand-made signals with known answers."""

import numpy as np
import pytest

from ptauv.sim import metrics as M


def test_settling_time_known_signal():
    t = np.linspace(0, 10, 101)
    e = np.zeros((101, 5))
    e[:, 0] = np.exp(-t)  # |e| ≤ 0.01 once t ≥ ln 100 = 4.605 → first sample 4.7
    e[:, 1] = 0.0
    e[:, 2] = np.where(t < 3.0, 1.0, 0.0)  # settles at 3.0
    e[:, 3] = np.where(t > 8.0, 1.0, 0.0)  # leaves the band: never settles
    e[:, 4] = np.where(np.isclose(t, 5.0), 0.1, 0.0)  # one excursion at 5.0 → settles at 5.1
    st = M.settling_time(t, e)
    assert st[0] == pytest.approx(4.7)
    assert st[1] == 0.0 and st[2] == pytest.approx(3.0) and np.isnan(st[3])
    assert st[4] == pytest.approx(5.1)
    assert np.isnan(M.overall_settling_time(st))
    assert M.overall_settling_time(st[[0, 1, 2, 4]]) == pytest.approx(5.1)


def test_nan_never_settles():
    t = np.arange(5.0)
    e = np.zeros((5, 5))
    e[-1, 0] = np.nan
    assert np.isnan(M.settling_time(t, e)[0])


def test_saturation_and_chattering():
    t = np.linspace(0, 10, 1001)
    tau = np.zeros((1001, 5))
    tau[:, 0] = np.where(t < 2.0, 80.0, 10.0)
    tau[:, 1] = np.sin(2 * np.pi * t)  # total variation 4 per period
    frac = M.saturation_fraction(tau, (50, 100, 100, 50, 50))
    assert frac[0] == pytest.approx(0.2, abs=0.002) and frac[1] == 0
    ch = M.chattering_index(t, tau, 5.0)
    assert ch["early"][1] == pytest.approx(4.0, rel=1e-3)
    assert ch["late"][1] == pytest.approx(4.0, rel=1e-3)
    assert ch["early"][0] == pytest.approx(70 / 5.0)


def test_error_after_and_observer_error():
    t = np.linspace(0, 4, 5)
    e = np.tile(np.array([[3.0], [4.0], [3.0], [4.0], [0.0]]), (1, 5))
    rms, mx = M.error_after(t, e, np.array([1.0, 3.0, np.nan, 0.0, 4.0]))
    assert rms[0] == pytest.approx(np.sqrt((16 + 9 + 16 + 0) / 4))
    assert mx[1] == 4.0 and np.isnan(rms[2]) and rms[4] == 0.0
    F = np.zeros((5, 5))
    f = np.tile(np.array([[9.0], [1.0], [0.5], [0.2], [0.1]]), (1, 5))
    assert M.observer_error_max_after(t, F, f, 1.0)[0] == 1.0


def test_clopper_pearson_matches_the_beta_quantiles():
    """The exact interval against SciPy's beta quantiles (the textbook closed form), including
    the issue's example: 1000 of 1000 within bound means ≥ 0.996 at 95 %."""
    from scipy.stats import beta

    from ptauv.sim.metrics import clopper_pearson

    for k, n in [(1000, 1000), (0, 50), (7, 20), (199, 200), (1, 1), (123, 10000)]:
        lo, hi = clopper_pearson(k, n)
        ref_lo = 0.0 if k == 0 else beta.ppf(0.025, k, n - k + 1)
        ref_hi = 1.0 if k == n else beta.ppf(0.975, k + 1, n - k)
        assert abs(lo - ref_lo) < 1e-9 and abs(hi - ref_hi) < 1e-9, (k, n, lo, hi)
    lo, hi = clopper_pearson(1000, 1000)
    assert 0.996 <= lo < 0.9964 and hi == 1.0
    assert all(np.isnan(clopper_pearson(0, 0)))
    lo90, hi90 = clopper_pearson(7, 20, conf=0.90)
    lo95, hi95 = clopper_pearson(7, 20)
    assert lo95 < lo90 < 7 / 20 < hi90 < hi95


def test_integral_measures_known_signals():
    """IAE/ISE/ITAE, norms, control energy and total variation on signals with closed-form
    integrals (the trapezoidal rule is exact for piecewise-linear integrands; ISE and ITAE of a
    ramp converge as h²)."""
    t = np.linspace(0.0, 2.0, 2001)
    e = np.zeros((t.size, 5))
    e[:, 0] = t            # ∫|e| = 2, ∫e² = 8/3, ∫t|e| = 8/3
    e[:, 1] = -2.0         # ∫|e| = 4, ∫e² = 8, ∫t|e| = 4
    e[:, 3] = 0.3
    e[:, 4] = 0.4          # attitude norm 0.5 → ∫ = 1, ∫t·0.5 = 1
    tau_max = np.array([50.0, 100.0, 100.0, 50.0, 50.0])
    tau_sat = np.tile(0.5 * tau_max, (t.size, 1))   # energy 0.25·2 per DOF
    tau_c = np.zeros((t.size, 5))
    tau_c[:, 2] = np.where(np.arange(t.size) % 2, 1.0, -1.0)  # TV 2 per step
    m = M.integral_measures(t, e, tau_sat, tau_c, tau_max)
    np.testing.assert_allclose(m["iae"], [2.0, 4.0, 0.0, 0.6, 0.8], rtol=1e-12)
    np.testing.assert_allclose(m["ise"][:2], [8 / 3, 8.0], rtol=1e-6)
    np.testing.assert_allclose(m["itae"][:2], [8 / 3, 4.0], rtol=1e-6)
    np.testing.assert_allclose(m["iae_norm"][1], 1.0, rtol=1e-12)
    np.testing.assert_allclose(m["itae_norm"][1], 1.0, rtol=1e-12)
    # position norm √(t² + 4): ∫₀² = [t/2·√(t²+4) + 2 ln(t + √(t²+4))]₀² = √8 + 2 ln(1 + √2)
    np.testing.assert_allclose(m["iae_norm"][0], np.sqrt(8) + 2 * np.log(1 + np.sqrt(2)),
                               rtol=1e-6)
    np.testing.assert_allclose(m["energy"], 0.5, rtol=1e-12)
    assert m["tv"][2] == 2.0 * (t.size - 1) and m["tv"][0] == 0.0
    e[100, 0] = np.nan  # a stopped run: its integrals are NaN, not partial sums
    assert np.isnan(M.integral_measures(t, e, tau_sat, tau_c, tau_max)["iae"][0])
    d = M.metrics_from_arrays(t, np.nan_to_num(e), tau_c, tau_sat, np.zeros_like(e),
                              np.zeros_like(e), None, tau_max)
    assert d["control_energy_total"] == pytest.approx(2.5)
    assert d["ise_position"] == pytest.approx(8 / 3 + 8.0, rel=1e-6)
    assert d["peak_tau_c_normalised"] == pytest.approx(1.0 / 100.0)
    assert d["saturation_fraction_any"] == 0.0


def test_fast_csv_writer_is_byte_for_byte_pandas(tmp_path):
    """results.write_csv ≡ DataFrame.to_csv(index=False, float_format="%.12e"): NaN, ±inf, −0.0,
    float32, ints, bools, strings that need quoting, a quoted header, rows with and without NaN."""
    import pandas as pd

    from ptauv.sim.results import write_csv

    rng = np.random.default_rng(0)
    n = 301
    d = {"run": np.array(["c00-s000001", 'a,"b', "x\ny", "", None] * (n // 5) + ["z"] * (n % 5),
                         dtype=object), "time": np.arange(n) * 0.01}
    for j in range(8):
        d[f"v{j}"] = rng.normal(size=n) * 10.0 ** rng.integers(-300, 300, size=n)
    d["v3"][::7] = np.nan
    d["v4"][::11] = np.inf
    d["v4"][::17] = -np.inf
    d["v5"][::13] = -0.0
    d["f32"] = rng.normal(size=n).astype(np.float32)
    d["i"] = np.arange(n) - 150
    d["b"] = rng.random(n) > 0.5
    d['a,"b'] = np.ones(n)
    df = pd.DataFrame(d)
    for frame in (df, df.drop(columns=["v3"]), df[["time"]], df.iloc[:0]):
        frame.to_csv(tmp_path / "pandas.csv", index=False, float_format="%.12e")
        write_csv(frame, tmp_path / "fast.csv")
        assert (tmp_path / "fast.csv").read_bytes() == (tmp_path / "pandas.csv").read_bytes()
