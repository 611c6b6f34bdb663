"""python-control adapters (ptauv.interop.python_control, docs/python_control.md) against the
real library: the interconnected discrete system against ptauv's sampled run, the exact
Jacobians against control.linearize's finite differences, the LQR design and the ``linear``
controller block it ships as."""

import dataclasses
import math

import control
import jax.numpy as jnp
import numpy as np
import pytest
from _cases import levant_case1, thrusters_current_delay

import ptauv
from ptauv.blocks import ParameterError
from ptauv.control import PaperObserver
from ptauv.interop.python_control import (
    closed_loop_system,
    controller_system,
    linearize,
    lqr_controller,
    plant_jacobian,
    plant_system,
    tracking_error_jacobian,
    tracking_error_system,
)
from ptauv.model import FaultSchedule
from ptauv.model.currents import OceanCurrent
from ptauv.model.plant import J_inv_mul, tracking_error_rate, trig
from ptauv.model.sensors import SensorSet


def _thrusters_current_delay():
    return thrusters_current_delay(), ptauv.SimConfig(t_final=1.0, log_interval=0.05,
                                                      control_period=0.05, control_delay=True)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["smc_levant_50hz", "backstepping_ptsmo_thrusters_current_delay"])
def test_the_interconnected_system_reproduces_the_sampled_run(case):
    if case == "smc_levant_50hz":
        scn = levant_case1()
        cfg = ptauv.SimConfig(t_final=2.0, log_interval=0.02, control_period=0.02)
    else:
        scn, cfg = _thrusters_current_delay()
    cl = closed_loop_system(scn, cfg)
    res = control.input_output_response(cl.system, cl.timepts, 0, cl.initial_state)
    ds = ptauv.simulate(scn, cfg)  # logged at the samples (log_interval = control_period)
    n = 5
    assert res.outputs.shape == (3 * n, len(ds.time))
    # the same compiled pieces (plant_steps, step/start) called from python-control's loop
    # instead of the simulator's scan: measured 0 (SMC) and 4e-17 m, 1.4e-16 m/s (thrusters,
    # current, delay); 1e-12 allows XLA to fuse the two programs differently
    np.testing.assert_allclose(res.outputs[:n].T, ds.eta.values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.outputs[n:2 * n].T, ds.nu.values, rtol=0, atol=1e-12)
    # τ_c of up to ~230 N: measured 0 and 7e-14 N apart
    np.testing.assert_allclose(res.outputs[2 * n:].T[:-1], ds.tau_c.values[:-1], rtol=0,
                               atol=1e-10)
    if cfg.control_delay:
        assert np.all(res.outputs[2 * n:, 0] == 0.0)  # nothing computed before the first sample


def _point(scn):
    x = np.r_[np.asarray(scn.eta0), 0.3, -0.1, 0.05, 0.02, 0.1]
    return x, np.array([10.0, -20.0, 5.0, 3.0, -2.0]), 7.3


def _central(f, x, eps):
    return np.stack([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(x.size)], 1)


def test_exact_plant_jacobian_agrees_with_control_linearize():
    scn = ptauv.Scenario()
    x, u, t = _point(scn)
    sys_ = plant_system(scn)
    A, B = plant_jacobian(scn, x, u, t)
    fd = control.linearize(sys_, x, u, t=t)  # forward differences, eps = 1e-6
    # forward differences are off by eps·f''/2: measured max |ΔA| = 1.9e-5 (4.9e-6 of max |A|),
    # max |ΔB| = 3.5e-11 (B is constant in u inside the limits)
    assert np.abs(fd.A - A).max() < 5e-5 * np.abs(A).max()
    assert np.abs(fd.B - B).max() < 1e-8 * np.abs(B).max()
    # central differences (error ∝ eps²) close the gap: the residual is truncation, not ours
    cen = _central(lambda xx: sys_._rhs(t, xx, u), x, 1e-5)
    assert np.abs(cen - A).max() < 1e-8 * np.abs(A).max()
    lin = linearize(scn, x, u, t)
    np.testing.assert_array_equal(lin.A, A)
    np.testing.assert_array_equal(lin.C, np.eye(10))  # outputs: the state (no current)
    assert lin.input_labels == [f"tau_{b}" for b in "uvwqr"]
    assert lin.output_labels == ["x", "y", "z", "theta", "psi", "u", "v", "w", "q", "r"]
    # outside the limits the saturation's slope is 0: that column of B vanishes
    _, Bsat = plant_jacobian(scn, x, u * np.array([10.0, 1, 1, 1, 1]), t)
    assert np.all(Bsat[:, 0] == 0.0) and np.all(Bsat[:, 1:] == B[:, 1:])


