"""The thruster layer in the closed loop: equivalences with the per-DOF actuator, faults,
fault-aware allocation, thrust dynamics, logs, refusals and the scenario table."""

import dataclasses

import numpy as np
import pytest

import ptauv  # noqa: F401  (x64)
from ptauv.layout_file import load_layout
from ptauv.model.actuators import FaultSchedule
from ptauv.model.thrusters import ThrusterLayout, ThrusterSystem
from ptauv.scenario import ScenarioError, load_scenario, parse_scenario
from ptauv.sim.config import SimConfig
from ptauv.sim.results import simulate

TAU_MAX = np.array([50.0, 100.0, 100.0, 50.0, 50.0])
CFG = SimConfig(dt=1e-3, t_final=4.0, log_interval=0.01)


def _base(fault=None):
    scn = load_scenario("case1_ic1_tc15_levant").scenario
    return dataclasses.replace(scn, actuator=dataclasses.replace(
        scn.actuator, fault=fault or FaultSchedule.healthy()))


def _identity(**kw):
    """One thruster per DOF with the box's limits: allocation is exactly the clip."""
    return ThrusterSystem.from_layout(ThrusterLayout.from_matrix(np.eye(5), -TAU_MAX, TAU_MAX),
                                      **kw)


@pytest.mark.slow
def test_identity_layout_reproduces_the_per_dof_actuator():
    """B = I with limits ±τ_max: f = sat(τ_c), so the run equals the one without thrusters;
    per-thruster loss k and bias −τ_a equal the paper's per-DOF fault model."""
    k = np.array([0.2, 0.1, 0.0, 0.2, 0.2])
    tau_a = np.array([3.0, 5.0, 5.0, 1.0, 1.0])
    plain = simulate(_base(FaultSchedule(k=k, tau_a=tau_a)), CFG)
    thr = simulate(dataclasses.replace(_base(), thrusters=_identity(loss=k, bias=-tau_a)), CFG)
    for v in ("eta", "nu", "tau_c", "tau_sat", "F_r", "f_l"):
        np.testing.assert_allclose(thr[v].values, plain[v].values, rtol=0, atol=1e-8, err_msg=v)
    np.testing.assert_allclose(thr["f_cmd"].values, plain["tau_sat"].values, atol=1e-8)
    np.testing.assert_allclose(thr["tau_fault"].values, -k * plain["tau_sat"].values - tau_a,
                               atol=1e-8)


@pytest.mark.slow
def test_logs_are_consistent_with_the_layout():
    lay = load_layout("auv8")
    th = ThrusterSystem.from_layout(lay)
    ds = simulate(dataclasses.replace(_base(), thrusters=th), CFG)
    assert ds["f_cmd"].dims == ("time", "thruster") and list(ds.thruster.values) == list(
        lay.names)
    f = ds["f_cmd"].values
    np.testing.assert_allclose(f @ lay.B.T, ds["tau_alloc"].values, atol=1e-9)
    np.testing.assert_allclose(ds["tau_sat"].values, ds["tau_alloc"].values)  # τ_alloc applied
    np.testing.assert_allclose(ds["f_actual"].values @ lay.B.T + ds["d"].values,
                               ds["tau_act"].values, atol=1e-9)
    assert np.all(f >= lay.f_min - 1e-9) and np.all(f <= lay.f_max + 1e-9)
    # the box-clipped command is inside the attainable set (λ* > 1): allocated exactly
    np.testing.assert_allclose(ds["tau_alloc"].values, ds["tau_box"].values, atol=1e-8)
    assert float(np.abs(ds["eta_e"].isel(time=-1)).max()) < 0.05


