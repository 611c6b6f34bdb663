"""The discrete-time controller API (``ptauv.control.discrete``) and the simulator's sampled mode
built on it: a plain Python loop reproduces the simulator, held-input semantics, delay,
refusals, batches."""

import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _cases import thrusters_current_delay
from typer.testing import CliRunner

import ptauv
from ptauv.blocks import ParameterError
from ptauv.cli import app
from ptauv.control import (
    ComputedTorquePD,
    ComputedTorquePID,
    LevantObserver,
    NoObserver,
    PaperObserver,
)
from ptauv.control.discrete import DiscreteController, init, start, step
from ptauv.scenario import ScenarioError, parse_scenario
from ptauv.sim.dynamics import measured
from ptauv.sim.results import simulate, simulate_batch
from ptauv.sim.sampled import discrete_controller, plant_period
from ptauv.sim.state import LoopState

ROOT = Path(__file__).resolve().parents[1]
_vehicle = jax.jit(plant_period, static_argnums=1)


def _plain_loop(scn, cfg):
    """What a vehicle's control node does: at each sample, measure, step(), hold the command;
    the vehicle (ptauv's plant, alone) moves for one period. Returns η and τ_c per sample."""
    dc = discrete_controller(scn, cfg)
    th = scn.thrusters
    thr = jnp.zeros(th.n) if th is not None and th.dynamics else ()
    x = LoopState(jnp.asarray(scn.eta0), jnp.asarray(scn.nu0), (), (), thr)
    vc = scn.current.initial() if scn.current is not None else ()
    n = round(cfg.t_final / cfg.control_period)
    etas, taus = [np.asarray(x.eta)], []
    for i in range(n):
        t = i * cfg.control_period
        y = measured(scn, x, vc)
        if i == 0:
            command, state = start(dc, y, scn.reference(t), t)
        else:
            command, state = step(dc, state, y, scn.reference(t), t)
        x = _vehicle(scn, cfg, x, command, i * cfg.control_every)
        etas.append(np.asarray(x.eta))
        taus.append(np.asarray(command.tau))
    return np.asarray(etas), np.asarray(taus)


def _levant_case1(**kw):
    return ptauv.Scenario(observer=LevantObserver(), **kw)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["smc_levant_50hz", "backstepping_ptsmo_thrusters_current_delay"])
def test_plain_python_loop_reproduces_the_sampled_simulator(case):
    if case == "smc_levant_50hz":
        scn = _levant_case1()
        cfg = ptauv.SimConfig(t_final=6.0, log_interval=0.02, control_period=0.02)
    else:
        scn = thrusters_current_delay()
        cfg = ptauv.SimConfig(t_final=4.0, log_interval=0.05, control_period=0.05,
                              control_delay=True)
    etas, taus = _plain_loop(scn, cfg)
    ds = simulate(scn, cfg)
    np.testing.assert_allclose(etas, ds.eta.values, rtol=0, atol=1e-12)
    # forces of up to ~30 N from two separately compiled programs, whose RK4 loops XLA fuses
    # differently: 1.0e-12 N apart at most (measured 2026-12-17), so 1e-11 N (3e-13 relative)
    np.testing.assert_allclose(taus, ds.tau_c.values[:-1], rtol=0, atol=1e-11)
    if cfg.control_delay:
        assert np.all(taus[0] == 0.0)  # nothing computed yet before the first sample
        assert np.any(taus[1] != 0.0)


@pytest.mark.slow
def test_with_sensors_the_simulator_calls_step_on_the_held_measurement():
    """Replay: the logged measurement at each sample, fed to step(), gives the logged command."""
    spec = parse_scenario({"base": "case1_ic1_tc15_levant", "sensors": {"seed": 3},
                           "simulation": {"t_final": 3.0, "log_interval": 0.02,
                                          "control_period": 0.02}})
    scn, cfg = spec.scenario, spec.config
    ds = simulate(scn, cfg)
    y = np.concatenate([ds.eta_meas.values, ds.nu_meas.values], axis=1)
    assert np.any(y[:, :5] != ds.eta.values)  # noisy
    dc = discrete_controller(scn, cfg)
    command, state = start(dc, y[0], scn.reference(0.0), 0.0)
    for i, t in enumerate(ds.time.values[:-1]):
        if i:
            command, state = step(dc, state, y[i], scn.reference(t), t)
        np.testing.assert_allclose(command.tau, ds.tau_c.values[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(command.F_r, ds.F_r.values[i], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_shipped_example_reproduces_the_simulator():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "discrete_loop.py")],
                         capture_output=True, text=True, check=True, timeout=600).stdout
    diff = float(re.search(r"η_sim\| over .*: (\S+)", out).group(1))
    assert diff <= 1e-12, out