def test_disturbance_as_an_input_is_the_scenarios_disturbance():
    scn = ptauv.Scenario()
    x, u, t = _point(scn)
    own = plant_system(scn)
    ext = plant_system(scn, disturbance="input")
    assert ext.input_labels[5:] == [f"d_{b}" for b in "uvwqr"]
    d = np.broadcast_to(np.asarray(scn.disturbance(jnp.asarray(t))), (5,))
    assert np.abs(d).max() > 0.4
    np.testing.assert_allclose(ext._rhs(t, x, np.r_[u, d]), own._rhs(t, x, u), rtol=0,
                               atol=1e-15)
    # and on the sampled plant: ZOH over 20 ms with d held = 20 classical RK4 steps of the
    # continuous plant with the same held inputs (written out here in NumPy)
    zoh = plant_system(scn, period=0.02, disturbance="input")
    cont = ext
    uu = np.r_[u, d]
    xk, h = x.copy(), 1e-3
    for i in range(20):
        t0 = 0.02 * 7 + i * h
        k1 = cont._rhs(t0, xk, uu)
        k2 = cont._rhs(t0 + h / 2, xk + h / 2 * k1, uu)
        k3 = cont._rhs(t0 + h / 2, xk + h / 2 * k2, uu)
        k4 = cont._rhs(t0 + h, xk + h * k3, uu)
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(zoh._rhs(0.02 * 7, x, uu), xk, rtol=0, atol=1e-13)
    assert np.abs(zoh._rhs(0.14, x, uu) - zoh._rhs(0.14, x, np.r_[u, 0 * d])).max() > 1e-5


def test_tracking_error_linearisation_along_the_reference():
    scn = ptauv.Scenario()
    es = tracking_error_system(scn)
    for t in (0.0, 12.5, 40.0):
        ref = scn.reference(jnp.asarray(t))
        assert np.abs(np.asarray(tracking_error_rate(scn.vehicle, ref, jnp.zeros(10),
                                                     jnp.zeros(5)))).max() < 1e-15  # equilibrium
        A, B = tracking_error_jacobian(scn, t)
        fd = control.linearize(es, np.zeros(10), np.zeros(5), t=t)
        assert np.abs(fd.A - A).max() < 5e-5 * np.abs(A).max()  # measured 1.9e-5 of 2.0
        assert np.abs(fd.B - B).max() < 1e-8 * np.abs(B).max()
        np.testing.assert_array_equal(A[:5], np.hstack([np.zeros((5, 5)), np.eye(5)]))
    # B's lower block is J M⁻¹ at the reference (ψ_d = θ_d = 0 there: M⁻¹)
    M_inv = np.stack([np.asarray(scn.vehicle.M_inv_mul(e)) for e in jnp.eye(5)], 1)
    np.testing.assert_allclose(B[5:], M_inv, rtol=1e-14)


def _bryson():
    Q = np.diag(np.r_[np.full(5, 1 / 0.1**2), np.full(5, 1 / 0.2**2)])
    return Q, np.diag(1 / np.asarray(ptauv.PAPER_TAU_MAX) ** 2)