@pytest.mark.slow
def test_dead_thruster_unaware_then_aware():
    """A lateral bow thruster dies at 1 s: it delivers nothing from then on; the unaware
    allocator keeps commanding it, the fault-aware one stops after the detection delay."""
    lay = load_layout("auv8")
    loss = np.zeros(8)
    loss[2] = 1.0
    onset = np.full(8, 1.0)
    runs = {}
    for aware in (False, True):
        th = ThrusterSystem.from_layout(lay, loss=loss, onset=onset, fault_aware=aware,
                                        detection_delay=0.5)
        runs[aware] = simulate(dataclasses.replace(_base(), thrusters=th), CFG)
    for ds in runs.values():
        after = ds["f_actual"].sel(time=slice(1.0, None)).isel(thruster=2).values
        assert np.all(after == 0.0)
    unaware = runs[False]["f_cmd"].sel(time=slice(2.0, None)).isel(thruster=2).values
    aware = runs[True]["f_cmd"].sel(time=slice(1.5 + 1e-9, None)).isel(thruster=2).values
    assert np.max(np.abs(unaware)) > 1.0 and np.all(aware == 0.0)
    before = runs[True]["f_cmd"].sel(time=slice(1.0, 1.49)).isel(thruster=2).values
    assert np.max(np.abs(before)) > 0  # not yet detected
    # the observer sees the fault as a lumped disturbance: τ_fault = B(f_act − f_cmd)
    tf = runs[False]["tau_fault"].sel(time=3.0).values
    np.testing.assert_allclose(tf, -lay.B[:, 2] * float(runs[False]["f_cmd"].sel(time=3.0)
                                                          .isel(thruster=2)), atol=1e-9)


def test_stuck_thruster_delivers_its_value():
    lay = load_layout("auv8")
    stuck = np.zeros(8)
    stuck[6] = 1.0
    val = np.zeros(8)
    val[6] = 20.0
    th = ThrusterSystem.from_layout(lay, stuck=stuck, stuck_value=val, onset=np.full(8, 0.5),
                                    fault_aware=True, detection_delay=0.2)
    ds = simulate(dataclasses.replace(_base(), thrusters=th), CFG)
    np.testing.assert_array_equal(ds["f_actual"].sel(time=slice(0.5, None)).isel(thruster=6),
                                  20.0)
    np.testing.assert_allclose(ds["f_cmd"].sel(time=slice(0.71, None)).isel(thruster=6), 20.0)


@pytest.mark.slow
def test_first_order_dynamics_and_rate_limit():
    """f_actual follows f_cmd through (f_cmd − f)/T limited to ±rate: never faster."""
    T, rate = 0.05, 400.0
    th = _identity(time_constant=np.full(5, T), rate_limit=np.full(5, rate), dynamics=True)
    ds = simulate(dataclasses.replace(_base(), thrusters=th), CFG)
    fa = ds["f_actual"].values
    assert np.allclose(fa[0], 0.0)  # thrusters start idle
    slope = np.abs(np.diff(fa, axis=0)) / CFG.log_interval
    assert slope.max() <= rate * (1 + 1e-9)
    assert np.max(np.abs(fa - ds["f_cmd"].values)) > 1.0  # it lags
    assert int(ds["status"]) == 0
    # the law itself: (f_cmd − f)/T, clipped to ±rate
    r = np.asarray(th.rate(np.array([10.0, -100.0, 0.0, 1.0, 0.0]), np.zeros(5)))
    np.testing.assert_allclose(r, [200.0, -400.0, 0.0, 20.0, 0.0])


def test_no_thrusters_keeps_the_loop():
    from ptauv.sim.dynamics import initial_state

    scn = _base()
    assert initial_state(scn).thr == ()
    assert "f_cmd" not in simulate(scn, SimConfig(dt=1e-3, t_final=0.1, log_interval=0.01))