def test_internal_states_integrate_with_held_inputs():
    """PID: the integrator's rate is constant over the period when the measurement, the
    reference and the command are held, so one step adds exactly T·ż(t_k)."""
    scn = ptauv.Scenario(controller=ComputedTorquePID(), observer=NoObserver())
    cfg = ptauv.SimConfig(t_final=1.0, control_period=0.05)
    dc = discrete_controller(scn, cfg)
    y = jnp.asarray([1.2, -0.4, 0.3, 0.05, 0.2, 0.1, 0.0, 0.02, 0.0, 0.01])
    ref = scn.reference(0.3)
    st = init(dc, y, ref, 0.3)
    st = st._replace(ctrl={"z": jnp.asarray([0.1, -0.2, 0.3, 0.0, 0.05])})
    cmd, new = step(dc, st, y, ref, 0.3)
    sig = dc.signals(y, ref, 0.3)
    rate = dc.controller.state_derivative(st.ctrl, sig, dc.model, cmd.tau, cmd.tau_applied,
                                          cmd.F_r, cmd.outputs)
    assert np.any(np.abs(cmd.tau) > np.asarray(dc.tau_max))  # the deficit term is exercised
    np.testing.assert_allclose(new.ctrl["z"], st.ctrl["z"] + 0.05 * rate["z"], rtol=1e-13,
                               atol=1e-15)


@pytest.mark.slow
def test_one_sample_delay_shifts_a_static_law_by_one_sample():
    scn = ptauv.Scenario(controller=ComputedTorquePD(), observer=NoObserver())
    cfg = ptauv.SimConfig(t_final=2.0, log_interval=0.02, control_period=0.02)
    ds = simulate(scn, cfg)
    y = np.concatenate([ds.eta.values, ds.nu.values], axis=1)
    now, late = (discrete_controller(scn, c) for c in
                 (cfg, dataclasses.replace(cfg, control_delay=True)))
    s_now, s_late = init(now, y[0], scn.reference(0.0)), init(late, y[0], scn.reference(0.0))
    prev = np.zeros(5)
    for i, t in enumerate(ds.time.values[:30]):
        c_now, s_now = step(now, s_now, y[i], scn.reference(t), t)
        c_late, s_late = step(late, s_late, y[i], scn.reference(t), t)
        np.testing.assert_array_equal(c_late.tau, prev)
        prev = np.asarray(c_now.tau)
    delayed = simulate(scn, dataclasses.replace(cfg, control_delay=True))
    assert np.all(delayed.tau_c.values[0] == 0.0)
    assert not np.allclose(delayed.eta.values, ds.eta.values)


def test_oracle_observers_are_refused_in_sampled_mode(tmp_path):
    with pytest.raises(ParameterError, match="oracle"):
        DiscreteController(observer=PaperObserver())
    with pytest.raises(ParameterError, match="simulation.control_period.*oracle"):
        simulate(ptauv.Scenario(), ptauv.SimConfig(t_final=0.1, control_period=0.02))
    with pytest.raises(ScenarioError, match=r"simulation.control_period = 0.02 .*'paper' is an"
                                            r" oracle"):
        parse_scenario({"simulation": {"control_period": 0.02}})
    f = tmp_path / "s.toml"
    f.write_text("[simulation]\ncontrol_period = 0.02\nt_final = 1.0\n")
    r = CliRunner().invoke(app, ["run", str(f), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "simulation.control_period" in r.output, r.output
    with pytest.raises(ParameterError, match="control_delay"):
        ptauv.SimConfig(control_delay=True)


def test_default_substeps_keep_the_internal_step_at_most_1ms():
    make = lambda T: DiscreteController.create(ComputedTorquePD(), NoObserver(),
                                               ptauv.VehicleParams(), (50.0,) * 5, T)
    assert make(0.02).substeps == 20 and make(0.0015).substeps == 2
    assert make(0.001).substeps == 1 and make(0.1).substeps == 100
    with pytest.raises(ParameterError, match="substeps"):
        DiscreteController(substeps=0)


@pytest.mark.slow
def test_sampled_batch_equals_single_runs():
    spec = parse_scenario({"base": "case1_ic1_tc15_levant", "sensors": {"seed": 5},
                           "simulation": {"t_final": 2.0, "control_period": 0.02,
                                          "control_delay": True}})
    a = spec.scenario
    b = dataclasses.replace(a, eta0=np.asarray(a.eta0) + 0.3,
                            sensors=dataclasses.replace(a.sensors, seed=6))
    batch = simulate_batch([a, b], spec.config)
    for name, s in (("r0", a), ("r1", b)):
        one = simulate(s, spec.config)
        run = batch.isel(run=int(name[1]))
        for v in ("eta", "tau_c", "F_r", "eta_meas"):
            np.testing.assert_allclose(run[v].values, one[v].values, rtol=0, atol=1e-12,
                                       err_msg=v)
