"""The baseline controllers: tracking, the laws at a known state, anti-windup, continuity."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ptauv
from ptauv import (
    BoundaryLayerSMC,
    ComputedTorquePID,
    NonsingularFastTerminalSMC,
    Scenario,
    SimConfig,
    SuperTwistingSMC,
)
from ptauv.blocks import ParameterError
from ptauv.control.signals import Signals
from ptauv.model.plant import eta_accel, trig
from ptauv.paper import PAPER_ETA0_IC2
from ptauv.sim.metrics import settling_time
from ptauv.sim.results import series, simulate

TOL = (0.01, 0.01, 0.01, 0.005, 0.005)
BASELINES = [ComputedTorquePID(), BoundaryLayerSMC(), NonsingularFastTerminalSMC(),
             SuperTwistingSMC()]


@pytest.mark.parametrize("observer", [ptauv.PaperObserver(), ptauv.PTSMObserver()],
                         ids=["oracle", "ptsmo"])
@pytest.mark.slow
@pytest.mark.parametrize("ctrl", BASELINES, ids=lambda c: c.kind)
def test_tracks_the_spiral_from_ic1_with_the_paper_faults(ctrl, observer):
    """Paper Case 1 conditions (faults, disturbance, saturation) with each observer."""
    ds = simulate(Scenario(controller=ctrl, observer=observer),
                  SimConfig(t_final=20.0, log_interval=0.05))
    e = series(ds, "eta_e")
    st = settling_time(ds.time.values, e, TOL)
    assert np.all(np.isfinite(st)) and np.max(st) < 15.0, st
    assert np.all(np.abs(e[-1]) <= np.asarray(TOL))


# -- each law against an independent hand computation at a known state -------------------------
E = np.array([0.3, -0.2, 0.1, 0.05, -0.04])
DE = np.array([0.1, 0.2, -0.1, 0.02, -0.01])
DDD = np.array([0.01, -0.02, 0.0, 0.003, 0.0])


def _signals():
    eta = jnp.array([1.0, 2.0, -0.5, 0.2, 0.4])
    nu = jnp.array([0.3, -0.1, 0.05, 0.02, -0.03])
    eta_d = eta - E
    return Signals(jnp.asarray(1.0), eta, nu, trig(eta), eta_d, jnp.zeros(5), jnp.asarray(DDD),
                   jnp.asarray(E), jnp.asarray(DE))


def _sgn_pow(x, a):
    return math.copysign(abs(x) ** a, x) if x != 0 else 0.0


def _hand(ctrl, z=None, v=None):
    out = []
    for i in range(5):
        e, de, dd = E[i], DE[i], DDD[i]
        if isinstance(ctrl, ComputedTorquePID):
            a = dd - ctrl.kd[i] * de - ctrl.kp[i] * e - ctrl.ki[i] * z[i]
        elif isinstance(ctrl, BoundaryLayerSMC):
            s = de + ctrl.lam[i] * e
            a = (dd - ctrl.lam[i] * de - ctrl.K[i] * s
                 - ctrl.k_sw[i] * max(-1.0, min(1.0, s / ctrl.phi[i])))
        elif isinstance(ctrl, NonsingularFastTerminalSMC):
            al, be, g1, g2 = ctrl.alpha[i], ctrl.beta[i], ctrl.gamma1, ctrl.gamma2
            s = e + al * _sgn_pow(e, g1) + be * _sgn_pow(de, g2)
            a = (dd - _sgn_pow(de, 2 - g2) * (1 + al * g1 * abs(e) ** (g1 - 1)) / (be * g2)
                 - ctrl.k1[i] * s - ctrl.k2[i] * _sgn_pow(s, ctrl.rho))
        else:
            s = de + ctrl.lam[i] * e
            a = dd - ctrl.lam[i] * de - ctrl.k1[i] * _sgn_pow(s, 0.5) + v[i]
        out.append(a)
    return np.array(out)


@pytest.mark.parametrize("ctrl", BASELINES + [
    ComputedTorquePID(kp=(1, 2, 3, 4, 5), kd=(2, 1, 2, 1, 2), ki=(0.5, 0, 1, 2, 0.1)),
    BoundaryLayerSMC(phi=(1.0, 0.01, 0.1, 0.001, 1.0)),
    NonsingularFastTerminalSMC(gamma1=2.5, gamma2=1.2, rho=0.3, alpha=(0.5,) * 5),
    SuperTwistingSMC(k1=(1, 2, 3, 4, 5))], ids=lambda c: c.kind)
def test_law_at_a_known_state(ctrl):
    """τ_c gives η̈ = a_des (F_r = f_l = 0), and a_des equals the hand-computed law."""
    from ptauv import VehicleParams

    veh = VehicleParams()
    sg = _signals()
    z = np.array([0.2, -0.1, 0.05, 0.01, -0.02])
    v = np.array([0.03, -0.02, 0.01, 0.0, 0.005])
    state = ctrl.init_state(sg, veh)
    if isinstance(ctrl, ComputedTorquePID):
        state = {"z": jnp.asarray(z)}
    if isinstance(ctrl, SuperTwistingSMC):
        state = {"v": jnp.asarray(v)}
    tau, _ = ctrl.command(state, sg, veh, jnp.zeros(5))
    achieved = np.asarray(eta_accel(veh, sg.tr, sg.nu, tau))
    np.testing.assert_allclose(achieved, _hand(ctrl, z, v), rtol=1e-10, atol=1e-12)


def test_pid_integral_stays_bounded_when_saturated():
    """From IC2 the inputs saturate; the back-calculation keeps ∫e far below the windup."""
    cfg = SimConfig(t_final=20.0, log_interval=0.05)

    def run(T_t):
        scn = Scenario(controller=ComputedTorquePID(T_t=T_t), eta0=PAPER_ETA0_IC2)
        ds = simulate(scn, cfg)
        sat = np.abs(series(ds, "tau_c")) > np.asarray(scn.actuator.tau_max)
        return np.max(np.abs(series(ds, "z")), axis=0), sat.any()

    aw, saturated = run(1.0)
    wound, _ = run(1e12)  # tracking gain ≈ 0: no anti-windup
    assert saturated
    assert np.all(np.isfinite(aw))
    assert np.max(aw) < 0.5 * np.max(wound), (aw, wound)


def _max_step(ctrl, dt):
    cfg = SimConfig(dt=dt, t_final=8.0, log_interval=dt, control_period=dt)  # held per step
    # sampled control needs an implementable observer: none (the integral term or the
    # switching absorbs the disturbance), so only the control law shapes τ_c
    ds = simulate(Scenario(controller=ctrl, observer=ptauv.NoObserver()), cfg)
    tc = series(ds, "tau_c")
    late = ds.time.values[1:] > 4.0  # on the sliding surface
    return np.max(np.abs(np.diff(tc, axis=0))[late])


@pytest.mark.slow
def test_super_twisting_command_is_continuous_and_boundary_layer_at_zero_width_is_not():
    st = _max_step(SuperTwistingSMC(), 2e-3) / _max_step(SuperTwistingSMC(), 1e-3)
    hard = BoundaryLayerSMC(phi=(1e-9,) * 5)
    bl = _max_step(hard, 2e-3) / _max_step(hard, 1e-3)
    assert st >= 1.3, st
    assert bl < 1.3, bl


@pytest.mark.parametrize("e, de", [(0.0, 0.0), (0.0, 0.3), (0.2, 0.0), (-0.1, 0.0)])
def test_nftsmc_finite_values_and_gradients_at_zero(e, de):
    c = NonsingularFastTerminalSMC()
    f = lambda a, b: jnp.sum(c.accel(jnp.full(5, a), jnp.full(5, b), jnp.zeros(5))[0])
    val = f(e, de)
    ga, gb = jax.grad(f, argnums=(0, 1))(jnp.asarray(e), jnp.asarray(de))
    assert np.isfinite(float(val)) and np.isfinite(float(ga)) and np.isfinite(float(gb))


def test_nftsmc_exponent_constraints():
    with pytest.raises(ParameterError, match="gamma1"):
        NonsingularFastTerminalSMC(gamma1=1.4, gamma2=1.5)
    with pytest.raises(ParameterError, match="gamma2"):
        NonsingularFastTerminalSMC(gamma2=2.0)


@pytest.mark.parametrize("kind", ["pid", "bl_smc", "nftsmc", "stsmc"])
def test_registered_and_loadable_from_a_file(kind, tmp_path):
    from ptauv.scenario import load_scenario

    assert kind in ptauv.registry.names("controller")
    p = tmp_path / "s.toml"
    p.write_text(f'[controller]\nkind = "{kind}"\n[simulation]\nt_final = 0.5\n')
    spec = load_scenario(p)
    assert spec.scenario.controller.kind == kind and spec.scenario.controller.bound() is None


# -- fair tuning (docs/compare.md) ---------------------------------------------------------------
ALL = BASELINES + [ptauv.ComputedTorquePD()]


@pytest.mark.parametrize("ctrl", ALL, ids=lambda c: c.kind)
def test_bandwidth_scaling_is_a_time_scaling(ctrl):
    """scaled(1) is the identity and scaled(a)·scaled(b) = scaled(a·b) (a time compression)."""
    plain = lambda c: {k: np.asarray(v, dtype=float) for k, v in c.to_dict().items()
                       if k != "kind"}
    for k, v in plain(ctrl.scaled(1.0)).items():
        np.testing.assert_allclose(v, plain(ctrl)[k], rtol=1e-14)
    ab, a_b = plain(ctrl.scaled(6.0)), plain(ctrl.scaled(2.0).scaled(3.0))
    for k in ab:
        np.testing.assert_allclose(a_b[k], ab[k], rtol=1e-12)


@pytest.mark.slow
def test_tuned_presets_settle_like_the_pt_sliding_mode_controller():
    """Each shipped baseline preset, in the fault-free IC1 tuning run, settles within ±10 % of
    the PT sliding-mode controller's settling time (the tuning procedure's criterion)."""
    from ptauv.compare import bandwidth as tuning
    from ptauv.scenario import load_scenario

    target = tuning.reference_settling()
    assert 1.0 < target < 15.0
    for ctrl in ALL:
        spec = load_scenario(tuning.BASELINE_PRESET.format(kind=ctrl.kind))
        assert type(spec.scenario.controller) is type(ctrl)
        t = tuning.settling_times([spec.scenario.controller])[0]
        assert abs(t - target) <= tuning.MATCH * target, (ctrl.kind, t, target)