@pytest.mark.parametrize("extra,fragment", [
    ({"observer": {"kind": "paper"}}, "implementable observer"),
    ({"actuator": {"fault": {"k": [0.2, 0, 0, 0, 0], "tau_a": [0] * 5}}}, "actuator.fault"),
    ({"thrusters": {"layout": "auv8", "fault": {"loss": [0.5] * 7}}}, "thrusters.fault.loss"),
    ({"thrusters": {"layout": "auv8", "fault": {"loss": [1.5] + [0.0] * 7}}},
     "thrusters.fault.loss"),
    ({"thrusters": {"layout": "nope"}}, "no layout file"),
    ({"thrusters": {"layout": "auv8", "matrix": [[1.0]]}}, "exactly one of"),
    ({"thrusters": {"layout": "auv8", "bogus": 1}}, "thrusters.bogus"),
])
def test_invalid_thruster_tables(extra, fragment):
    data = {"base": "case1_ic1_tc15_levant",
            "actuator": {"fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}},
            "thrusters": {"layout": "auv8"}}
    for key, val in extra.items():
        data[key] = val if key != "actuator" else val
    with pytest.raises(ScenarioError, match=fragment.replace(".", r"\.")):
        parse_scenario(data)


def test_thrusters_table_round_trips(tmp_path):
    import tomllib

    data = {"base": "case1_ic1_tc15_levant",
            "actuator": {"fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}},
            "thrusters": {"layout": "auv8", "fault_aware": True, "detection_delay": 0.3,
                          "weight": [1, 1, 2, 2, 2, 2, 2, 2],
                          "fault": {"loss": [0, 0, 0.5, 0, 0, 0, 0, 0]}}}
    spec = parse_scenario(data)
    again = parse_scenario(tomllib.loads(spec.to_toml()))
    a, b = spec.scenario.thrusters, again.scenario.thrusters
    for name in ThrusterSystem.ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.names == b.names and b.fault_aware and b.detection_delay == 0.3


@pytest.mark.slow
def test_sweep_with_thrusters(tmp_path):
    """A sweep over a thruster scenario runs (initial states sampled); per-DOF fault draws are
    refused at load with a message, not at run time."""
    import textwrap

    from ptauv.sweep import SweepError, load_sweep, run_sweep

    (tmp_path / "thr.toml").write_text(textwrap.dedent("""
        base = "case1_ic1_tc15_levant"
        [actuator.fault]
        k = [0.0, 0.0, 0.0, 0.0, 0.0]
        tau_a = [0.0, 0.0, 0.0, 0.0, 0.0]
        [thrusters]
        layout = "auv8"
        """))
    sweep = textwrap.dedent("""
        base = "thr.toml"
        runs = 3
        chunk_size = 3
        t_final = 1.0
        [sample.initial]
        kind = "box"
        half_width = [0.1, 0.1, 0.01, 0.01, 0.01]
        """)
    (tmp_path / "sw.toml").write_text(sweep)
    table = run_sweep(load_sweep(tmp_path / "sw.toml"), tmp_path / "out", workers=0,
                      progress=False, log=lambda s: None)
    assert len(table) == 3 and (table["status"] == 0).all()
    (tmp_path / "bad.toml").write_text(sweep + textwrap.dedent("""
        [sample.fault]
        k = { low = [0, 0, 0, 0, 0], high = [0.1, 0.1, 0.1, 0.1, 0.1] }
        """))
    with pytest.raises(SweepError, match="per thruster"):
        load_sweep(tmp_path / "bad.toml")


def test_layout_file_is_relative_to_the_file_that_names_it(tmp_path):
    """`layout = "my.toml"` is found next to the scenario file that says it, also when that
    file is another file's base."""
    from ptauv.scenario import load_scenario

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "my.toml").write_text(
        "matrix = [[1,0,0,0,0],[0,1,0,0,0],[0,0,1,0,0],[0,0,0,1,0],[0,0,0,0,1]]\n"
        "f_min = [-50, -100, -100, -50, -50]\nf_max = [50, 100, 100, 50, 50]\n")
    (tmp_path / "a" / "scn.toml").write_text(
        'base = "case1_ic1_tc15_levant"\n[actuator.fault]\nk = [0.0, 0.0, 0.0, 0.0, 0.0]\n'
        'tau_a = [0.0, 0.0, 0.0, 0.0, 0.0]\n[thrusters]\nlayout = "my.toml"\n')
    (tmp_path / "b" / "child.toml").write_text('base = "../a/scn.toml"\nname = "child"\n')
    for path in (tmp_path / "a" / "scn.toml", tmp_path / "b" / "child.toml"):
        th = load_scenario(path).scenario.thrusters
        np.testing.assert_array_equal(th.B, np.eye(5))
