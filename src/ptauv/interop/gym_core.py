"""The functional core of the Gymnasium environments (gymnax style: explicit parameters, pure
``reset``/``step``; :mod:`.gymnasium_env` wraps it): one environment step is the simulator's
sampled plant over one control period — RK4 steps of dt with the action held, the ocean current
and the sensors advanced at every step exactly as the simulator's sampled mode does — and the
observation, reward and end flags. No Gymnasium import here; every function batches with
``jax.vmap``."""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax import Array

from ..control.discrete import Command
from ..integrate import rk4_step
from ..model.plant import J_mul, trig
from ..sim.dynamics import initial_state, true_measurement
from ..sim.sampled import held_command, plant_rate
from ..sim.scenario import Scenario
from ..sim.state import LoopState

ACTIONS = ("force", "thrusters")
"""What an action commands: the generalised force τ_c = a ⊙ τ_max, or the thrusters'
commands f = f_mid + a ⊙ f_half (the middle and half-range of each thruster's limits)."""


@dataclasses.dataclass(frozen=True)
class Spec:
    """The static settings of an environment (hashable: part of the compiled program).

    dt: the simulator's step [s]; substeps: steps per environment step (the control period is
    ``substeps · dt``); horizon: environment steps per episode (truncation); pitch_limit:
    |θ| [rad] that terminates; action: one of :data:`ACTIONS`; error_scale: per-DOF scale of the
    tracking error in the reward [m, rad]; effort_weight: the action term's weight;
    failure_penalty: the reward of a step whose state became non-finite is −this."""

    dt: float
    substeps: int
    horizon: int
    pitch_limit: float
    action: str
    error_scale: tuple[float, ...]
    effort_weight: float
    failure_penalty: float = 1e4


class EnvState(NamedTuple):
    """One environment's state: the plant (η, ν, developed thrust), the held measurement
    [η, ν], the ocean current V_c [m/s, NED] (``()`` in still water), the simulator's step count
    k (t = k·dt), the environment steps taken, and whether the episode has failed."""

    X: LoopState
    meas: Array
    vc: Any
    k: Array
    steps: Array
    failed: Array


def _names(scn: Scenario) -> tuple[str, ...]:
    return type(scn.vehicle).measurement_names()


def _measure(scn: Scenario, held: Array, X: LoopState, vc: Any, k: Array, dt: float) -> Array:
    true = true_measurement(scn, X, vc)
    if scn.sensors is None:
        return true
    return scn.sensors.sample(held, true, k, dt, _names(scn))


def reset(scn: Scenario, spec: Spec) -> EnvState:
    """The state at t = 0: the scenario's η(0), ν(0) (and zero developed thrust), its first
    measurement (sampled with noise when it has ``[sensors]``)."""
    X0 = initial_state(scn)._replace(ctrl=(), obs=())
    vc = scn.current.initial() if scn.current is not None else ()
    k = jnp.asarray(0)
    held = jnp.zeros(2 * type(scn.vehicle).n_dof())
    return EnvState(X0, _measure(scn, held, X0, vc, k, spec.dt), vc, k, jnp.asarray(0),
                    jnp.asarray(False))


def reference(scn: Scenario, spec: Spec, k: Array) -> tuple[Array, Array, Array]:
    """(η_d, η̇_d, η̈_d) at t = k·dt in the vehicle's DOFs."""
    return scn.vehicle.lift_reference(scn.reference(k * spec.dt), scn.reference)


def observe(scn: Scenario, spec: Spec, st: EnvState) -> Array:
    """[measurement (η, ν), η_d, η̇_d, η̈_d, e, ė]: 7n values, the errors from the
    measurement (e = η_m − η_d, ė = J(η_m) ν_m − η̇_d; what a controller could compute)."""
    n = type(scn.vehicle).n_dof()
    ref = reference(scn, spec, st.k)
    eta, nu = st.meas[:n], st.meas[n:]
    return jnp.concatenate([st.meas, *ref, eta - ref[0], J_mul(trig(eta), nu) - ref[1]])


def scale(scn: Scenario, spec: Spec) -> tuple[Array, Array]:
    """(middle, half-range) of an action component: τ ∈ [−τ_max, τ_max] [N, N·m], or
    f ∈ [f_min, f_max] [N] per thruster."""
    if spec.action == "force":
        tau_max = jnp.asarray(scn.actuator.tau_max, dtype=float)
        return jnp.zeros_like(tau_max), tau_max
    lo, hi = (jnp.asarray(v, dtype=float) for v in (scn.thrusters.f_min, scn.thrusters.f_max))
    return (hi + lo) / 2, (hi - lo) / 2


