"""Measurements: statistics, rates, keys, tolerances, the loop without sensors."""

import numpy as np
import pytest

import ptauv  # noqa: F401  (x64)
from ptauv.scenario import ScenarioError, parse_scenario
from ptauv.sim.results import simulate

STILL = {"base": "case1_ic1_tc15_levant", "controller": {"kind": "none"},
         "observer": {"kind": "none"}, "disturbance": {"kind": "none"},
         "actuator": {"fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}},
         "initial": {"eta0": [1.0, -2.0, 3.0, 0.0, 0.5]},
         "vehicle": {"z_B": 0.0}}  # no restoring moment: the vehicle stays exactly still


def _still(sensors, t_final=20.0):
    spec = parse_scenario({**STILL, "sensors": sensors,
                           "simulation": {"t_final": t_final, "log_interval": 0.001}})
    return spec, simulate(spec.scenario, spec.config)


@pytest.mark.slow
def test_measurements_have_the_specified_statistics_and_rates():
    """On a vehicle at rest, measurement − truth is bias + noise; its mean and standard
    deviation match within sampling error and each channel updates at its rate."""
    sensors = {"position_rate": 10.0, "position_sigma": [0.3, 0.1], "position_bias": [0.5, 0.0],
               "depth_rate": 50.0, "depth_sigma": 0.02, "depth_bias": -0.1,
               "attitude_rate": 100.0, "attitude_bias": [0.01, 0.0],
               "velocity_rate": 5.0, "velocity_sigma": [0.01, 0.02, 0.03],
               "rate_rate": 100.0, "seed": 11}
    spec, ds = _still(sensors)
    eta, meas = ds["eta"].values, ds["eta_meas"].values
    assert np.max(np.abs(eta - eta[0])) < 1e-9  # at rest
    err = np.concatenate([meas - eta, ds["nu_meas"].values - ds["nu"].values], axis=1)
    rates = [10, 10, 50, 100, 100, 5, 5, 5, 100, 100]
    sig = [0.3, 0.1, 0.02, np.radians(0.2), np.radians(0.2), 0.01, 0.02, 0.03,
           np.radians(0.1), np.radians(0.1)]
    bias = [0.5, 0.0, -0.1, 0.01, 0, 0, 0, 0, 0, 0]
    for j in range(10):
        samples = err[:: 1000 // rates[j], j]  # one per sample (log every step)
        n = len(samples)
        changes = int(np.sum(np.diff(err[:, j]) != 0))
        assert changes == 20 * rates[j], j  # a new value at every sample instant, held between
        assert abs(samples.mean() - bias[j]) < 4 * sig[j] / np.sqrt(n), j
        assert abs(samples.std(ddof=1) / sig[j] - 1) < 4 / np.sqrt(2 * n), j


@pytest.mark.slow
def test_same_key_same_noise_other_key_other_noise():
    _, a = _still({"seed": 1}, t_final=2.0)
    _, b = _still({"seed": 1}, t_final=2.0)
    _, c = _still({"seed": 2}, t_final=2.0)
    np.testing.assert_array_equal(a["eta_meas"].values, b["eta_meas"].values)
    assert np.max(np.abs(a["eta_meas"].values - c["eta_meas"].values)) > 1e-3


@pytest.mark.slow
def test_controller_sees_measurements_metrics_use_the_truth():
    """The logged error is the true one; the settling tolerance becomes max(tol, 3σ)."""
    spec = parse_scenario({"base": "case1_ic1_tc15_levant", "sensors": {},
                           "simulation": {"t_final": 4.0}})
    from ptauv.runner import run_spec

    r = run_spec(spec)
    ds = r.ds
    np.testing.assert_allclose(ds["eta_e"].values, ds["eta"].values - ds["eta_d"].values,
                               atol=1e-12)
    assert np.max(np.abs(ds["eta_meas"].values - ds["eta"].values)) > 0.05
    np.testing.assert_allclose(r.metrics["tolerance"],
                               [0.9, 0.9, 0.06, 3 * np.radians(0.2), 3 * np.radians(0.2)])


@pytest.mark.slow
def test_no_sensors_no_measurement_logs_and_invalid_tables():
    spec = parse_scenario({"base": "case1_ic1_tc15_levant", "simulation": {"t_final": 0.1}})
    assert "eta_meas" not in simulate(spec.scenario, spec.config)
    with pytest.raises(ScenarioError, match="sensors.depth_rate"):
        parse_scenario({**STILL, "sensors": {"depth_rate": 0.0}})
    with pytest.raises(ScenarioError, match="sensors.position_sigma"):
        parse_scenario({**STILL, "sensors": {"position_sigma": [0.1]}})


def test_sweep_derives_the_sensor_key_from_seed_and_sample(tmp_path):
    import textwrap

    from ptauv.sweep import load_sweep

    (tmp_path / "s.toml").write_text('base = "case1_ic1_tc15_levant"\n[sensors]\nseed = 0\n')
    (tmp_path / "sw.toml").write_text(textwrap.dedent("""
        base = "s.toml"
        runs = 3
        seed = 5
        t_final = 1.0
        """))
    sw = load_sweep(tmp_path / "sw.toml")
    seeds = [sw.scenario(0, s).scenario.sensors.seed for s in range(3)]
    assert len(set(map(float, seeds))) == 3
    assert float(load_sweep(tmp_path / "sw.toml").scenario(0, 1).scenario.sensors.seed) == \
        float(seeds[1])