def test_the_linear_blocks_default_gains_are_the_documented_lqr_design():
    scn = ptauv.Scenario()
    lqr, poles = lqr_controller(scn, *_bryson(), t=0.0)
    default = ptauv.LinearStateFeedback()
    np.testing.assert_allclose(default.kp, lqr.kp, rtol=1e-5, atol=1e-9)  # 6 digits
    np.testing.assert_allclose(default.kd, lqr.kd, rtol=1e-5, atol=1e-9)
    assert poles.real.max() < -1.9
    # the reference moves: the frozen-time closed loop stays stable over one revolution
    K = np.hstack([np.asarray(lqr.kp), np.asarray(lqr.kd)])
    for t in np.linspace(0, 2 * math.pi / 0.1, 9):
        A, B = tracking_error_jacobian(scn, t)
        assert np.linalg.eigvals(A - B @ K).real.max() < -1.5, t
    with pytest.raises(ParameterError, match="Q"):
        lqr_controller(scn, np.eye(5), np.eye(5))


@pytest.mark.slow
def test_linear_feedback_tracks_exactly_from_the_reference_and_recovers_from_an_error():
    """With the exact model, no disturbance, healthy actuators and observer ``none``, the
    feed-forward makes the reference a solution (the error stays at rounding), and a small
    initial error decays at the design's rate (slowest closed-loop eigenvalue ≈ −2 /s)."""
    ref0 = ptauv.Spiral()(jnp.asarray(0.0))
    nu_d0 = np.asarray(J_inv_mul(trig(ref0[0]), ref0[1]))
    base = ptauv.Scenario(controller=ptauv.LinearStateFeedback(), observer=ptauv.NoObserver(),
                          disturbance=ptauv.NoDisturbance(),
                          actuator=ptauv.ActuatorParams(fault=FaultSchedule.healthy()),
                          eta0=tuple(np.asarray(ref0[0])), nu0=tuple(nu_d0))
    cfg = ptauv.SimConfig(t_final=5.0, log_interval=0.5)
    exact = ptauv.simulate(base, cfg)
    assert np.abs(exact.eta_e.values).max() < 1e-12
    e0 = np.array([2e-3, -1e-3, 1e-3, 2e-3, -2e-3])
    moved = dataclasses.replace(base, eta0=tuple(np.asarray(ref0[0]) + e0))
    err = np.abs(ptauv.simulate(moved, cfg).eta_e.values)
    assert err[0].max() == pytest.approx(2e-3)
    assert err[-1].max() < np.abs(e0).max() * 10 * math.exp(-1.9 * 5.0)


def test_linear_block_validation_names_the_field():
    with pytest.raises(ParameterError, match="kp.*square"):
        ptauv.LinearStateFeedback(kp=np.ones((5, 4)))
    with pytest.raises(ParameterError,
                       match=r"controller.kd = .*shape \(4, 4\).*5 values, one per DOF"):
        ptauv.Scenario(controller=ptauv.LinearStateFeedback(kd=np.ones((4, 4))))


def test_adapter_inputs_are_validated_by_name():
    scn = levant_case1()
    with pytest.raises(ParameterError, match="disturbance"):
        plant_system(scn, disturbance="wind")
    with pytest.raises(ParameterError, match="period.*multiple"):
        plant_system(scn, period=0.0125, dt=0.01)
    with pytest.raises(ParameterError, match="sensors"):
        plant_system(dataclasses.replace(scn, sensors=SensorSet()))
    with pytest.raises(ParameterError, match="current.model"):
        plant_system(dataclasses.replace(scn, current=OceanCurrent(model="gauss_markov")))
    with pytest.raises(ParameterError, match="simulation.control_period"):
        controller_system(scn, ptauv.SimConfig(t_final=1.0))
    x, u, _ = _point(scn)
    with pytest.raises(ParameterError, match="x = .*10 finite values"):
        plant_jacobian(scn, x[:5], u)
    with pytest.raises(ParameterError, match="u = .*5 finite values"):
        plant_jacobian(scn, x, np.r_[u, u])
    with pytest.raises(ParameterError, match="u = .*d_u"):
        plant_jacobian(scn, x, u, disturbance="input")
    Q, R = _bryson()
    with pytest.raises(ParameterError, match="Q = .*symmetric"):
        lqr_controller(scn, Q + np.triu(np.ones((10, 10)), 1), R)
    with pytest.raises(ParameterError, match="R = .*positive definite"):
        lqr_controller(scn, Q, 0 * R)
    with pytest.raises(ParameterError, match="Q = .*semi-definite"):
        lqr_controller(scn, -Q, R)
    with pytest.raises(ParameterError, match="simulation.control_period"):  # the oracle
        controller_system(dataclasses.replace(scn, observer=PaperObserver()),
                          ptauv.SimConfig(t_final=1.0, control_period=0.02))


