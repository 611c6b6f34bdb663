"""The controller-side model ([controller_model]): off by default, exact at 0 %, refused with the
oracle, and the model error enters the disturbance the observer reconstructs."""

import numpy as np
import pytest

import ptauv
from ptauv.blocks import ParameterError
from ptauv.model.mismatch import ModelMismatch
from ptauv.model.params import ADDED_MASS, LINEAR_DAMPING, QUADRATIC_DAMPING
from ptauv.scenario import ScenarioError, load_scenario, parse_scenario
from ptauv.sim.metrics import settling_time
from ptauv.sim.results import series, simulate

CFG = ptauv.SimConfig(t_final=20.0, log_interval=0.05)


def _with_model(spec, table):
    d = spec.to_dict()
    d["controller_model"] = table
    return parse_scenario(d)


def test_apply_scales_each_coefficient():
    v = ptauv.VehicleParams()
    m = ModelMismatch(added_mass=(10, 20, 30, 40, 50), linear_damping=(-10,) * 5,
                      quadratic_damping=(5, 0, 0, 0, -5), z_B=-50).apply(v)
    for names, errs in ((ADDED_MASS, (10, 20, 30, 40, 50)), (LINEAR_DAMPING, (-10,) * 5),
                        (QUADRATIC_DAMPING, (5, 0, 0, 0, -5))):
        for n, e in zip(names, errs):
            assert float(getattr(m, n)) == pytest.approx(getattr(v, n) * (1 + e / 100), rel=1e-15)
    assert float(m.z_B) == pytest.approx(v.z_B * 0.5) and m.m == v.m
    with pytest.raises(ParameterError, match="added_mass"):
        ModelMismatch(added_mass=(-100.0,) * 5)


@pytest.mark.slow
def test_off_by_default_and_exact_at_zero_percent():
    spec = load_scenario("case1_ic1_tc15_ptsmo")
    assert spec.scenario.controller_model is None and "controller_model" not in spec.to_dict()
    ref = simulate(spec.scenario, CFG)
    zero = simulate(_with_model(spec, {}).scenario, CFG)
    np.testing.assert_array_equal(zero.eta.values, ref.eta.values)
    np.testing.assert_allclose(zero.f_l.values, ref.f_l.values, rtol=0, atol=1e-12)


def test_oracle_is_refused_with_a_model_error():
    with pytest.raises(ScenarioError, match="controller_model.*implementable observer"):
        _with_model(load_scenario("case1_ic1_tc15"), {"added_mass": [20.0] * 5})


@pytest.mark.parametrize("pct", [20.0, -20.0])
def test_twenty_percent_model_error_enters_the_reconstructed_disturbance(pct):
    spec = _with_model(load_scenario("case1_ic1_tc15_ptsmo"),
                       {"added_mass": [pct] * 5, "linear_damping": [pct] * 5,
                        "quadratic_damping": [pct] * 5, "z_B": pct})
    ds = simulate(spec.scenario, CFG)
    e = series(ds, "eta_e")
    st = settling_time(ds.time.values, e, spec.metrics.tol)
    assert np.all(np.isfinite(st)), st  # still tracks
    late = ds.time.values > 5.0
    F_r, f_model = series(ds, "F_r")[late], series(ds, "f_l")[late]
    fault = spec.scenario.actuator.fault
    f_true = (-np.asarray(fault.k) * series(ds, "tau_sat") - np.asarray(fault.tau_a)
              + series(ds, "d"))[late]  # the plant's own lumped disturbance
    rms = lambda x: float(np.sqrt(np.mean(x**2)))
    err_model, err_true = rms(F_r - f_model), rms(F_r - f_true)
    assert np.max(np.abs(f_model - f_true)) > 2 * err_model  # the model error matters here
    assert err_model < 0.5 * err_true, (err_model, err_true)  # and the observer sees it


def test_file_round_trip_and_validation(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('base = "case1_ic1_tc15_ptsmo"\n[controller_model]\n'
                 'added_mass = [20.0, 20.0, 20.0, 20.0, 20.0]\nz_B = -10.0\n')
    spec = load_scenario(p)
    assert np.allclose(spec.scenario.controller_model.added_mass, 20.0)
    again = tmp_path / "again.toml"
    again.write_text(spec.to_toml())
    assert load_scenario(again).scenario.controller_model.to_dict() == \
        spec.scenario.controller_model.to_dict()
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "case1_ic1_tc15_ptsmo"\n[controller_model]\nz_B = -150.0\n')
    with pytest.raises(ScenarioError, match=r"controller_model\.z_B"):
        load_scenario(bad)
