"""ptauv's vehicles and controllers as python-control input/output systems
(``pip install 'ptauv[control]'``; ``docs/python_control.md``).

- :func:`plant_system`: a scenario's plant — actuators (saturation, per-DOF faults or thrusters)
  and vehicle, pushed by the scenario's disturbance or by a disturbance input — as a
  ``control.NonlinearIOSystem``: states η, ν (and the developed thrust with thrust dynamics),
  inputs the commanded τ_c (and optionally the disturbance), outputs the measurement [η, ν].
  Continuous (dt = 0), or sampled with a zero-order hold over ``period`` (RK4 substeps of the
  simulator's step inside: python-control's ``interconnect`` does not mix continuous and
  discrete systems).
- :func:`controller_system`: the scenario's discrete controller
  (:class:`~ptauv.control.discrete.DiscreteController`, dt = the control period): inputs the
  measurement and the reference, output τ_c; :func:`reference_system` gives the reference.
- :func:`closed_loop_system`: the three interconnected by signal name, with the initial state
  and time points of the scenario's sampled run.
- :func:`plant_jacobian`, :func:`linearize`: the plant's exact (JAX) Jacobians;
  :func:`tracking_error_system`, :func:`tracking_error_jacobian`: the tracking-error dynamics
  linearised along the reference; :func:`lqr_controller`: an LQR design of them as a
  :class:`~ptauv.control.controllers.linear.LinearStateFeedback` block.

Signal names: the vehicle's η and ν names (``x, y, z, theta, psi, u, v, w, q, r`` for the
paper's vehicle), ``tau_<ν name>`` for τ_c [N, N·m, body frame], ``d_<ν name>`` for the
disturbance input, ``<η name>_d``, ``<η name>_d_dot``, ``<η name>_d_ddot`` for the reference.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from ..blocks import ParameterError
from ..control.discrete import init, start, step
from ..sim.config import SimConfig
from ..sim.dynamics import initial_state, true_measurement
from ..sim.sampled import (
    constant_current,
    discrete_controller,
    held_command,
    plant_rate,
    plant_steps,
)
from ..sim.scenario import Scenario
from ..sim.state import LoopState
from .lqr import lqr_controller, tracking_error_jacobian, tracking_error_system
from .signals import (
    force_names,
    measurement_names,
    reference_names,
    require_control,
    state_names,
)

__all__ = ["closed_loop_system", "controller_system", "force_names", "linearize",
           "lqr_controller", "measurement_names", "plant_jacobian", "plant_system",
           "reference_names", "reference_system", "tracking_error_jacobian",
           "tracking_error_system", "ClosedLoop", "DISTURBANCE_MODES"]

DISTURBANCE_MODES = ("scenario", "input")
"""``plant_system(disturbance=...)``: the scenario's own d(t), or d as an input signal (the
scenario's disturbance then off)."""


# -- checks -------------------------------------------------------------------------------------
def _model(scn: Scenario, disturbance: str) -> Scenario:
    """The scenario the plant system integrates (its disturbance off with
    ``disturbance="input"``), after the plant's refusals."""
    if disturbance not in DISTURBANCE_MODES:
        raise ParameterError("disturbance", disturbance, f"one of {list(DISTURBANCE_MODES)}")
    if scn.sensors is not None:
        raise ParameterError("sensors", "set", "no [sensors] table", "the plant system outputs "
                             "the true [η, ν]; a sensor model would be silently left out")
    try:
        constant_current(scn)
    except ValueError as exc:
        raise ParameterError("current.model", "gauss_markov",
                             "constant (or no [current])", str(exc)) from None
    if disturbance == "input":
        from ..model.disturbances import NoDisturbance

        return dataclasses.replace(scn, disturbance=NoDisturbance())
    return scn


def _inputs(scn: Scenario, disturbance: str) -> list[str]:
    """The plant system's input names: τ_c, then d with ``disturbance="input"``."""
    return force_names(scn) + (force_names(scn, "d") if disturbance == "input" else [])


def _step_count(t: float, dt: float) -> int:
    """The simulator's step count k at a sample time t = k·dt (python-control's k·T can differ
    from k·dt in the last bit)."""
    return round(float(t) / dt)


