"""A 6-DOF vehicle through the whole tool: the BlueROV2 Heavy preset and its layout, every
per-DOF input following the vehicle (refused at the wrong length, naming the field), the
optional layers, batches, the discrete step() API, sweeps, compare, results named by its
DOFs."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from ptauv import registry
from ptauv.compare import compare_from_dict
from ptauv.control.discrete import DiscreteController, start, step
from ptauv.layout_file import load_layout, render_layout
from ptauv.model.attainability import attainability, failure_table
from ptauv.scenario import ScenarioError, load_scenario, parse_scenario
from ptauv.sim.results import simulate, simulate_batch
from ptauv.sim.scenario import replace_at
from ptauv.sweep import sweep_from_dict
from ptauv.sweep.spec import SweepError

ROV = "bluerov2_heavy"


def _rov(**tables):
    """The preset with some tables replaced (a scenario mapping)."""
    return {"base": ROV, "name": "rov", **tables}


def _plain(**tables):
    """The preset without its thrusters (per-DOF actuators), with some tables replaced."""
    d = load_scenario(ROV).to_dict()
    d.pop("thrusters")
    d.update(tables)
    return d


# ---------------------------------------------------------------------------------------------
# the layout
# ---------------------------------------------------------------------------------------------
def test_bluerov2_layout_ranks_and_attainability():
    lay = load_layout(ROV)
    assert lay.B.shape == (6, 8) and lay.n_dof == 6
    box = lay.tau_max
    assert attainability(lay, box) >= 1.0
    rows = failure_table(lay, box, 2)
    single = [r for r in rows if len(r["failed"]) == 1]
    assert len(single) == 8 and all(r["rank"] == 6 and r["lambda_star"] > 0.4 for r in single)
    horizontal = {"T1", "T2", "T3", "T4"}
    for r in rows:
        if len(r["failed"]) == 2:
            same = set(r["failed"]) <= horizontal or not (set(r["failed"]) & horizontal)
            assert r["rank"] == (5 if same else 6), r
            assert (r["lambda_star"] == 0) == same
    # forward thrust of the front horizontals pushes backwards, of the verticals downwards
    assert lay.B[0, 0] < 0 and lay.B[0, 2] > 0 and np.all(lay.B[2, 4:] == 1.0)
    assert np.all(lay.f_max == 51.44) and np.all(lay.f_min == -39.91)
    text = render_layout(ROV, lay, box, 1)
    assert "roll K" in text and "K −/+" in text


def test_a_rolling_layout_is_refused_on_the_5dof_vehicle_only():
    with pytest.raises(ScenarioError, match="thrusters.layout.*6 DOFs.*5 DOFs.*rigid6"):
        parse_scenario({"base": "case1_ic1_tc15", "name": "x", "actuator": {
            "fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}}, "observer": {"kind": "ptsmo"},
            "thrusters": {"layout": ROV}})
    spec = load_scenario(ROV)
    assert np.shape(spec.scenario.thrusters.B) == (6, 8)


# ---------------------------------------------------------------------------------------------
# every per-DOF vector follows the vehicle
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("tables,field", [
    ({"actuator": {"tau_max": [50.0, 50.0, 60.0, 7.0, 13.0]}}, "actuator.tau_max"),
    ({"initial": {"eta0": [0.0] * 5}}, "initial.eta0"),
    ({"metrics": {"tol": [0.01] * 5}}, "metrics.tol"),
    ({"observer": {"kind": "ptsmo", "L_o": [40.0] * 5}}, "observer.L_o"),
    ({"controller": {"kind": "pd", "kp": [1.0] * 5}}, "controller.kp"),
    ({"reference": {"kind": "line", "start": [0.0] * 6, "velocity": [0.1] * 5}},
     "reference.velocity"),
    ({"disturbance": {"kind": "sinusoidal"}}, "disturbance.amplitude"),
    ({"controller_model": {"added_mass": [10.0] * 5}}, "controller_model.added_mass"),
])
def test_a_vector_of_the_wrong_length_is_refused_naming_the_field(tables, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_rov(**tables))
    msg = str(info.value)
    assert field in msg and "6 values" in msg and "rigid6" in msg, msg


def test_thruster_priorities_follow_the_vehicle():
    with pytest.raises(ScenarioError, match=r"thrusters\.priority = .*6 values, one per DOF"):
        parse_scenario(_rov(thrusters={"layout": ROV, "priority": [1.0] * 5}))


def test_choosing_rigid6_asks_for_the_vectors_the_paper_gives_for_five_dofs():
    with pytest.raises(ScenarioError, match=r"actuator\.tau_max = .*6 values, one per DOF"):
        parse_scenario({"base": "case1_ic1_tc15", "name": "x", "vehicle": {"kind": "rigid6"}})


def test_a_5dof_matrix_layout_is_refused_on_the_6dof_vehicle():
    with pytest.raises(ScenarioError, match="6×n"):
        parse_scenario(_plain(thrusters={"matrix": [[1.0, 0.0]] * 5, "f_min": [-1.0, -1.0],
                                         "f_max": [1.0, 1.0]}))


# ---------------------------------------------------------------------------------------------
# runs
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_the_bluerov2_preset_tracks_and_its_results_are_named_by_its_dofs():
    spec = parse_scenario(_rov(simulation={"t_final": 6.0}))
    ds = simulate(spec.scenario, spec.config)
    assert list(ds["dof"].values) == ["x", "y", "z", "phi", "theta", "psi"]
    assert list(ds["body"].values) == ["u", "v", "w", "p", "q", "r"]
    assert ds.attrs["vehicle"] == "rigid6"
    assert ds["eta"].attrs["units"] == "m, m, m, rad, rad, rad"
    assert ds["tau_c"].attrs["units"] == "N, N, N, N·m, N·m, N·m"
    assert ds["f_cmd"].shape[-1] == 8
    e = np.abs(ds["eta_e"].values)
    assert np.all(e[-1] < 0.02) and e[0, 3] > 0.17  # the 10° roll error is removed too
    f = ds["f_cmd"].values
    assert f.max() <= 51.44 + 1e-6 and f.min() >= -39.91 - 1e-6


@pytest.mark.slow
def test_batch_equals_single_runs_on_six_dofs():
    specs = [parse_scenario(_plain(simulation={"t_final": 1.0},
                                   initial={"eta0": e, "nu0": [0.0] * 6}))
             for e in ([0.3, 1.7, 0.1, 0.1, 0.0, 0.2], [-0.2, 2.2, 0.0, -0.1, 0.1, -0.1])]
    batch = simulate_batch([s.scenario for s in specs], specs[0].config)
    for i, s in enumerate(specs):
        one = simulate(s.scenario, s.config)
        np.testing.assert_allclose(batch["eta"].values[i], one["eta"].values, rtol=0,
                                   atol=1e-12)


@pytest.mark.slow
def test_sensors_sampling_delay_current_and_model_error_on_six_dofs():
    spec = parse_scenario(_plain(
        simulation={"t_final": 1.0, "control_period": 0.02, "control_delay": True},
        observer={"kind": "levant"}, sensors={"roll_sigma": 0.01},
        current={"velocity": [0.0, 0.2, 0.0]},
        controller_model={"added_mass": [20.0] * 6, "linear_damping": [-20.0] * 6,
                          "quadratic_damping": [-20.0] * 6, "z_B": 20.0}))
    ds = simulate(spec.scenario, spec.config)
    assert int(ds["status"]) == 0
    roll_noise = ds["eta_meas"].values[:, 3] - ds["eta"].values[:, 3]
    assert 0.003 < np.std(roll_noise) < 0.03  # the roll channel measures φ (σ = 0.01 rad)
    assert np.all(np.isfinite(ds["nu_r"].values))


@pytest.mark.slow
def test_the_discrete_step_api_on_a_six_dof_model():
    scn = parse_scenario(_plain()).scenario
    dc = DiscreteController.create(scn.controller, registry.create("observer", "levant"),
                                   scn.vehicle, scn.actuator.tau_max, 0.02)
    y = jnp.concatenate([jnp.asarray(scn.eta0), jnp.asarray(scn.nu0)])
    cmd, st = start(dc, y, scn.reference(0.0), 0.0)  # a 5-component reference: roll 0
    cmd, st = step(dc, st, y, scn.reference(0.02), 0.02)
    assert cmd.tau.shape == (6,) and np.all(np.isfinite(np.asarray(cmd.tau)))
    with pytest.raises(Exception, match="tau_max"):
        DiscreteController.create(scn.controller, registry.create("observer", "levant"),
                                  scn.vehicle, (50.0,) * 5, 0.02)


@pytest.mark.slow
def test_a_sweep_of_the_bluerov2_has_per_dof_columns_for_roll(tmp_path):
    from ptauv.sweep import run_sweep

    base = tmp_path / "rov.toml"
    d = _plain(simulation={"t_final": 1.0})
    d["name"] = "rov"
    from ptauv import toml_io

    base.write_text(toml_io.dumps(d))
    raw = {"name": "rov_sweep", "base": str(base), "runs": 2, "seed": 1, "log_interval": 0.01,
           "sample": {"initial": {"kind": "box", "half_width": [0.1, 0.1, 0.0, 0.05, 0.0, 0.0]}}}
    sw = sweep_from_dict(raw, "sweep.toml", tmp_path)
    table = run_sweep(sw, tmp_path / "out", progress=False, log=lambda *_: None)
    assert {"settling_phi_s", "eta0_phi", "sat_frac_phi", "ratio_phi"} <= set(table.columns)
    assert (table["vehicle"] == "rigid6").all()
    assert (tmp_path / "out" / "summary.md").read_text().count("| phi |") == 1
    bad = {**raw, "sample": {"initial": {"kind": "box", "half_width": [0.1] * 5}}}
    with pytest.raises(SweepError, match=r"sample\.initial\.half_width.*6 values"):
        sweep_from_dict(bad, "sweep.toml", tmp_path)


def test_compare_refuses_scenarios_of_different_vehicles():
    raw = {"name": "mixed", "controllers": {"smc": {"kind": "smc"}},
           "scenarios": {"paper": {"base": "case1_ic1_tc15_ptsmo"}, "rov": {"base": ROV}}}
    with pytest.raises(Exception, match=r"scenarios\.rov\.vehicle.*differ"):
        compare_from_dict(raw, "cmp.toml")


def test_model_error_scales_the_six_dof_coefficients():
    scn = load_scenario(ROV).scenario
    mm = dataclasses.replace(parse_scenario(_rov(controller_model={
        "added_mass": [10.0] * 6, "linear_damping": [0.0] * 6, "quadratic_damping": [50.0] * 6,
        "z_B": 100.0})).scenario.controller_model)
    v = mm.apply(scn.vehicle)
    np.testing.assert_allclose(v.added_mass, np.asarray(scn.vehicle.added_mass) * 1.1)
    np.testing.assert_allclose(v.quadratic_damping,
                               np.asarray(scn.vehicle.quadratic_damping) * 1.5)
    assert float(v.r_b[2]) == pytest.approx(2 * float(scn.vehicle.r_b[2]))
    assert replace_at(scn, ("vehicle",), m=14.0).vehicle.m == 14.0


def test_a_python_scenario_on_a_six_dof_vehicle():
    from ptauv import ActuatorParams, FaultSchedule, Scenario
    from ptauv.model.rigid_body import RigidBody6

    z6 = (0.0,) * 6
    scn = Scenario.on_vehicle(
        RigidBody6(), actuator=ActuatorParams(tau_max=(50.0,) * 6, fault=FaultSchedule(
            k=z6, tau_a=z6, onset=z6, ramp=z6)),
        disturbance=registry.create("disturbance", "none"),
        controller=registry.create("controller", "pd"),
        observer=registry.create("observer", "ndo"), eta0=(0.1, 2.0, 0.0, 0.05, 0.0, 0.0))
    assert np.shape(scn.controller.kp) == (6,) and np.shape(scn.nu0) == (6,)
    with pytest.raises(Exception, match=r"actuator\.tau_max = .*6 values"):
        Scenario.on_vehicle(RigidBody6(), eta0=(0.0,) * 6)


@pytest.mark.slow
def test_falsify_searches_a_six_dof_vehicle(tmp_path):
    from ptauv import toml_io
    from ptauv.falsify import falsify_from_dict, run_falsify

    d = _plain(simulation={"t_final": 2.0})
    d["name"] = "rov"
    (tmp_path / "rov.toml").write_text(toml_io.dumps(d))
    raw = {"name": "rov_falsify", "base": "rov.toml", "seed": 1, "t_final": 2.0,
           "log_interval": 0.05, "budget": 8, "batch": 4,
           "search": {"initial": {"eta0": {"low": [-0.2, 1.8, -0.1, -0.2, -0.2, -0.2],
                                           "high": [0.2, 2.2, 0.1, 0.2, 0.2, 0.2]}}},
           "objective": {"kind": "robustness", "window_start": 1.0},
           "gradient": {"share": 0.0}}
    fz = falsify_from_dict(raw, "f.toml", tmp_path)
    assert len(fz.dims) == 6 and fz.dims[3].name == "initial.eta0[3]"
    doc = run_falsify(fz, tmp_path / "out", figures=False, log=lambda *_: None)
    assert np.isfinite(doc["worst_objective_rerun"]) and doc["monte_carlo_runs"] > 0
    worst = load_scenario(tmp_path / "out" / "worst.toml")
    assert np.shape(worst.scenario.eta0) == (6,)
    bad = {**raw, "search": {"initial": {"eta0": {"low": [0.0] * 5, "high": [0.1] * 5}}}}
    with pytest.raises(Exception, match=r"search\.initial\.eta0"):
        falsify_from_dict(bad, "f.toml", tmp_path)