def command(scn: Scenario, spec: Spec, action: Array, t: Array) -> Command:
    """The command an action gives the plant at t: τ_c = a ⊙ τ_max, saturated (and allocated,
    with thrusters) as the simulator does; or the thruster commands directly."""
    mid, half = scale(scn, spec)
    value = mid + half * jnp.clip(jnp.asarray(action, dtype=float), -1.0, 1.0)
    if spec.action == "force":
        return held_command(scn, value, t)
    B = scn.thrusters.allocator_view(t)[0]
    tau = B @ value
    return Command(tau, tau, tau, value, jnp.zeros_like(tau), {})


def step(scn: Scenario, spec: Spec, st: EnvState, action: Array
         ) -> tuple[EnvState, Array, Array, Array, Array]:
    """One environment step: the action held over ``substeps`` RK4 steps; returns (state,
    observation, reward, terminated, truncated). Reward = −[mean_i (e_i / s_i)² +
    w · mean_j a_j²] with e the *true* tracking error at the step's end (η frame; s:
    ``error_scale``; w: ``effort_weight``; a clipped to [−1, 1]); −``failure_penalty`` where
    that is not finite (a diverged state). Terminated: a non-finite
    state or |θ| ≥ the pitch limit at any RK4 step of the episode; truncated: ``horizon``
    steps taken (and not terminated)."""
    cmd = command(scn, spec, action, st.k * spec.dt)
    pitch = type(scn.vehicle).pitch_index
    dt = spec.dt

    def body(i: Any, c: tuple[LoopState, Array, Any, Array]) -> tuple[LoopState, Array, Any,
                                                                      Array]:
        X, meas, vc, bad = c
        k = st.k + i
        f = lambda t_, x_: (plant_rate(scn, t_, x_, cmd, vc), None)  # noqa: E731
        X = rk4_step(f, k * dt, X, dt, with_aux=False)[0]
        if scn.current is not None and scn.current.varies:
            vc = scn.current.advance(vc, k, dt)
        meas = _measure(scn, meas, X, vc, k + 1, dt)
        flat = jnp.concatenate([X.eta, X.nu])
        bad = bad | ~jnp.all(jnp.isfinite(flat)) | (jnp.abs(X.eta[pitch]) >= spec.pitch_limit)
        return X, meas, vc, bad

    X, meas, vc, bad = jax.lax.fori_loop(0, spec.substeps, body,
                                         (st.X, st.meas, st.vc, st.failed))
    new = EnvState(X, meas, vc, st.k + spec.substeps, st.steps + 1, bad)
    e = X.eta - reference(scn, spec, new.k)[0]
    a = jnp.clip(jnp.asarray(action, dtype=float), -1.0, 1.0)
    cost = jnp.mean((e / jnp.asarray(spec.error_scale)) ** 2) + spec.effort_weight * jnp.mean(
        a * a)
    reward = jnp.where(jnp.isfinite(cost), -cost, -spec.failure_penalty)
    truncated = (new.steps >= spec.horizon) & ~bad
    return new, observe(scn, spec, new), reward, bad, truncated


def select(done: Array, fresh: Any, old: Any) -> Any:
    """Per copy of a batch: ``fresh`` where ``done`` (shape (N,)), else ``old`` (pytrees)."""
    return jax.tree_util.tree_map(
        lambda a, b: jnp.where(done.reshape(done.shape + (1,) * (a.ndim - 1)), a, b),
        fresh, old)


def step_autoreset(scn: Scenario, nxt: Scenario, spec: Spec, st: EnvState, action: Array
                   ) -> tuple[Any, ...]:
    """A batch's step (``vmap`` over copies) with the autoreset inside the compiled call: a copy
    whose episode ends this step starts the next one at once (Gymnasium's ``SAME_STEP``): its
    state becomes ``reset(nxt)``, its scenario ``nxt`` and its observation the new episode's
    first; the final observation is returned beside. Returns (scenarios, states,
    observations, rewards, terminated, truncated, final observations)."""
    new, obs, rew, term, trunc = jax.vmap(step, in_axes=(0, None, 0, 0))(scn, spec, st, action)
    done = term | trunc
    fresh = jax.vmap(reset, in_axes=(0, None))(nxt, spec)
    st2 = select(done, fresh, new)
    scn2 = select(done, nxt, scn)
    obs2 = select(done, jax.vmap(observe, in_axes=(0, None, 0))(nxt, spec, fresh), obs)
    return scn2, st2, obs2, rew, term, trunc, obs
