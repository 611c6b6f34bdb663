"""Parameter sets: defaults, provenance, TOML round trip and validation messages."""

import numpy as np
import pytest

from ptauv import ActuatorParams, FaultSchedule, ParameterError, Scenario, SimConfig, VehicleParams
from ptauv.model.actuators import applied_input, lumped_disturbance, solve_fault_loop


def test_defaults_and_provenance():
    v = VehicleParams()
    assert v.m == 30.0 and v.Y_vdot == -67.7 and v.N_rr == -115.06
    np.testing.assert_allclose(v.mass_vector(), [37.14, 97.7, 90.63, 5.948, 5.948])
    assert set(VehicleParams.PROVENANCE) == set(v.to_dict()) - {"kind"}
    assert v.to_dict()["kind"] == "auv5"
    assert "assumed" in VehicleParams.PROVENANCE["z_B"]


def test_toml_round_trip(tmp_path):
    v = VehicleParams(m=31.5, z_B=-0.05)
    path = tmp_path / "veh.toml"
    v.save_toml(path)
    assert "[vehicle]" in path.read_text()
    assert VehicleParams.load_toml(path) == v


def test_unknown_key_rejected():
    with pytest.raises(ParameterError, match="mass.*unknown vehicle parameter"):
        VehicleParams.from_dict({"mass": 30.0})


@pytest.mark.parametrize("field,value,fragment", [
    ("m", -1.0, "m = -1.0 is invalid: allowed m > 0"),
    ("I_yy", 0.0, "I_yy = 0.0"),
    ("X_u", 5.8, "X_u = 5.8 is invalid: allowed ≤ 0"),
    ("Y_vdot", 40.0, "Y_vdot = 40.0"),
    ("W", float("nan"), "W = nan"),
])
def test_invalid_vehicle(field, value, fragment):
    with pytest.raises(ParameterError) as info:
        VehicleParams(**{field: value})
    assert fragment in str(info.value)
    assert info.value.field == field


def test_fault_k_one_rejected_with_reason():
    with pytest.raises(ParameterError, match=r"k = .*allowed 0 ≤ k < 1.*Hypothesis 1"):
        FaultSchedule(k=(0.2, 1.0, 0, 0, 0))


def test_fault_negative_k_and_ramp_rejected():
    with pytest.raises(ParameterError, match="k = "):
        FaultSchedule(k=(-0.1, 0, 0, 0, 0))
    with pytest.raises(ParameterError, match="ramp = "):
        FaultSchedule(ramp=(0, 0, -1.0, 0, 0))
    bad = ActuatorParams(fault=FaultSchedule(k=(0.1, 0.1)))  # the length is the vehicle's
    with pytest.raises(ParameterError, match=r"actuator\.fault\.k = .*5 values, one per DOF"):
        Scenario(actuator=bad)


def test_negative_limits_rejected():
    with pytest.raises(ParameterError, match=r"tau_max = .*allowed tau_max > 0"):
        ActuatorParams(tau_max=(50, -100, 100, 50, 50))


@pytest.mark.parametrize("kw,field", [({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"),
                                      ({"t_final": -1.0}, "t_final"),
                                      ({"log_interval": 0.00015}, "log_interval"),
                                      ({"pitch_limit_deg": 95}, "pitch_limit_deg"),
                                      ({"t_final": 1.0, "log_interval": 0.3}, "log_interval")])
def test_invalid_sim_config(kw, field):
    with pytest.raises(ParameterError) as info:
        SimConfig(**kw)
    assert info.value.field == field


def test_fault_schedule_onset_and_ramp():
    f = FaultSchedule(k=(0.4, 0.2, 0, 0, 0), tau_a=(2, 0, 0, 0, 4), onset=(1, 0, 0, 0, 2),
                      ramp=(2, 0, 0, 0, 0))
    k, ta = f.at(0.5)
    np.testing.assert_allclose(k, [0, 0.2, 0, 0, 0])
    k, ta = f.at(2.0)
    np.testing.assert_allclose(k, [0.2, 0.2, 0, 0, 0])
    np.testing.assert_allclose(ta, [1.0, 0, 0, 0, 4.0])
    k, ta = f.at(10.0)
    np.testing.assert_allclose(k, [0.4, 0.2, 0, 0, 0])
    np.testing.assert_allclose(ta, [2.0, 0, 0, 0, 4.0])


def test_actuator_model_consistency():
    act = ActuatorParams()
    tau_c = np.array([80.0, -30.0, 150.0, -60.0, 10.0])
    sat = np.asarray(act.saturate(tau_c))
    np.testing.assert_allclose(sat, [50, -30, 100, -50, 10])
    d = np.array([0.5, -1, 0.2, 0, 1.0])
    np.testing.assert_allclose(applied_input(act, sat, d, 3.0),
                               sat + lumped_disturbance(act, sat, d, 3.0))
    np.testing.assert_allclose(applied_input(act, sat, d, 3.0),
                               (1 - np.array([0.2, 0.1, 0, 0.2, 0.2])) * sat
                               - np.array([3, 5, 5, 1, 1]) + d)


def test_fault_loop_solution():
    rng = np.random.default_rng(0)
    tau_max = np.array([50, 100, 100, 50, 50.0])
    for _ in range(200):
        b = rng.normal(scale=120, size=5)
        k = rng.uniform(0, 0.95, 5)
        tau = np.asarray(solve_fault_loop(b, k, tau_max))
        np.testing.assert_allclose(tau, b + k * np.clip(tau, -tau_max, tau_max), atol=1e-9)