def _steps(period: float, dt: float) -> int:
    if not (isinstance(dt, (int, float)) and dt > 0 and np.isfinite(dt)):
        raise ParameterError("dt", dt, "a step > 0 [s]")
    if not (isinstance(period, (int, float)) and period > 0 and np.isfinite(period)):
        raise ParameterError("period", period, "a sample period > 0 [s]")
    n = round(period / dt)
    if n < 1 or abs(n * dt - period) > 1e-9 * period:
        raise ParameterError("period", period, f"a whole multiple of dt = {dt:g} s")
    return n


# -- compiled pieces (the scenario is an argument: same structure, one program) ----------------
def _plant(scn: Scenario, z: Any) -> LoopState:
    n = type(scn.vehicle).n_dof()
    thr = z[2 * n:] if scn.thrusters is not None and scn.thrusters.dynamics else ()
    return LoopState(z[:n], z[n:2 * n], (), (), thr)


def _flat(X: LoopState) -> Any:
    parts = [X.eta, X.nu] + ([X.thr] if not isinstance(X.thr, tuple) else [])
    return jnp.concatenate(parts)


def _split(scn: Scenario, u: Any) -> tuple[Any, Any]:
    n = type(scn.vehicle).n_dof()
    return u[:n], (u[n:2 * n] if u.shape[-1] > n else None)


@jax.jit
def _rate(scn: Scenario, t: Any, z: Any, u: Any) -> Any:
    tau, d = _split(scn, u)
    return _flat(plant_rate(scn, t, _plant(scn, z), held_command(scn, tau, t),
                            constant_current(scn), d))


@jax.jit
def _output(scn: Scenario, z: Any) -> Any:
    return true_measurement(scn, _plant(scn, z), constant_current(scn))


def _zoh(scn: Scenario, dt: float, n: int, k: Any, z: Any, u: Any) -> Any:
    tau, d = _split(scn, u)
    X = plant_steps(scn, dt, n, _plant(scn, z), held_command(scn, tau, k * dt), k,
                    constant_current(scn), d)
    return _flat(X)


_zoh_jit = jax.jit(_zoh, static_argnums=(1, 2))


# -- systems ------------------------------------------------------------------------------------
def plant_system(scn: Scenario, *, period: float | None = None, dt: float = 1e-3,
                 disturbance: str = "scenario", name: str = "plant") -> Any:
    """The scenario's plant (actuators + vehicle) as a ``control.NonlinearIOSystem``.

    States: η [m, rad; NED], ν [m/s, rad/s; body; relative to the water with a current] and,
    with thrust dynamics, the thrust each thruster develops [N]. Inputs: τ_c (``tau_*``, the
    commanded body-frame force before saturation [N, N·m]; the plant saturates it, applies the
    per-DOF faults or allocates it to the thrusters at the sample time, as the simulator does)
    and, with ``disturbance="input"``, the disturbance d (``d_*``, body frame [N, N·m]; the
    scenario's own disturbance is then off). Outputs: the measurement [η, ν] (ν over ground).

    ``period=None``: continuous time (dt = 0 for python-control). ``period=T``: sampled with a
    zero-order hold, x_{k+1} = the plant after T/``dt`` RK4 steps of ``dt`` [s] with the inputs
    held (the simulator's own sampled plant, :func:`ptauv.sim.sampled.plant_steps`).
    Refused (:class:`~ptauv.blocks.ParameterError`): a ``[sensors]`` table, a Gauss–Markov
    current, an unknown ``disturbance`` mode, a period that is not a whole multiple of dt."""
    ct = require_control()
    model = _model(scn, disturbance)
    x0 = np.asarray(ravel_plant(scn))
    common = dict(inputs=_inputs(scn, disturbance), outputs=measurement_names(scn),
                  states=state_names(scn), name=name)
    out = lambda t, x, u, params: np.asarray(_output(model, jnp.asarray(x)))  # noqa: E731
    if period is None:
        def upd(t: float, x: Any, u: Any, params: Any) -> Any:
            return np.asarray(_rate(model, jnp.asarray(float(t)), jnp.asarray(x),
                                    jnp.asarray(u, dtype=float)))

        sys_ = ct.nlsys(upd, out, dt=0, **common)
    else:
        n = _steps(period, dt)

        def upd(t: float, x: Any, u: Any, params: Any) -> Any:
            k = _step_count(t, dt)
            return np.asarray(_zoh_jit(model, dt, n, jnp.asarray(k), jnp.asarray(x),
                                       jnp.asarray(u, dtype=float)))

        sys_ = ct.nlsys(upd, out, dt=float(period), **common)
    sys_.ptauv_initial_state = x0  # the scenario's initial plant state (η0, ν0, thrust 0)
    return sys_


