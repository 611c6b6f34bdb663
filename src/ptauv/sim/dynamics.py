"""The closed loop's right-hand side (SPEC sections 1, 3, 6–8): from the state at time t, what
the controller and observer see, the command, the actuation and faults, the plant's and the
controller's and observer's state derivatives, and the signals to log.

Optional layers (:data:`ptauv.sim.scenario.LAYERS`) are branched on in Python, so a scenario
without them traces to exactly the program without them.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from ..control import pt
from ..control.discrete import Command, actuate
from ..control.signals import Signals, from_state
from ..model.actuators import lumped_disturbance, solve_fault_loop
from ..model.currents import ground_acceleration, ground_velocity
from ..model.mismatch import model_lumped_disturbance
from ..model.plant import J_mul, nominal_forces, trig
from .oracle import solve_oracle_loop
from .scenario import Scenario
from .state import LoopState


def _sources(scn: Scenario, t: Array, eta: Array) -> tuple[Any, Any, Array]:
    """The transcendental inputs of one closed-loop evaluation: sin/cos of the attitude, the
    reference and the disturbance at time t [s].

    They are evaluated behind a conditional whose predicate is always true (t == t; the other
    branch, NaN, is taken only for a NaN time). A conditional is a boundary XLA's fusion cannot
    cross, so each sine and cosine is computed once per evaluation and read by every kernel
    that needs it. Without it XLA's CPU fusion, which treats sin/cos as cheap, recomputes them
    inside each consuming kernel: 23 sin/cos calls per run per RK4 stage instead of 4 (Case 1),
    a quarter of a batch's run time in libm (``benchmarks/RESULTS.md``).
    """

    def f(t_: Array, e: Array) -> tuple[Any, Any, Array]:
        d = jnp.broadcast_to(scn.disturbance(t_), e.shape)  # as is when per DOF already
        return trig(e), scn.vehicle.lift_reference(scn.reference(t_), scn.reference), d

    def nan(t_: Array, e: Array) -> tuple[Any, Any, Array]:
        return jax.tree_util.tree_map(lambda a: a * jnp.nan, f(t_, e))

    return jax.lax.cond(t == t, f, nan, t, eta)


def signals(scn: Scenario, t: Array, eta: Array, nu: Array) -> Signals:
    """What the controller and observer see at time t [s] for plant state (η, ν)."""
    return _signals(t, eta, nu, *_sources(scn, t, eta)[:2])


def _signals(t: Array, eta: Array, nu: Array, tr: Any, ref: Any, dt: float = 0.0) -> Signals:
    return from_state(t, eta, nu, ref, tr, dt)


def initial_state(scn: Scenario) -> LoopState:
    """Closed-loop state at t = 0: plant, controller and observer parts."""
    eta = jnp.asarray(scn.eta0, dtype=float)
    nu = jnp.asarray(scn.nu0, dtype=float)
    sig = signals(scn, jnp.asarray(0.0), eta, nu)
    model = scn.control_model()
    th = scn.thrusters
    thr = jnp.zeros(th.n, dtype=float) if th is not None and th.dynamics else ()
    return LoopState(eta, nu, scn.controller.init_state(sig, model),
                     scn.observer.init_state(sig, model), thr)


def closed_loop(scn: Scenario, t: Array, X: LoopState, vc: Any = (), meas: Any = (),
                held: Command | None = None, dt: float = 0.0
                ) -> tuple[LoopState, dict[str, Array]]:
    """d X / dt and the logged signals at (t, X).

    Continuous-time control (``held`` is ``None``): the controller and the observer are
    evaluated here and their states have derivatives. Sampled control: ``held`` is the
    :class:`~ptauv.control.discrete.Command` the discrete controller issued at the last sample;
    only the plant moves (the controller's and observer's states have zero derivative: they
    are updated at the samples by :meth:`~ptauv.control.discrete.DiscreteController.step`).
    ``vc``: the ocean current V_c [m/s, NED] over this step (with ``scn.current``); then X.nu is
    the velocity relative to the water, ν_r, and the controller and observer see the velocity
    over ground (:mod:`ptauv.model.currents`). ``meas``: the held measurement (with
    ``scn.sensors``): the controller and the observer see it instead of the state
    (:mod:`ptauv.model.sensors`); the plant and the logged ``eta_e`` use the true state.
    ``dt``: the integration step [s] the controller and observer see (:attr:`Signals.dt`; 0:
    continuous time, e.g. a python-control or SciPy integrator).
    """
    veh, act = scn.vehicle, scn.actuator
    # what the controller and observer compute with: the vehicle, or their model of it
    model = scn.control_model()
    eta, nu = X.eta, X.nu  # with a current, nu is ν_r
    current = scn.current is not None
    th = scn.thrusters
    with jax.named_scope("signals"):
        tr, ref, d = _sources(scn, t, eta)
        nu_g = ground_velocity(tr, nu, vc) if current else nu
        if scn.sensors is None:
            sig = _signals(t, eta, nu_g, tr, ref, dt)
        else:  # the controller and observer see the measurement
            n = eta.shape[-1]
            sig = _signals(t, meas[:n], meas[n:], trig(meas[:n]), ref, dt)
    thr_logs: dict[str, Array] = {}
    if held is None:
        tau_max = jnp.asarray(act.tau_max)
        with jax.named_scope("observer_estimate"):
            F_known = scn.observer.estimate(X.obs, sig, model)
        with jax.named_scope("controller_command"):
            tau_c, outs = scn.controller.command(X.ctrl, sig, model, F_known)
        if scn.observer.oracle:
            k, tau_a = act.fault.at(t)
            if scn.controller.affine_in_estimate:
                # τ = τ_pre − f_l(τ) = τ_pre + k sat(τ) + τ_a − d  →  closed form per DOF
                tau_c = solve_fault_loop(tau_c + tau_a - d, k, tau_max)
            else:
                tau_c, outs = solve_oracle_loop(scn, X, sig, F_known, tau_c, outs, d, t)
        # without thrusters, τ_c, sat(τ_c) and f_l are each computed once in a batch's fast
        # form (pt.materialized): the saturation, fault and disturbance arithmetic was
        # otherwise recomputed inside every kernel reading them (Case 1: −21 % per run-step,
        # bit for bit; with thrusters, where the allocation dominates, not faster: not used)
        tau_c = pt.materialized(tau_c) if th is None else tau_c
        # with thrusters, τ_alloc (the allocation of sat(τ_c)) replaces sat(τ_c) from here on
        tau_box, tau_sat, f_cmd = actuate(tau_c, act.tau_max, th, t)
        if th is not None:
            thr_logs = {"f_cmd": f_cmd, "tau_box": tau_box, "tau_alloc": tau_sat}
    else:  # sampled: the discrete controller's held command
        tau_c, tau_sat, F_known, outs = held.tau, held.tau_applied, held.F_r, held.outputs
        if th is not None:
            f_cmd = held.f
            thr_logs = {"f_cmd": f_cmd, "tau_box": held.tau_box, "tau_alloc": tau_sat}
    thr_dot: Any = ()
    if th is None:
        tau_sat = pt.materialized(tau_sat)
        f_l = pt.materialized(lumped_disturbance(act, tau_sat, d, t))
    else:  # the thrust the thrusters develop and deliver
        f_dev = X.thr if th.dynamics else f_cmd
        f_act = th.actual(f_dev, t)
        tau_thr = jnp.asarray(th.B) @ f_act
        thr_logs.update(f_actual=f_act, tau_fault=tau_thr - tau_sat)
        if th.dynamics:
            thr_dot = th.rate(f_cmd, X.thr)
        f_l = tau_thr - tau_sat + d
    F_r = F_known + f_l if scn.observer.oracle else F_known
    tau_act = tau_sat + f_l
    nud = veh.M_inv_mul(tau_act - nominal_forces(veh, tr, nu))
    eta_dot = J_mul(tr, nu_g)  # = J ν_r + [V_c; 0; 0] with a current
    if current:  # the disturbance as the controller's model of the ground velocity sees it
        nud_g = ground_acceleration(eta, eta_dot, nud, vc)
        f_l = model_lumped_disturbance(model, tr, nu_g, nud_g, tau_sat)
    elif scn.controller_model is not None:  # the disturbance as the controller's model sees it
        f_l = model_lumped_disturbance(model, tr, nu, nud, tau_sat)
    if held is None:
        with jax.named_scope("controller_rate"):
            cd = scn.controller.state_derivative(X.ctrl, sig, model, tau_c, tau_sat, F_r, outs)
        with jax.named_scope("observer_rate"):
            od = scn.observer.state_derivative(X.obs, sig, model, tau_sat, f_l)
    else:
        cd = jax.tree_util.tree_map(jnp.zeros_like, X.ctrl)
        od = jax.tree_util.tree_map(jnp.zeros_like, X.obs)
    dX = LoopState(eta_dot, nud, cd, od, thr_dot)
    logged = {"eta_d": sig.eta_d, "eta_e": sig.eta_e, "tau_c": tau_c, "tau_sat": tau_sat,
              "tau_act": tau_act, "F_r": F_r, "f_l": f_l, "d": d, **outs, **thr_logs}
    if current:
        logged.update(nu=nu_g, nu_r=nu, current=vc)
    if scn.sensors is not None:
        n = eta.shape[-1]
        logged.update(eta_e=eta - sig.eta_d, eta_meas=meas[:n], nu_meas=meas[n:])
    return dX, logged


def true_measurement(scn: Scenario, X: LoopState, vc: Any = ()) -> Array:
    """The true [η, ν] of state X, ν the velocity over ground (ν_r + Rᵀ V_c with a current)."""
    nu = ground_velocity(trig(X.eta), X.nu, vc) if scn.current is not None else X.nu
    return jnp.concatenate([X.eta, nu])


def measured(scn: Scenario, X: LoopState, vc: Any = (), meas: Any = ()) -> Array:
    """What the discrete controller is given at a sample: the held sensor measurement, or (no
    ``[sensors]``) :func:`true_measurement`."""
    return meas if scn.sensors is not None else true_measurement(scn, X, vc)
