"""The simulator: RK4 order, tracking, batch ≡ single, float64, divergence handling, results."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

from ptauv import (
    PAPER_ETA0_IC1,
    ActuatorParams,
    Circle,
    ComputedTorquePD,
    FaultSchedule,
    Line,
    NoObserver,
    Scenario,
    SimConfig,
    SimulationDiverged,
    SinusoidalDisturbance,
    Spiral,
    VehicleParams,
    simulate,
    simulate_batch,
)
from ptauv.sim.results import load, to_csv, to_netcdf

HEALTHY = ActuatorParams(fault=FaultSchedule.healthy())
# these tests were written for the PD baseline without an observer (the default scenario is the
# paper's Case 1 since 0.2.0)
PD = {"controller": ComputedTorquePD(), "observer": NoObserver()}


@pytest.mark.parametrize("ref", [Spiral(), Circle(yaw_tangent=True), Circle(radius=3.0, omega=0.3),
                                 Line(velocity=(0.3, -0.2, 0.05, 0.01, 0.02))])
def test_reference_derivatives_are_analytic(ref):
    for t in (0.0, 1.3, 17.0):
        eta, deta, ddeta = ref(jnp.asarray(t))
        fd1 = jax.jacfwd(lambda s: ref(s)[0])(jnp.asarray(t))
        fd2 = jax.jacfwd(lambda s: ref(s)[1])(jnp.asarray(t))
        np.testing.assert_allclose(deta, fd1, atol=1e-13)
        np.testing.assert_allclose(ddeta, fd2, atol=1e-13)


def test_paper_spiral_values():
    eta, _, _ = Spiral()(jnp.asarray(10.0))
    np.testing.assert_allclose(eta, [2 * math.sin(1.0), 2 * math.cos(1.0), -0.1, 0, 0])


def test_circle_tangent_heading():
    c = Circle(radius=2.0, omega=0.2, yaw_tangent=True)
    for t in (0.0, 3.0, 7.0):
        eta, deta, _ = c(jnp.asarray(t))
        heading = math.atan2(float(deta[1]), float(deta[0]))
        assert math.remainder(float(eta[4]) - heading, 2 * math.pi) == pytest.approx(0, abs=1e-12)


def test_disturbance_paper_default():
    d = SinusoidalDisturbance()(jnp.asarray(2.0))
    expect = [-1.5 * math.sin(1.2), -math.sin(1.0), -2 * math.sin(0.8), -3 * math.cos(0.6),
              -2 * math.sin(0.2)]
    np.testing.assert_allclose(d, expect, rtol=1e-14, atol=1e-15)


@pytest.mark.slow
def test_rk4_fourth_order_convergence():
    """Smooth closed loop (no quadratic damping, no saturation): error ratio ≈ 16 per halving."""
    veh = VehicleParams(X_uu=0.0, Y_vv=0.0, Z_ww=0.0, M_qq=0.0, N_rr=0.0)
    scn = Scenario(vehicle=veh, actuator=ActuatorParams(tau_max=(1e9,) * 5,
                                                        fault=FaultSchedule.healthy()),
                   controller=ComputedTorquePD(kp=(9.0,) * 5, kd=(6.0,) * 5),
                   observer=NoObserver())
    T = 4.0
    final = {}
    for dt in (0.08, 0.04, 0.02, 0.0025):
        ds = simulate(scn, SimConfig(dt=dt, t_final=T, log_interval=T))
        final[dt] = np.concatenate([ds.eta.values[-1], ds.nu.values[-1]])
    e1 = np.linalg.norm(final[0.08] - final[0.0025])
    e2 = np.linalg.norm(final[0.04] - final[0.0025])
    e3 = np.linalg.norm(final[0.02] - final[0.0025])
    assert 12 < e1 / e2 < 20, e1 / e2
    assert 12 < e2 / e3 < 20, e2 / e3


def test_pd_tracks_spiral_from_ic1_without_faults():
    scn = Scenario(**PD, actuator=HEALTHY, eta0=PAPER_ETA0_IC1)
    ds = simulate(scn, SimConfig(t_final=40.0))
    err = np.abs(ds.eta_e.values)
    assert err[0, 0] == pytest.approx(0.5)
    late = err[ds.time.values >= 20.0].max(axis=0)
    # what remains is the forced response to the unobserved disturbance d (no observer here):
    # per DOF, |η_e| ≤ |d_i| / (m_i |k_p − ω² + i k_d ω|), evaluated in the η frame ≈ body frame
    d = SinusoidalDisturbance()
    w = np.asarray(d.omega)
    m = np.asarray(VehicleParams().mass_vector())
    bound = np.abs(np.asarray(d.amplitude)) / (m * np.abs(4.0 - w**2 + 4.0j * w))
    assert np.all(late < 1.15 * bound + 2e-3), (late, bound)
    assert late[:3].max() < 0.015
    assert np.abs(ds.tau_sat.values).max(axis=0) == pytest.approx(
        np.minimum(np.abs(ds.tau_c.values).max(axis=0), HEALTHY.tau_max))
    # initial sway command exceeds its 100 N limit and is saturated
    assert ds.tau_c.values[0, 1] > 100.0 and ds.tau_sat.values[0, 1] == 100.0


def test_results_are_float64_and_have_metadata():
    ds = simulate(Scenario(), SimConfig(t_final=1.0))
    for name in ("eta", "nu", "eta_e", "tau_c", "tau_sat", "F_r", "f_l", "time"):
        assert ds[name].dtype == np.float64, name
    assert ds.attrs["dt"] == 1e-3 and ds.attrs["ptauv_version"]
    assert "vehicle" in ds.attrs["scenarios"]
    assert list(ds.dof.values) == ["x", "y", "z", "theta", "psi"]
    np.testing.assert_allclose(ds.time.values[[0, -1]], [0.0, 1.0])


def _batch_scenarios(n=6):
    rng = np.random.default_rng(7)
    out = []
    for _ in range(n):
        eta0 = np.asarray(PAPER_ETA0_IC1) + rng.uniform(-0.3, 0.3, 5) * [1, 1, 0.1, 0.5, 0.5]
        fault = FaultSchedule(k=rng.uniform(0, 0.3, 5), tau_a=rng.uniform(0, 3, 5),
                              onset=rng.uniform(0, 3, 5), ramp=rng.uniform(0, 1, 5))
        dist = SinusoidalDisturbance(amplitude=rng.uniform(-3, 3, 5))
        ctrl = ComputedTorquePD(kp=rng.uniform(2, 6, 5), kd=rng.uniform(2, 6, 5))
        out.append(Scenario(eta0=eta0, actuator=ActuatorParams(fault=fault), disturbance=dist,
                            controller=ctrl, observer=NoObserver()))
    return out


@pytest.mark.slow
def test_batch_equals_single_runs():
    cfg = SimConfig(t_final=5.0, log_interval=0.05)
    scns = _batch_scenarios()
    batch = simulate_batch(scns, cfg)
    assert batch.sizes["run"] == len(scns)
    for i, s in enumerate(scns):
        single = simulate(s, cfg)
        for var in ("eta", "nu", "tau_c", "tau_sat", "f_l"):
            np.testing.assert_allclose(batch[var].isel(run=i).values, single[var].values,
                                       rtol=0, atol=1e-12)
    assert batch.eta.dtype == np.float64


@pytest.mark.slow
def test_jit_equals_eager():
    from ptauv.sim.engine import simulate_pure

    scn, cfg = _batch_scenarios(1)[0], SimConfig(t_final=0.02, log_interval=0.01)
    with jax.disable_jit():
        eager = simulate_pure(scn, cfg)
    jitted = jax.jit(simulate_pure, static_argnums=1)(scn, cfg)
    np.testing.assert_allclose(eager.logs["eta"], jitted.logs["eta"], atol=1e-12)


def test_pitch_limit_stops_with_time_and_quantity():
    # a reference that asks for 89° of pitch: the controller drives θ through the 85° limit
    scn = Scenario(**PD, eta0=(0, 0, 0, 0.3, 0), actuator=HEALTHY,
                   reference=Line(start=(0, 0, 0, math.radians(89), 0), velocity=(0,) * 5))
    with pytest.raises(SimulationDiverged, match=r"t = .* s: pitch limit in eta\[3\]") as info:
        simulate(scn, SimConfig(t_final=20.0))
    err = info.value
    assert 0 < err.t < 20 and err.reason == "pitch limit"
    assert abs(err.state["eta"][3]) < math.radians(85) + 0.01


def _diverging():
    # an absurd surge disturbance (1e300 N): the quadratic damping overflows to inf
    return Scenario(**PD, disturbance=SinusoidalDisturbance(amplitude=(1e300, 0, 0, 0, 0),
                                                      omega=(1.0,) * 5,
                                                      phase=(math.pi / 2, 0, 0, 0, 0)))


def test_nonfinite_state_stops_with_time_and_quantity():
    with pytest.raises(SimulationDiverged, match="non-finite state in ") as info:
        simulate(_diverging(), SimConfig(dt=0.01, t_final=5.0))
    err = info.value
    assert 0 < err.t < 5.0
    assert np.all(np.isfinite(err.state["eta"]))
    ds = simulate(_diverging(), SimConfig(dt=0.01, t_final=5.0), raise_on_failure=False)
    assert int(ds.status) == 1 and float(ds.fail_time) == pytest.approx(err.t)
    assert np.isnan(ds.eta.values[-1]).all() and np.isfinite(ds.eta.values[0]).all()


def test_batch_flags_failures_and_returns_the_rest():
    cfg = SimConfig(dt=0.01, t_final=5.0)
    good = Scenario(**PD, disturbance=SinusoidalDisturbance(amplitude=(1.0, 0, 0, 0, 0),
                                                      omega=(1.0,) * 5,
                                                      phase=(math.pi / 2, 0, 0, 0, 0)))
    ds = simulate_batch([good, _diverging(), good], cfg, names=["a", "bad", "c"])
    np.testing.assert_array_equal(ds.status.values, [0, 1, 0])
    assert np.isnan(ds.fail_time.values[0]) and ds.fail_time.values[1] > 0
    assert ds.fail_quantity.values[1] != ""
    assert np.isfinite(ds.eta.sel(run="a").values).all()
    np.testing.assert_allclose(ds.eta.sel(run="c").values, simulate(good, cfg).eta.values,
                               atol=1e-12)


def test_batch_rejects_mixed_structures():
    with pytest.raises(ValueError, match="share one structure"):
        simulate_batch([Scenario(), Scenario(reference=Circle())], SimConfig(t_final=0.1))


@pytest.mark.slow
def test_sampled_controller_holds_command():
    cfg = SimConfig(t_final=2.0, log_interval=0.001, control_period=0.02)
    ds = simulate(Scenario(**PD), cfg)
    tau = ds.tau_c.values
    held = tau[:-1].reshape(-1, 20, 5)
    # constant within each period (to rounding: the log re-evaluates the command separately)
    np.testing.assert_allclose(held, np.broadcast_to(held[:, :1, :], held.shape), rtol=1e-13,
                               atol=1e-13)
    assert np.any(np.diff(held[:, 0, 0]) != 0)  # and updated between periods
    cont = simulate(Scenario(**PD), SimConfig(t_final=2.0))
    np.testing.assert_allclose(ds.eta.values[-1], cont.eta.values[-1], atol=0.05)


def test_netcdf_and_csv_round_trip(tmp_path):
    ds = simulate_batch(_batch_scenarios(2), SimConfig(t_final=1.0))
    nc = to_netcdf(ds, tmp_path / "r.nc")
    back = load(nc)
    xr.testing.assert_allclose(back.eta, ds.eta)
    assert back.attrs["scenarios"] == ds.attrs["scenarios"]
    csv = to_csv(ds, tmp_path / "r.csv")
    import pandas as pd

    df = pd.read_csv(csv)
    assert {"run", "time", "eta_e_x", "tau_sat_psi"} <= set(df.columns)
    assert len(df) == 2 * ds.sizes["time"]
    single = to_csv(simulate(Scenario(), SimConfig(t_final=1.0)), tmp_path / "s.csv")
    assert "run" not in pd.read_csv(single).columns


@pytest.mark.slow
def test_shared_leaves_batch_equals_per_run_batch():
    """run_batch(share=True) passes the leaves all runs hold in common once; it computes the
    same runs (to rounding on this smooth PD loop) and detects exactly the varying leaves."""
    from ptauv.blocks import stack
    from ptauv.sim.engine import batch_axes, run_batch

    scns = _batch_scenarios(4)
    batch = stack(scns)
    axes = batch_axes(batch)
    paths = [jax.tree_util.keystr(p) for p, _ in jax.tree_util.tree_flatten_with_path(batch)[0]]
    varying = {p for p, ax in zip(paths, axes) if ax == 0}
    assert varying == {".eta0", ".actuator.fault.k", ".actuator.fault.tau_a",
                       ".actuator.fault.onset", ".actuator.fault.ramp",
                       ".disturbance.amplitude", ".controller.kp", ".controller.kd"}
    forced = batch_axes(batch, varying=[paths.index(".vehicle.m")])
    assert forced[paths.index(".vehicle.m")] == 0
    cfg = SimConfig(dt=0.01, t_final=3.0, log_interval=0.1)
    a = run_batch(batch, cfg, share=True)
    b = run_batch(batch, cfg)
    for key in ("eta", "nu", "tau_c"):
        np.testing.assert_allclose(np.asarray(a.logs[key]), np.asarray(b.logs[key]),
                                   rtol=1e-12, atol=1e-12)
    # a batch of identical runs shares every leaf and still returns one row per run
    same = run_batch(stack([scns[0]] * 3), cfg, share=True)
    assert np.asarray(same.logs["eta"]).shape[0] == 3
    with pytest.raises(ValueError, match="entries"):
        run_batch(batch, cfg, axes=(0,))