def ravel_plant(scn: Scenario) -> Any:
    """The scenario's initial plant state as the flat vector :func:`plant_system` uses."""
    return _flat(initial_state(scn)._replace(ctrl=(), obs=()))


def reference_system(scn: Scenario, cfg: SimConfig, *, name: str = "reference") -> Any:
    """The scenario's reference (η_d, η̇_d, η̈_d) [η frame] as a static discrete system (no
    state, no input; dt = ``cfg.control_period``), evaluated at the simulator's sample times
    k·dt."""
    ct = require_control()
    _require_period(cfg)

    @jax.jit
    def ref(s: Scenario, k: Any) -> Any:
        return jnp.concatenate(s.vehicle.lift_reference(s.reference(k * cfg.dt), s.reference))

    out = lambda t, x, u, params: np.asarray(ref(scn, jnp.asarray(_step_count(t, cfg.dt))))  # noqa
    return ct.nlsys(None, out, inputs=0, outputs=reference_names(scn), dt=cfg.control_period,
                    name=name)


def _require_period(cfg: SimConfig) -> None:
    if cfg.control_period is None:
        raise ParameterError("simulation.control_period", None, "a sample period T > 0 [s]",
                             "the controller system is discrete-time")


class _Memo:
    """One cached :func:`~ptauv.control.discrete.step` per (t, state, input): python-control
    asks for the output and the update of the same sample separately."""

    def __init__(self) -> None:
        self.key: Any = None
        self.value: Any = None


def controller_system(scn: Scenario, cfg: SimConfig, *, name: str = "controller") -> Any:
    """The scenario's discrete controller (controller + implementable observer + the
    controller's model, :func:`ptauv.sim.sampled.discrete_controller`) as a discrete
    ``control.NonlinearIOSystem`` with dt = ``cfg.control_period``: inputs the measurement
    [η, ν] then the reference (η_d, η̇_d, η̈_d); output τ_c (``tau_*``, [N, N·m], body frame,
    before saturation; with ``control_delay`` the previous sample's); states the controller's
    and observer's own states, flattened. The update is one
    :func:`~ptauv.control.discrete.step` at the simulator's sample time k·dt.
    ``ptauv_initial_state`` holds :func:`~ptauv.control.discrete.init` at the scenario's
    initial state and t = 0. At t = 0 from exactly that state the update is
    :func:`~ptauv.control.discrete.start` (init from the measurement received, then the first
    step, compiled together) as in the simulator: a separately compiled init can leave PT
    backstepping's filter error at 1e-17 instead of 0, which its |σ|^p terms turn into a
    1e-6 N difference in the first command (docs/discrete.md)."""
    ct = require_control()
    _require_period(cfg)
    dc = discrete_controller(scn, cfg)
    n = type(scn.vehicle).n_dof()
    vc0 = scn.current.initial() if scn.current is not None else ()  # its mean, if it varies
    y0 = true_measurement(scn, initial_state(scn), vc0)
    ref0 = scn.vehicle.lift_reference(scn.reference(0 * cfg.dt), scn.reference)
    z0, unravel = ravel_pytree(init(dc, y0, ref0, 0.0))
    memo = _Memo()

    def evaluate(t: float, z: Any, u: Any) -> Any:
        key = (float(t), np.asarray(z).tobytes(), np.asarray(u).tobytes())
        if memo.key != key:
            u = jnp.asarray(u, dtype=float)
            ref = (u[2 * n:3 * n], u[3 * n:4 * n], u[4 * n:5 * n])
            k = _step_count(t, cfg.dt)
            t_k = jnp.asarray(k) * cfg.dt
            if k == 0 and np.array_equal(z, z0):  # the first sample, as the simulator does it
                cmd, new = start(dc, u[:2 * n], ref, t_k)
            else:
                cmd, new = step(dc, unravel(jnp.asarray(z)), u[:2 * n], ref, t_k)
            memo.key, memo.value = key, (np.asarray(cmd.tau), np.asarray(ravel_pytree(new)[0]))
        return memo.value

    sys_ = ct.nlsys(lambda t, z, u, params: evaluate(t, z, u)[1],
                    lambda t, z, u, params: evaluate(t, z, u)[0],
                    inputs=measurement_names(scn) + reference_names(scn),
                    outputs=force_names(scn), states=[f"z{i}" for i in range(z0.size)],
                    dt=cfg.control_period, name=name)
    sys_.ptauv_initial_state = np.asarray(z0)
    return sys_


