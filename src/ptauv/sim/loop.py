"""The one closed-loop simulator (SPEC section 9).

Classical fixed-step RK4 over the whole closed-loop state (plant η, ν plus the controller's and
the observer's own states), the controller evaluated at every RK4 stage (continuous-time
controller, the paper's setting) or, with ``SimConfig.control_period``, the discrete-time
controller (:mod:`ptauv.control.discrete`): its ``step()`` at each sample, the command held
(zero-order hold) and only the plant integrated between samples. Time advances in
``jax.lax.scan``; batches run under ``jax.vmap``; one compilation per structure (the types and
static options of the scenario's blocks, and the :class:`SimConfig`).

A run stops (freezes its state) at the first step whose state is non-finite or whose pitch reaches
``pitch_limit_deg``; the :class:`SimResult` records the step, the reason and the component.
This module returns plain arrays; :mod:`ptauv.sim.results` turns them into an xarray Dataset.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.flatten_util import ravel_pytree

from ..blocks import (
    DOF_NAMES,
    ParameterError,
    config_block,
    option,
    param,
    pytree_block,
    sub_block,
    to_plain,
)
from ..control.base import Controller, Observer
from ..control.controllers.smc import PTSlidingMode
from ..control.discrete import Command, DiscreteController, DiscreteState, actuate
from ..control.observers.paper import PaperObserver
from ..control.signals import Signals, from_state
from ..integrate import rk4_step
from ..model.actuators import ActuatorParams, lumped_disturbance, solve_fault_loop
from ..model.currents import OceanCurrent, ground_acceleration, ground_velocity
from ..model.disturbances import Disturbance, SinusoidalDisturbance
from ..model.mismatch import ModelMismatch, model_lumped_disturbance
from ..model.params import VehicleParams
from ..model.plant import J_mul, nominal_forces, trig
from ..model.references import Reference, Spiral
from ..model.sensors import SensorSet
from ..model.thrusters import ThrusterSystem
from ..paper import PAPER_ETA0_IC1
from . import online

FAIL_NONE, FAIL_NONFINITE, FAIL_PITCH = 0, 1, 2
FAIL_LABELS = {FAIL_NONE: "ok", FAIL_NONFINITE: "non-finite state", FAIL_PITCH: "pitch limit"}

ORACLE_MAX_ITERATIONS = 40
ORACLE_TOLERANCE = 1e-12
"""The oracle observer's algebraic loop, for controllers not affine in F_r, is solved by fixed-point
iteration τ ← command(F_known + f_l(sat τ)) until the relative change is below ORACLE_TOLERANCE
(contraction ≈ max k for the paper's faults) or ORACLE_MAX_ITERATIONS is reached."""

_ETA_UNITS = ("m", "m", "m", "rad", "rad")
_NU_UNITS = ("m/s", "m/s", "m/s", "rad/s", "rad/s")


@pytree_block
class Scenario:
    """Everything that defines one closed-loop run (all numeric leaves are batchable).

    The default is the paper's Case 1 from initial state 1: the vehicle of Tables 1–2, the
    paper's faults and disturbance, the spiral, the predefined-time sliding-mode controller with
    the paper's auxiliary system and the paper (oracle) observer.

    Attributes:
        vehicle, actuator, disturbance, reference, controller, observer: the blocks.
        eta0: initial η [m, m, m, rad, rad] (NED); nu0: initial ν [m/s, m/s, m/s, rad/s, rad/s].
    """

    vehicle: VehicleParams = sub_block(VehicleParams())
    actuator: ActuatorParams = sub_block(ActuatorParams())
    disturbance: Disturbance = sub_block(SinusoidalDisturbance())
    reference: Reference = sub_block(Spiral())
    controller: Controller = sub_block(PTSlidingMode())
    observer: Observer = sub_block(PaperObserver())
    eta0: Any = param(PAPER_ETA0_IC1, units=_ETA_UNITS, doc="initial η (paper eq 59, state 1)")
    nu0: Any = param((0.0,) * 5, units=_NU_UNITS, doc="initial ν (assumed 0)")
    controller_model: ModelMismatch | None = sub_block(None)
    """The controller's and observer's model of the vehicle (``None``: the exact vehicle, and
    the compiled loop is the one without this layer)."""
    thrusters: ThrusterSystem | None = sub_block(None)
    """Thruster allocation, per-thruster faults and thrust dynamics (``None``: the per-DOF
    actuator of the paper, and the compiled loop is the one without this layer)."""
    current: OceanCurrent | None = sub_block(None)
    """Ocean current in NED (``None``: still water, and the loop is the one without it)."""
    sensors: SensorSet | None = sub_block(None)
    """Measurements the controller and observer see (``None``: the true state, continuously,
    and the loop is the one without them)."""

    def _validate(self) -> None:
        th = np.asarray(self.eta0)[..., 3]
        if np.any(np.abs(th) >= np.pi / 2):
            raise ParameterError("eta0[3]", th, "|θ(0)| < π/2 rad",
                                 "J(η) is singular at cos θ = 0")
        if self.controller_model is not None and self.observer.oracle:
            raise ParameterError("controller_model", "set", "an implementable observer (not "
                                 f"the oracle '{self.observer.kind}')",
                                 "the oracle observer's algebraic loop assumes the exact model; "
                                 "with a model error use e.g. observer kind = \"ptsmo\"")
        if self.current is not None and self.observer.oracle:
            raise ParameterError("current", "set", "an implementable observer (not the oracle "
                                 f"'{self.observer.kind}')",
                                 "the oracle's closed-form lumped disturbance leaves out what "
                                 "the current does to the controller's model; use observer "
                                 "kind = \"levant\", \"ptsmo\", \"ndo\" or \"none\"")
        if self.thrusters is not None:
            if self.observer.oracle:
                raise ParameterError("thrusters", "set", "an implementable observer (not the "
                                     f"oracle '{self.observer.kind}')",
                                     "the oracle's closed-form algebraic loop assumes the "
                                     "per-DOF fault model; with thrusters use observer kind = "
                                     "\"levant\", \"ptsmo\" or \"ndo\"")
            fault = self.actuator.fault
            if np.any(np.asarray(fault.k) != 0) or np.any(np.asarray(fault.tau_a) != 0):
                raise ParameterError("actuator.fault", "per-DOF faults", "k = 0 and tau_a = 0 "
                                     "with [thrusters]", "faults are per thruster there "
                                     "([thrusters.fault]); the per-DOF model would apply them "
                                     "twice")
        for name, base in (("disturbance", Disturbance), ("reference", Reference),
                           ("controller", Controller), ("observer", Observer)):
            if not isinstance(getattr(self, name), base):
                raise ParameterError(name, type(getattr(self, name)).__name__,
                                     f"a {base.__name__} block")

    def control_model(self) -> VehicleParams:
        """The vehicle as the controller and the observer model it: the vehicle itself, or
        :meth:`~ptauv.model.mismatch.ModelMismatch.apply` of it with a ``controller_model``."""
        if self.controller_model is None:
            return self.vehicle
        return self.controller_model.apply(self.vehicle)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested mapping of every parameter, each block tagged with its ``kind``."""
        return to_plain(self)


@config_block
class SimConfig:
    """Integration settings (static: a change recompiles). ``t_final``, ``log_interval`` and
    ``control_period`` must be whole numbers of steps ``dt``, and ``log_interval`` must divide
    ``t_final``."""

    dt: float = param(1e-3, units="s", doc="RK4 step", gt=0, le=0.1)
    t_final: float = param(100.0, units="s", doc="horizon (the paper's figures: 100 s)", gt=0,
                           le=1e6)
    log_interval: float = param(0.01, units="s", doc="output decimation (settling-time "
                                "resolution)", gt=0)
    control_period: float | None = param(None, units="s", doc="sampled control: the "
                                         "discrete controller's step() runs every period and "
                                         "its command is held; absent = continuous-time "
                                         "controller evaluated at every RK4 stage", gt=0,
                                         optional=True)
    control_delay: bool = option(False, doc="sampled control: apply each command one "
                                 "control period late (computation delay)")
    pitch_limit_deg: float = param(85.0, units="deg", doc="|θ| at which a run is stopped", gt=0,
                                   lt=90, why="J(η) is singular at |θ| = 90°")

    def _validate(self) -> None:
        self._whole("t_final", self.t_final, self.dt)
        li = self._whole("log_interval", self.log_interval, self.dt)
        if self.n_steps % li:
            raise ParameterError("log_interval", self.log_interval,
                                 f"a divisor of t_final = {self.t_final} s in whole steps of dt")
        if self.control_period is not None:
            self._whole("control_period", self.control_period, self.dt)
        elif self.control_delay:
            raise ParameterError("control_delay", True, "false without control_period",
                                 "the delay is one control period")

    @staticmethod
    def _whole(name: str, value: float, dt: float) -> int:
        n = round(value / dt)
        if n < 1 or abs(n * dt - value) > 1e-9 * max(1.0, value):
            raise ParameterError(name, value, f"a whole multiple of dt = {dt} s")
        return n

    @property
    def n_steps(self) -> int:
        return round(self.t_final / self.dt)

    @property
    def log_every(self) -> int:
        return round(self.log_interval / self.dt)

    @property
    def control_every(self) -> int:
        return 0 if self.control_period is None else round(self.control_period / self.dt)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_steps // self.log_every + 1) * self.log_every * self.dt


class LoopState(NamedTuple):
    """The closed-loop state: plant (η, ν), the controller's and observer's own states and,
    with thrust dynamics, the thrust each thruster develops [N] (``()`` otherwise: no state)."""

    eta: Array
    nu: Array
    ctrl: Any
    obs: Any
    thr: Any = ()


class Carry(NamedTuple):
    """The time loop's carry: step counter, the flattened :class:`LoopState`, held command
    (sampled control), the failure record (code, step) and the first non-finite state (kept so
    the failing component can be named after the loop)."""

    k: Array
    X: Array
    hold: Array
    code: Array
    k_fail: Array
    X_bad: Array
    vc: Any = ()
    """The ocean current V_c [m/s] (NED) held over the current step (``()``: still water)."""
    meas: Any = ()
    """The held measurement [x, y, z, θ, ψ, u, v, w, q, r] (``()``: no sensors)."""


class SimResult(NamedTuple):
    """What a run returns (arrays; batched runs have a leading run axis).

    logs: name → (time, 5) samples at the log instants (η, ν, η_d, η_e, τ_c, sat(τ_c), τ_act,
    F_r, f_l, d and the controller's internals); empty when the run was asked for metrics only.
    final: the last (finite) :class:`LoopState`. fail_code: ``FAIL_NONE`` / ``FAIL_NONFINITE`` /
    ``FAIL_PITCH``; fail_step: the step of the failure (−1 if none); fail_index: the
    flattened-state component that failed. metrics: the online metric accumulators
    (:class:`ptauv.sim.online.Accumulators`) when the run was given
    :class:`~ptauv.sim.online.MetricInputs`, else ``None``.
    """

    logs: dict[str, Array]
    final: LoopState
    fail_code: Array
    fail_step: Array
    fail_index: Array
    metrics: Any = None


# ---------------------------------------------------------------------------------------------
# closed-loop right-hand side
# ---------------------------------------------------------------------------------------------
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
        return trig(e), scn.reference(t_), scn.disturbance(t_)

    def nan(t_: Array, e: Array) -> tuple[Any, Any, Array]:
        return jax.tree_util.tree_map(lambda a: a * jnp.nan, f(t_, e))

    return jax.lax.cond(t == t, f, nan, t, eta)


def signals(scn: Scenario, t: Array, eta: Array, nu: Array) -> Signals:
    """What the controller and observer see at time t [s] for plant state (η, ν)."""
    return _signals(t, eta, nu, *_sources(scn, t, eta)[:2])


def _signals(t: Array, eta: Array, nu: Array, tr: Any, ref: Any) -> Signals:
    return from_state(t, eta, nu, ref, tr)


def initial_state(scn: Scenario) -> LoopState:
    """Closed-loop state at t = 0: plant, controller and observer parts."""
    eta = jnp.asarray(scn.eta0, dtype=jnp.float64)
    nu = jnp.asarray(scn.nu0, dtype=jnp.float64)
    sig = signals(scn, jnp.asarray(0.0), eta, nu)
    model = scn.control_model()
    th = scn.thrusters
    thr = jnp.zeros(th.n, dtype=jnp.float64) if th is not None and th.dynamics else ()
    return LoopState(eta, nu, scn.controller.init_state(sig, model),
                     scn.observer.init_state(sig, model), thr)


def closed_loop(scn: Scenario, t: Array, X: LoopState, vc: Any = (), meas: Any = (),
                held: Command | None = None) -> tuple[LoopState, dict[str, Array]]:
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
            sig = _signals(t, eta, nu_g, tr, ref)
        else:  # the controller and observer see the measurement
            sig = _signals(t, meas[:5], meas[5:], trig(meas[:5]), ref)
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
                tau_c, outs = _solve_oracle_loop(scn, X, sig, F_known, tau_c, outs, d, t)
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
        f_l = lumped_disturbance(act, tau_sat, d, t)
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
    mvec = veh.mass_vector()
    nud = (tau_act - nominal_forces(veh, tr, nu)) / mvec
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
        logged.update(eta_e=eta - sig.eta_d, eta_meas=meas[:5], nu_meas=meas[5:])
    return dX, logged


def discrete_controller(scn: Scenario, cfg: SimConfig) -> DiscreteController:
    """The :class:`~ptauv.control.discrete.DiscreteController` the sampled simulator runs for
    ``scn`` with ``cfg.control_period``: the scenario's controller and observer, the controller's
    model of the vehicle, the actuator limits, the thruster allocation, one internal RK4 step
    per simulation step (``substeps = control_period / dt``) and ``cfg.control_delay``.
    Raises :class:`~ptauv.blocks.ParameterError` for an oracle observer."""
    if cfg.control_period is None:
        raise ValueError("the scenario's configuration has no control_period (continuous-time "
                         "control has no discrete controller)")
    if scn.observer.oracle:
        raise ParameterError("simulation.control_period", cfg.control_period,
                             "absent (continuous control) with the oracle observer "
                             f"'{scn.observer.kind}'",
                             "sampled control runs the controller's discrete step(), and an "
                             "oracle observer needs the true lumped disturbance, which a "
                             "vehicle does not have; use observer kind = \"levant\", "
                             "\"ptsmo\", \"ndo\" or \"none\"")
    return DiscreteController(controller=scn.controller, observer=scn.observer,
                              model=scn.control_model(), tau_max=scn.actuator.tau_max,
                              thrusters=scn.thrusters, period=cfg.control_period,
                              substeps=cfg.control_every, delay=cfg.control_delay)


def true_measurement(scn: Scenario, X: LoopState, vc: Any = ()) -> Array:
    """The true [η, ν] of state X, ν the velocity over ground (ν_r + Rᵀ V_c with a current)."""
    nu = ground_velocity(trig(X.eta), X.nu, vc) if scn.current is not None else X.nu
    return jnp.concatenate([X.eta, nu])


def measured(scn: Scenario, X: LoopState, vc: Any = (), meas: Any = ()) -> Array:
    """What the discrete controller is given at a sample: the held sensor measurement, or (no
    ``[sensors]``) :func:`true_measurement`."""
    return meas if scn.sensors is not None else true_measurement(scn, X, vc)


def plant_period(scn: Scenario, cfg: SimConfig, x: LoopState, command: Command,
                 k: Array | int) -> LoopState:
    """The plant alone over one control period from step k (t = k·dt) with ``command`` held:
    ``control_period / dt`` RK4 steps of the simulator's own sampled right-hand side. A
    stand-in for the vehicle when driving a :class:`~ptauv.control.discrete.DiscreteController`
    from plain Python (``examples/discrete_loop.py``); ``x`` needs only the plant parts
    (``ctrl = obs = ()``). Still water or a constant current (a Gauss–Markov current evolves
    with the simulator's step and is refused here). Compile it with ``jax.jit(...,
    static_argnums=1)``."""
    if scn.current is not None and scn.current.varies:
        raise ValueError("plant_period: a Gauss-Markov current is not supported (constant only)")
    vc = scn.current.initial() if scn.current is not None else ()
    meas = jnp.zeros(10) if scn.sensors is not None else ()

    def body(i: Any, x_: LoopState) -> LoopState:
        f = lambda t_, y_: closed_loop(scn, t_, y_, vc=vc, meas=meas, held=command)
        return rk4_step(f, (k + i) * cfg.dt, x_, cfg.dt)[0]

    return jax.lax.fori_loop(0, cfg.control_every, body, x)


def _solve_oracle_loop(scn: Scenario, X: LoopState, sig: Signals, F_known: Array,
                       tau0: Array, outs0: dict[str, Array], d: Array, t: Array
                       ) -> tuple[Array, dict[str, Array]]:
    act = scn.actuator

    def body(c: tuple) -> tuple:
        i, tau, _, _ = c
        F_it = F_known + lumped_disturbance(act, act.saturate(tau), d, t)
        tau_new, outs = scn.controller.command(X.ctrl, sig, scn.vehicle, F_it)
        return i + 1, tau_new, tau, outs

    def cond(c: tuple) -> Array:
        i, tau, prev, _ = c
        change = jnp.max(jnp.abs(tau - prev)) / (1.0 + jnp.max(jnp.abs(tau)))
        return (i < ORACLE_MAX_ITERATIONS) & (change > ORACLE_TOLERANCE)

    c0 = body((0, tau0, tau0, outs0))
    _, tau, _, outs = jax.lax.while_loop(cond, body, c0)
    return tau, outs


def state_labels(scn: Scenario) -> list[str]:
    """Human-readable names of the flattened closed-loop state components (for error messages),
    in the order of the failure index."""
    X = jax.eval_shape(initial_state, scn)
    labels = []
    for path, leaf in jax.tree_util.tree_flatten_with_path(X)[0]:
        name = ".".join(str(getattr(k, "key", getattr(k, "name", getattr(k, "idx", k))))
                        for k in path)
        n = int(np.prod(leaf.shape)) if leaf.shape else 1
        if name in ("eta", "nu") and n == 5:
            comp = DOF_NAMES if name == "eta" else ("u", "v", "w", "q", "r")
            labels += [f"{name}[{i}] ({comp[i]})" for i in range(5)]
        else:
            labels += [f"{name}[{i}]" for i in range(n)] if leaf.shape else [name]
    return labels


def failure_quantity(code: int, index: int, cfg: SimConfig, labels: list[str]) -> str:
    """The quantity that stopped a run: the pitch limit, or the first non-finite state
    component named by ``labels`` (from :func:`state_labels`)."""
    if code == FAIL_PITCH:
        return f"eta[3] (theta): |θ| ≥ {cfg.pitch_limit_deg}°"
    return labels[index] if index < len(labels) else f"state[{index}]"


def _run(scn: Scenario, cfg: SimConfig, mi: online.MetricInputs | None = None,
         keep_logs: bool = True, axes: tuple[int | None, ...] | None = None,
         size: int | None = None, remat: bool = False) -> SimResult:
    """Simulate one scenario, or a batch (pure; jit it).

    ``axes`` (static): ``None`` for one run; for a batch, one entry per leaf of ``scn``
    (``jax.tree_util.tree_leaves`` order): 0 for a leaf with a leading run axis, ``None`` for a
    leaf shared by every run; ``size`` (static): the number of runs. The batch shares the time
    axis: the loop steps all runs together
    and evaluates each run's closed loop under ``jax.vmap``, so whatever depends only on time
    and shared leaves (the reference, the disturbance's sines, the parameter-only constants) is
    computed once per stage for the whole batch. With ``mi`` the metrics are accumulated in the
    loop on the log grid (:mod:`ptauv.sim.online`); ``keep_logs=False`` drops the trajectories.

    The loop carries the closed-loop state as one flat vector per run (``ravel_pytree`` of the
    :class:`LoopState`), so each RK4 stage update, the freeze on failure and the finiteness check
    are one operation on it rather than one per state component. The closed loop appears in
    the program exactly twice (the four RK4 stages and the logged evaluation) whatever the
    options: the outer loop logs first and then steps, one extra time with the steps switched
    off, so the final sample needs no copy of its own (compile and trace time scale with the
    number of copies).

    ``remat`` (static): wrap each RK4 step in ``jax.checkpoint``, so reverse-mode
    differentiation stores one carry per step and recomputes the stages instead of storing
    every stage's intermediates (:mod:`ptauv.falsify`); the forward program is the same.
    """
    dt = cfg.dt
    n_ctrl = cfg.control_every
    n_steps = cfg.n_steps
    sampled = n_ctrl > 0
    pitch_lim = math.radians(cfg.pitch_limit_deg)
    leaves, tdef = jax.tree_util.tree_flatten(scn)
    batched = axes is not None
    one = (jax.tree_util.tree_unflatten(tdef, [x if ax is None else x[0]
                                               for x, ax in zip(leaves, axes)])
           if batched else scn)
    shapes = jax.eval_shape(initial_state, one)
    _, unravel = ravel_pytree(jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype),
                                                     shapes))

    def per_run(fn: Any, *rest_axes: int | None) -> Any:
        """``fn(scn, *rest)`` for one run → the same over the batch (scn leaves by ``axes``)."""
        if not batched:
            return fn
        g = lambda lv, *rest: fn(jax.tree_util.tree_unflatten(tdef, lv), *rest)
        vg = jax.vmap(g, in_axes=(list(axes), *rest_axes), axis_size=size)
        return lambda s_, *rest: vg(jax.tree_util.tree_leaves(s_), *rest)

    def rhs(s_: Scenario, t: Array, x: Array, **kw: Any) -> tuple[Array, dict[str, Array]]:
        dX, o = closed_loop(s_, t, unravel(x), **kw)
        return ravel_pytree(dX)[0], o

    def advance_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any) -> Array:
        held = hold[0] if sampled else None  # sampled: only the plant moves
        f = lambda t_, x_: rhs(s_, t_, x_, vc=vc, meas=meas, held=held)
        return rk4_step(f, k * dt, x, dt)[0]

    def logged_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any
                   ) -> dict[str, Array]:
        X = unravel(x)
        _, o = closed_loop(s_, k * dt, X, vc=vc, meas=meas,
                           held=hold[0] if sampled else None)
        return {"eta": X.eta, "nu": X.nu, **o}

    def sample_one(s_: Scenario, held: Array, x: Array, k: Array, vc: Any) -> Array:
        return s_.sensors.sample(held, true_measurement(s_, unravel(x), vc), k, dt)

    def control_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any,
                    first: bool = False) -> tuple[Array, Any]:
        """Sampled control at step k: the discrete controller's step() on what it measures;
        its new internal states go into the flat state, its command into the hold."""
        X = unravel(x)
        dc = discrete_controller(s_, cfg)
        y = measured(s_, X, vc, meas)
        ref = s_.reference(k * dt)
        if first:
            cmd, st = dc.start(y, ref, k * dt)
        else:
            cmd, st = dc.step(DiscreteState(X.ctrl, X.obs, hold[1]), y, ref, k * dt)
        xn = ravel_pytree(X._replace(ctrl=st.ctrl, obs=st.obs))[0]
        return xn, (cmd, st.pending)

    def flat_init(s_: Scenario) -> Array:
        return ravel_pytree(initial_state(s_))[0]

    advance = per_run(advance_one, None, 0, 0, 0, 0)
    logged_at = per_run(logged_one, None, 0, 0, 0, 0)
    has_sensors = one.sensors is not None
    sample = per_run(sample_one, 0, 0, None, 0)
    control = per_run(control_one, None, 0, 0, 0, 0)
    has_current = one.current is not None
    next_current = per_run(lambda s_, v, k: s_.current.advance(v, k, dt), 0, None)
    update = online.update if not batched else jax.vmap(
        online.update, in_axes=(0, None, 0, 0, 0, 0))
    flat0 = per_run(flat_init)(scn)
    tau_max = per_run(lambda s_: jnp.asarray(s_.actuator.tau_max))(scn)
    lead = flat0.shape[:-1]  # () or (runs,)

    def select(keep: Array, new: Any, old: Any) -> Any:
        """Per run: ``new`` where ``keep`` (shape ``lead``), else ``old`` (pytrees)."""
        return jax.tree_util.tree_map(
            lambda n, o: jnp.where(keep.reshape(keep.shape + (1,) * (n.ndim - keep.ndim)), n, o),
            new, old)

    def step(c: Carry, _: None) -> tuple[Carry, None]:
        meas = c.meas
        if has_sensors and not sampled:  # sampled: c.meas is already this step's sample
            meas = sample(scn, c.meas, c.X, c.k, c.vc)
        xn = advance(scn, c.k, c.X, c.hold, c.vc, meas)
        all_finite = jnp.isfinite(jnp.max(jnp.abs(xn), axis=-1))  # NaN and inf propagate
        ok = all_finite & (jnp.abs(xn[..., 3]) < pitch_lim)  # xn[3] is θ: η leads the state
        live = c.k < n_steps  # the steps after the horizon (last outer pass) change nothing
        fresh_fail = (c.code == FAIL_NONE) & ~ok & live
        code = jnp.where(fresh_fail, jnp.where(all_finite, FAIL_PITCH, FAIL_NONFINITE), c.code)
        k_fail = jnp.where(fresh_fail, c.k + 1, c.k_fail)
        keep_run = (code == FAIL_NONE) & live
        keep = keep_run[..., None]
        x = jnp.where(keep, xn, c.X)
        x_bad = jnp.where(fresh_fail[..., None], xn, c.X_bad)
        vc = c.vc
        if has_current and one.current.varies:  # exact discrete update, held over the stages
            vc = jnp.where(keep, next_current(scn, c.vc, c.k), c.vc)
        hold = c.hold
        if has_sensors:
            if sampled:  # the measurement of step k + 1, for the control update below
                meas = sample(scn, c.meas, x, c.k + 1, vc)
            meas = jnp.where(keep, meas, c.meas)
        if sampled:  # the discrete controller's step() at each sample (a real conditional)
            due = (c.k + 1) % n_ctrl == 0
            xc, hc = jax.lax.cond(due, lambda: control(scn, c.k + 1, x, hold, vc, meas),
                                  lambda: (x, hold))
            x, hold = select(keep_run, (xc, hc), (x, hold))
        return Carry(c.k + 1, x, hold, code, k_fail, x_bad, vc, meas), None

    def outer(state: tuple, _: None) -> tuple[tuple, dict[str, Array]]:
        c, acc = state
        k = jnp.minimum(c.k, n_steps)  # the last pass logs the final state at t_final
        meas = c.meas
        if has_sensors and not sampled:
            meas = sample(scn, c.meas, c.X, k, c.vc)
        log = logged_at(scn, k, c.X, c.hold, c.vc, meas)
        if mi is not None:
            masked = (c.code != FAIL_NONE) & (k > c.k_fail)  # as the Dataset masks samples
            acc = update(acc, k * dt, log, masked, tau_max, mi)
        c, _ = jax.lax.scan(jax.checkpoint(step) if remat else step, c, None,
                            length=cfg.log_every)
        return (c, acc), (log if keep_logs else {})

    zero_i = jnp.zeros(lead, dtype=jnp.int64)
    vc0 = per_run(lambda s_: s_.current.initial())(scn) if has_current else ()
    meas0 = jnp.zeros((*lead, 10)) if has_sensors else ()
    k0 = jnp.asarray(0, dtype=jnp.int64)
    hold0: Any = jnp.zeros((*lead, 5))
    if sampled:  # the first sample at t = 0: its measurement, init() and step()
        if has_sensors:
            meas0 = sample(scn, meas0, flat0, k0, vc0)
        first = per_run(partial(control_one, first=True), None, 0, 0, 0, 0)
        flat0, hold0 = first(scn, k0, flat0, (), vc0, meas0)
    carry0 = Carry(k0, flat0, hold0, zero_i, zero_i - 1, flat0, vc0, meas0)
    acc0 = None
    if mi is not None:
        acc0 = online.init() if not batched else jax.vmap(lambda _: online.init())(zero_i)
    n_outer = n_steps // cfg.log_every
    (carry, acc), logs = jax.lax.scan(outer, (carry0, acc0), None, length=n_outer + 1)
    if batched:  # scan stacks time first: (time, run, …) → (run, time, …)
        logs = jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, 0, 1), logs)
    i_fail = jnp.where(carry.code == FAIL_NONFINITE,
                       jnp.argmin(jnp.isfinite(carry.X_bad), axis=-1),
                       jnp.where(carry.code == FAIL_PITCH, 3, 0))
    final = jax.vmap(unravel)(carry.X) if batched else unravel(carry.X)
    return SimResult(logs, final, carry.code, carry.k_fail, i_fail, acc)


_run_single = jax.jit(_run, static_argnums=(1, 3))


_run_batch = jax.jit(_run, static_argnums=(1, 3, 4, 5))


def batch_axes(batch: Scenario, varying: Any = ()) -> tuple[int | None, ...]:
    """Per leaf of a stacked batch: 0 where its runs differ, ``None`` where every run holds the
    same value (compared exactly; NaN counts as differing) and the leaf is not in ``varying``
    (leaf indices that are always treated as per run, so a chunk whose draws happen to be
    equal compiles to the same program as the others)."""
    force = set(varying)
    out = []
    for i, leaf in enumerate(jax.tree_util.tree_leaves(batch)):
        a = np.asarray(leaf)
        same = a.ndim > 0 and a.shape[0] > 0 and bool(np.all(a == a[:1]))
        out.append(None if same and i not in force else 0)
    return tuple(out)


def run(scn: Scenario, cfg: SimConfig | None = None, metrics: online.MetricInputs | None = None,
        logs: bool = True) -> SimResult:
    """Simulate one scenario (compiled once per structure); returns JAX arrays.

    ``metrics``: accumulate the run metrics in the loop (``SimResult.metrics``; see
    :mod:`ptauv.sim.online`); ``logs=False``: return no trajectories (a different compiled
    program)."""
    return _run_single(scn, cfg or SimConfig(), metrics, bool(logs))


def run_batch(batch: Scenario, cfg: SimConfig | None = None,
              metrics: online.MetricInputs | None = None, logs: bool = True,
              share: bool = False, axes: tuple[int | None, ...] | None = None) -> SimResult:
    """Simulate a batch: ``batch`` is a :class:`Scenario` whose leaves carry a leading run axis
    (see :func:`ptauv.blocks.stack`). ``metrics`` (leaves with the same leading run axis) and
    ``logs`` as in :func:`run`; a batch with ``logs=False`` keeps only a few 5-vectors per run
    whatever the horizon.

    ``share=True`` passes the leaves every run holds in common once (:func:`batch_axes`), so
    the work that depends only on them and on time is done once per batch instead of once per
    run: about 10 % faster for a Case 1 sweep batch, but the runs then agree with single runs
    to about 1e-9 m in η after 30 s instead of 1e-14 (the scalar and the batched forms of the
    same expressions round differently, and the sliding-mode loop amplifies that; see
    ``docs/decisions.md``). ``axes`` sets the pattern directly (one compiled program each)."""
    leaves, tdef = jax.tree_util.tree_flatten(batch)
    if axes is None:
        axes = batch_axes(batch) if share else (0,) * len(leaves)
    if len(axes) != len(leaves):
        raise ValueError(f"axes has {len(axes)} entries for {len(leaves)} scenario leaves")
    packed = jax.tree_util.tree_unflatten(tdef, [np.asarray(x)[0] if ax is None else x
                                                 for x, ax in zip(leaves, axes)])
    size = int(np.shape(leaves[0])[0])
    return _run_batch(packed, cfg or SimConfig(), metrics, bool(logs), tuple(axes), size)