def test_the_lqr_design_example_runs_and_says_what_the_docs_say(capsys):
    import pathlib
    import runpy

    path = pathlib.Path(__file__).parents[1] / "examples" / "lqr_design.py"
    runpy.run_path(str(path), run_name="__main__")
    out = capsys.readouterr().out
    assert "max |ΔA| = 1.9e-05" in out  # docs/python_control.md quotes these numbers
    assert "over one revolution: -1.978 1/s" in out
    assert "the block's default gains are this design (to 6 significant digits): True" in out


@pytest.mark.slow
def test_the_six_dof_bluerov2_plant_with_thrusters():
    """Any shipped vehicle: the BlueROV2 Heavy (6 DOF, 8 thrusters allocated inside the plant)
    has its own signal names, and its exact Jacobian agrees with finite differences."""
    scn = ptauv.load_scenario("bluerov2_heavy").scenario
    sys_ = plant_system(scn)
    assert sys_.output_labels == ["x", "y", "z", "phi", "theta", "psi",
                                  "u", "v", "w", "p", "q", "r"]
    assert sys_.input_labels == [f"tau_{b}" for b in "uvwpqr"]
    x = np.r_[np.asarray(scn.eta0), 0.2, -0.1, 0.05, 0.02, -0.03, 0.1]
    u = np.array([5.0, -3.0, 2.0, 0.5, -0.4, 0.3])  # inside what the thrusters can deliver
    A, B = plant_jacobian(scn, x, u, 3.0)
    fd = control.linearize(sys_, x, u, t=3.0)
    assert np.abs(fd.A - A).max() < 5e-5 * np.abs(A).max()
    assert np.abs(fd.B - B).max() < 1e-5 * np.abs(B).max()
    # inside the thrusters' envelope the allocation delivers τ: B is M⁻¹ in the ν rows
    M_inv = np.stack([np.asarray(scn.vehicle.M_inv_mul(e)) for e in jnp.eye(6)], 1)
    np.testing.assert_allclose(B[6:], M_inv, rtol=1e-6, atol=1e-9)


def test_a_file_gives_the_linear_gain_as_one_matrix_K(tmp_path):
    from ptauv.scenario import ScenarioError, load_scenario

    K = np.hstack([np.diag([500.0, 1000, 1000, 500, 500]), np.diag([300.0, 600, 600, 300, 300])])
    K[0, 4] = 2.5  # an off-diagonal entry survives the split
    rows = ", ".join("[" + ", ".join(f"{v:g}" for v in r) + "]" for r in K)
    f = tmp_path / "k.toml"
    f.write_text(f'[controller]\nkind = "linear"\nK = [{rows}]\n')
    ctrl = load_scenario(f).scenario.controller
    np.testing.assert_array_equal(ctrl.kp, K[:, :5])
    np.testing.assert_array_equal(ctrl.kd, K[:, 5:])
    for bad, field in (("K = [[1, 2], [3, 4]]", "K = 'a matrix of shape \\(2, 2\\)'"),
                       ("K = [[1, 2, 3], [4]]", "K = 'rows of different lengths'"),
                       (f"K = [{rows}]\nkp = [[1.0]]", "K = 'given with kp'")):
        f.write_text(f'[controller]\nkind = "linear"\n{bad}\n')
        with pytest.raises(ScenarioError, match=f"controller.{field}"):
            load_scenario(f)