class ClosedLoop(NamedTuple):
    """:func:`closed_loop_system`'s result: the interconnected discrete system, its initial
    state (plant, then controller) and the sample times 0, T, …, t_final [s]."""

    system: Any
    initial_state: np.ndarray
    timepts: np.ndarray


def closed_loop_system(scn: Scenario, cfg: SimConfig) -> ClosedLoop:
    """Plant (sampled, ZOH over ``cfg.control_period`` with RK4 steps of ``cfg.dt``), discrete
    controller and reference, closed by ``control.interconnect`` by signal name; outputs the
    measurement and τ_c. ``control.input_output_response(cl.system, cl.timepts, 0,
    cl.initial_state)`` reproduces ``ptauv.simulate(scn, cfg)`` at the samples
    (``docs/python_control.md`` says to what tolerance)."""
    ct = require_control()
    _require_period(cfg)
    plant = plant_system(scn, period=cfg.control_period, dt=cfg.dt)
    ctrl = controller_system(scn, cfg)
    sys_ = ct.interconnect([plant, ctrl, reference_system(scn, cfg)], inplist=[],
                           outlist=measurement_names(scn) + force_names(scn),
                           outputs=measurement_names(scn) + force_names(scn),
                           name="closed_loop")
    n = round(cfg.t_final / cfg.control_period)
    return ClosedLoop(sys_, np.concatenate([plant.ptauv_initial_state,
                                            ctrl.ptauv_initial_state]),
                      np.arange(n + 1) * cfg.control_period)


# -- Jacobians ----------------------------------------------------------------------------------
def plant_jacobian(scn: Scenario, x: Any, u: Any, t: float = 0.0, *,
                   disturbance: str = "scenario") -> tuple[np.ndarray, np.ndarray]:
    """(A, B) = (∂ẋ/∂x, ∂ẋ/∂u) of the continuous :func:`plant_system` at (t, x, u), exact
    (forward-mode JAX). At a saturated input component the saturation's slope is 0."""
    model = _model(scn, disturbance)
    x_, u_ = _point(scn, x, u, disturbance)
    t_ = jnp.asarray(float(t))
    A, B = jax.jacfwd(lambda a, b: _rate(model, t_, a, b), argnums=(0, 1))(x_, u_)
    return np.asarray(A), np.asarray(B)


def _vector(name: str, v: Any, names: list[str]) -> Any:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (len(names),) or not np.all(np.isfinite(a)):
        raise ParameterError(name, v if a is None else f"an array of shape {np.shape(a)}",
                             f"{len(names)} finite values: {', '.join(names)}")
    return jnp.asarray(a)


def _point(scn: Scenario, x: Any, u: Any, disturbance: str) -> tuple[Any, Any]:
    """(x, u) checked against the plant's states and inputs (ParameterError naming them)."""
    return _vector("x", x, state_names(scn)), _vector("u", u, _inputs(scn, disturbance))


def linearize(scn: Scenario, x: Any, u: Any, t: float = 0.0, *,
              disturbance: str = "scenario") -> Any:
    """The continuous plant linearised at (t, x, u) as a ``control.StateSpace`` with the
    plant's signal names, from the exact Jacobians (:func:`plant_jacobian`; the output map's
    too)."""
    ct = require_control()
    A, B = plant_jacobian(scn, x, u, t, disturbance=disturbance)
    model = _model(scn, disturbance)
    C = np.asarray(jax.jacfwd(lambda a: _output(model, a))(_point(scn, x, u, disturbance)[0]))
    return ct.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=_inputs(scn, disturbance),
                 outputs=measurement_names(scn), states=state_names(scn), name="plant_lin")
