"""Gymnasium environments over ptauv's plant (``pip install 'ptauv[gym]'``;
``docs/gymnasium.md``). Importing this module registers

- ``ptauv/AUVTracking-v0``: action = the normalised generalised force a ∈ [−1, 1]^n
  (τ_c = a ⊙ τ_max, saturated and allocated as in the simulator); default scenario the paper's
  Case 1 (``case1_ic1_tc15``);
- ``ptauv/AUVThrusters-v0``: action = the normalised thruster commands (f = f_mid + a ⊙ f_half);
  default scenario the BlueROV2 Heavy (``bluerov2_heavy``, 6 DOF, 8 thrusters);

each with a vector entry point (``gymnasium.make_vec``): N copies stepped by one compiled,
``vmap``-ed call that autoresets finished copies inside it (``AutoresetMode.SAME_STEP``).
:class:`ControllerPolicy` runs any ptauv controller + implementable observer as a policy.
The dynamics are :mod:`.gym_core`'s (the simulator's sampled plant)."""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from pathlib import Path
from typing import Any

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
except ImportError as exc:  # pragma: no cover - the extra is installed in the tests
    raise ImportError("ptauv.interop.gymnasium_env needs Gymnasium: pip install 'ptauv[gym]'"
                      ) from exc
import jax
import numpy as np

from ..blocks import ParameterError, stack, unstack
from ..scenario import ScenarioSpec, load_scenario
from ..sim.config import SimConfig
from ..sim.scenario import Scenario
from . import gym_core as core
from .gym_policy import ControllerPolicy

__all__ = ["AUVTrackingEnv", "AUVThrustersEnv", "AUVTrackingVectorEnv", "AUVThrustersVectorEnv",
           "ControllerPolicy", "register_envs"]

DEFAULT_PERIOD = 0.02
"""The environment's step [s] when neither the argument nor the scenario's
``[simulation] control_period`` gives one (50 Hz, the comparison examples' control rate)."""
DEFAULT_ERROR_SCALE = 0.1
"""The reward's tracking-error scale s [m or rad] per DOF by default."""
DEFAULT_EFFORT_WEIGHT = 0.01
"""The reward's action weight w by default."""
DEFAULT_FAILURE_PENALTY = 1e4
"""The reward of a step whose state became non-finite is −this (a finite number, so returns
and advantage estimates stay finite)."""

_reset = jax.jit(core.reset, static_argnums=1)
_observe = jax.jit(core.observe, static_argnums=1)
_step = jax.jit(core.step, static_argnums=1)


@functools.lru_cache(maxsize=16)
def _vstep_for(treedef: Any, spec: core.Spec) -> Any:
    """The compiled batch step for one scenario structure, on the scenarios' leaves: a block
    returned from a compiled call would be rebuilt (and re-validated) in Python at every call,
    which costs more than the step itself; leaves keep JAX's C++ fast path."""

    def f(scn: list[Any], nxt: list[Any], st: core.EnvState, action: Any) -> tuple[Any, ...]:
        out = core.step_autoreset(treedef.unflatten(scn), treedef.unflatten(nxt), spec, st,
                                  action)
        return (jax.tree_util.tree_leaves(out[0]), *out[1:])

    return jax.jit(f)
_vreset = jax.jit(jax.vmap(core.reset, in_axes=(0, None)), static_argnums=1)
_vobserve = jax.jit(jax.vmap(core.observe, in_axes=(0, None, 0)), static_argnums=1)


class _Episodes:
    """Where episodes come from: a sweep file's ``[sample.*]`` draws (episode i of seed s is
    the sweep's run ``c{cell}-s{i}`` with ``seed = s``), or one scenario (only its sensor noise
    key changes: drawn from a NumPy generator seeded by [s, i], as the sweep derives it)."""

    def __init__(self, scenario: str | Path | ScenarioSpec | None, sweep: str | Path | None,
                 cell: int, allow_plugins: bool, default: str) -> None:
        from ..sweep import load_sweep

        if scenario is not None and sweep is not None:
            raise ParameterError("sweep", str(sweep), "either scenario or sweep, not both",
                                 "a sweep file names its base scenario")
        self.sweep = load_sweep(sweep, allow_plugins=allow_plugins) if sweep is not None \
            else None
        if self.sweep is not None:
            if not (isinstance(cell, int) and 0 <= cell < len(self.sweep.cells)):
                raise ParameterError("cell", cell, f"an integer in [0, {len(self.sweep.cells)})",
                                     "the sweep's grid cell the episodes are drawn in")
            self.spec = self.sweep.cells[cell].spec
        elif isinstance(scenario, ScenarioSpec):
            self.spec = scenario
        else:
            self.spec = load_scenario(scenario or default, allow_plugins=allow_plugins)
        self.cell = cell
        self.default_seed = int(self.sweep.spec.seed) if self.sweep is not None else 0

    def batch(self, seed: int, episodes: list[int]) -> Scenario:
        if self.sweep is not None:
            sw = dataclasses.replace(self.sweep, spec=self.sweep.spec.model_copy(
                update={"seed": seed}))
            return sw.batch(self.cell, episodes)
        scn = self.spec.scenario
        out = stack([scn] * len(episodes))
        if scn.sensors is not None:
            seeds = [float(np.random.default_rng([seed, e]).integers(0, 2**32))
                     for e in episodes]
            out = dataclasses.replace(out, sensors=dataclasses.replace(
                out.sensors, seed=np.asarray(seeds)))
        return out

    def one(self, seed: int, episode: int) -> Scenario:
        return unstack(self.batch(seed, [episode]), 1)[0]


def _spec(base: ScenarioSpec, action: str, control_period: float | None,
          t_final: float | None, error_scale: Any, effort_weight: float,
          failure_penalty: float) -> core.Spec:
    scn, cfg = base.scenario, base.config
    if action not in core.ACTIONS:
        raise ParameterError("action", action, f"one of {list(core.ACTIONS)}")
    if action == "thrusters" and scn.thrusters is None:
        raise ParameterError("action", action, "'force' for a scenario without [thrusters]")
    if control_period is not None:
        control_period = _real("control_period", control_period, "a period > 0 [s]",
                               lambda v: v > 0)
    if t_final is not None:
        t_final = _real("t_final", t_final, "a horizon > 0 [s]", lambda v: v > 0)
    period = control_period if control_period is not None else (
        cfg.control_period if cfg.control_period is not None else DEFAULT_PERIOD)
    horizon = t_final if t_final is not None else cfg.t_final
    # SimConfig's own checks name the field: a period that is a whole number of steps dt, a
    # horizon > 0 and a whole number of periods
    sim = SimConfig(dt=cfg.dt, t_final=horizon, log_interval=cfg.dt, control_period=period,
                    pitch_limit_deg=cfg.pitch_limit_deg)
    if abs(round(sim.t_final / period) * period - sim.t_final) > 1e-9 * sim.t_final:
        raise ParameterError("t_final", sim.t_final, f"a whole multiple of the environment's "
                             f"step control_period = {period:g} s")
    n = type(scn.vehicle).n_dof()
    allowed = (f"one value > 0, or {n} (one per DOF "
               f"{', '.join(type(scn.vehicle).dof_names)})")
    try:
        raw = np.asarray(DEFAULT_ERROR_SCALE if error_scale is None else error_scale,
                         dtype=float)
    except (TypeError, ValueError):
        raise ParameterError("error_scale", error_scale, allowed) from None
    s = np.broadcast_to(raw, (n,)) if raw.ndim == 0 else raw
    if s.shape != (n,) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ParameterError("error_scale", error_scale, allowed)
    effort_weight = _real("effort_weight", effort_weight, "a finite number ≥ 0",
                          lambda v: v >= 0)
    failure_penalty = _real("failure_penalty", failure_penalty, "a finite number ≥ 0",
                            lambda v: v >= 0)
    return core.Spec(dt=float(cfg.dt), substeps=sim.control_every,
                     horizon=round(sim.t_final / period), pitch_limit=math.radians(
                         cfg.pitch_limit_deg), action=action,
                     error_scale=tuple(float(v) for v in s), effort_weight=effort_weight,
                     failure_penalty=failure_penalty)


def _checked(state: Any, action: Any, space: spaces.Box, name: str) -> np.ndarray:
    """An action as float64, after reset(), of the space's shape and finite (else the
    error; values outside [−1, 1] are clipped)."""
    if state is None:
        raise RuntimeError("call reset() before step()")
    try:
        a = np.asarray(action, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, action, f"an array of shape {space.shape} in [-1, 1]"
                             ) from None
    if a.shape != space.shape or not np.all(np.isfinite(a)):
        raise ParameterError(name, f"an array of shape {a.shape}" if a.shape != space.shape
                             else "non-finite values", f"finite values, shape {space.shape}, "
                             "in [-1, 1]")
    return a


def _real(name: str, v: Any, allowed: str, ok: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) \
            or not ok(v):
        raise ParameterError(name, v, allowed)
    return float(v)


def _spaces(scn: Scenario, spec: core.Spec) -> tuple[spaces.Box, spaces.Box]:
    n = type(scn.vehicle).n_dof()
    m = n if spec.action == "force" else scn.thrusters.n
    obs = spaces.Box(-np.inf, np.inf, (7 * n,), dtype=np.float64)
    return obs, spaces.Box(-1.0, 1.0, (m,), dtype=np.float64)


class AUVTrackingEnv(gym.Env):
    """Trajectory tracking as a Gymnasium environment (module docstring, ``docs/gymnasium.md``).

    Args:
        scenario: a preset name, a scenario file or a loaded ``ScenarioSpec`` (default
            ``case1_ic1_tc15``; its vehicle, actuators, faults, disturbance, current, sensors
            and reference are used, its controller and observer are not).
        sweep: a sweep file instead: episode i draws the initial state, faults, disturbance
            (every ``[sample.*]`` table) as the sweep's run i does (``cell``: its grid cell).
        action: ``"force"`` or ``"thrusters"``. control_period: the step [s] (default the
            scenario's ``control_period``, else 0.02 s). t_final: the episode length [s]
            (default the scenario's). error_scale, effort_weight: the reward's s and w;
            failure_penalty: the reward of a step whose state became non-finite is its
            negative.
        render_mode: ``None`` or ``"rgb_array"`` (the horizontal path so far).
        allow_plugins: consent to import plugins the files name.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    default_scenario = "case1_ic1_tc15"

    def __init__(self, scenario: str | Path | ScenarioSpec | None = None,
                 sweep: str | Path | None = None, cell: int = 0, action: str = "force",
                 control_period: float | None = None, t_final: float | None = None,
                 error_scale: Any = None, effort_weight: float = DEFAULT_EFFORT_WEIGHT,
                 failure_penalty: float = DEFAULT_FAILURE_PENALTY,
                 render_mode: str | None = None, allow_plugins: bool = False) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ParameterError("render_mode", render_mode, "None or 'rgb_array'")
        self.episodes = _Episodes(scenario, sweep, cell, allow_plugins, self.default_scenario)
        base = self.episodes.spec
        self.spec_ = _spec(base, action, control_period, t_final, error_scale, effort_weight,
                           failure_penalty)
        self.observation_space, self.action_space = _spaces(base.scenario, self.spec_)
        self.render_mode = render_mode
        self.seed_ = self.episodes.default_seed
        self.episode = -1
        self.scenario: Scenario = base.scenario
        self._state: core.EnvState | None = None
        self._path: list[np.ndarray] = []

    @property
    def period(self) -> float:
        """The environment's step [s]."""
        return self.spec_.substeps * self.spec_.dt

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """A new episode: with ``seed``, episode 0 of that seed; otherwise the next episode."""
        if seed is not None and (isinstance(seed, bool)
                                 or not isinstance(seed, numbers.Integral) or seed < 0):
            raise ParameterError("seed", seed, "an integer ≥ 0")
        super().reset(seed=None if seed is None else int(seed))
        if seed is not None:
            self.seed_, self.episode = int(seed), 0
        else:
            self.episode += 1
        self.scenario = self.episodes.one(self.seed_, self.episode)
        self._state = _reset(self.scenario, self.spec_)
        obs = np.asarray(_observe(self.scenario, self.spec_, self._state))
        self._path = [np.asarray(self._state.X.eta)]
        return obs, {"t": 0.0, "episode_index": self.episode, "seed": self.seed_}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = _checked(self._state, action, self.action_space, "action")
        self._state, obs, rew, term, trunc = _step(self.scenario, self.spec_, self._state, a)
        self._path.append(np.asarray(self._state.X.eta))
        t = int(self._state.k) * self.spec_.dt
        return (np.asarray(obs), float(rew), bool(term), bool(trunc),
                {"t": t, "episode_index": self.episode, "seed": self.seed_})

    def render(self) -> np.ndarray | None:
        """An RGB frame (H, W, 3) of the horizontal path so far and the reference."""
        if self.render_mode != "rgb_array":
            return None
        from .render import path_frame

        return path_frame(self.scenario, self.spec_, np.asarray(self._path))


class AUVThrustersEnv(AUVTrackingEnv):
    """:class:`AUVTrackingEnv` with thruster commands as actions, on the BlueROV2 Heavy by
    default."""

    default_scenario = "bluerov2_heavy"

    def __init__(self, scenario: str | Path | ScenarioSpec | None = None, action: str =
                 "thrusters", **kwargs: Any) -> None:
        super().__init__(scenario=scenario, action=action, **kwargs)


class AUVTrackingVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`AUVTrackingEnv` (same arguments) stepped by one compiled
    call; a copy whose episode ends is reset inside that call (``SAME_STEP``: the returned
    observation is the new episode's first, ``info["final_obs"]`` the last one, masked by
    ``info["_final_obs"]``). Episodes are numbered across copies in the order they start."""

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}
    single = AUVTrackingEnv

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, numbers.Integral) \
                or num_envs < 1:
            raise ParameterError("num_envs", num_envs, "an integer ≥ 1")
        num_envs = int(num_envs)
        kwargs.pop("max_episode_steps", None)  # the horizon is t_final's
        proto = self.single(**kwargs)
        self.num_envs = num_envs
        self.episodes, self.spec_ = proto.episodes, proto.spec_
        self.single_observation_space = proto.observation_space
        self.single_action_space = proto.action_space
        self.observation_space = gym.vector.utils.batch_space(proto.observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(proto.action_space, num_envs)
        self.seed_ = self.episodes.default_seed
        self._scn = self._next = self._state = self._treedef = None
        self.episode_ids = np.zeros(num_envs, dtype=int)
        self._next_ids = np.zeros(num_envs, dtype=int)
        self._counter = 0

    def _draw(self, k: int) -> tuple[Scenario, np.ndarray]:
        ids = np.arange(self._counter, self._counter + k)
        self._counter += k
        return self.episodes.batch(self.seed_, list(ids)), ids

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Every copy starts a new episode (with ``seed``: episodes 0 … N−1 of that seed; one
        integer seeds every copy: the copies' episodes differ by their index)."""
        if seed is not None:
            if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
                raise ParameterError("seed", seed, "one integer ≥ 0 for all copies (a copy's "
                                     "episodes are told apart by their index)")
            self.seed_, self._counter = int(seed), 0
        scn, self.episode_ids = self._draw(self.num_envs)
        nxt, self._next_ids = self._draw(self.num_envs)
        self._state = _vreset(scn, self.spec_)
        obs = np.asarray(_vobserve(scn, self.spec_, self._state))
        # the batches are kept as leaves: rebuilding a Scenario re-validates it in Python
        self._scn, self._treedef = jax.tree_util.tree_flatten(scn)
        self._next = jax.tree_util.tree_leaves(nxt)
        return obs, {"episode_index": self.episode_ids.copy(),
                     "_episode_index": np.ones(self.num_envs, dtype=bool)}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        a = _checked(self._state, actions, self.action_space, "actions")
        self._scn, self._state, obs, rew, term, trunc, final = _vstep_for(
            self._treedef, self.spec_)(self._scn, self._next, self._state, a)
        term, trunc = np.asarray(term), np.asarray(trunc)
        done = term | trunc
        info: dict[str, Any] = {"episode_index": self.episode_ids.copy(),
                                "_episode_index": np.ones(self.num_envs, dtype=bool)}
        if done.any():
            info["final_obs"] = np.where(done[:, None], np.asarray(final), np.nan)
            info["_final_obs"] = done
            info["final_info"] = {"episode_index": np.where(done, self.episode_ids, -1),
                                  "_episode_index": done}
            info["_final_info"] = done
            idx = np.flatnonzero(done)
            self.episode_ids[idx] = self._next_ids[idx]
            fresh, ids = self._draw(len(idx))
            self._next = [_rows(old, idx, new) for old, new in
                          zip(self._next, jax.tree_util.tree_leaves(fresh), strict=True)]
            self._next_ids[idx] = ids
        return np.asarray(obs), np.asarray(rew), term, trunc, info


def _rows(old: Any, idx: np.ndarray, new: Any) -> np.ndarray:
    out = np.array(old, copy=True)
    out[idx] = np.asarray(new)
    return out


class AUVThrustersVectorEnv(AUVTrackingVectorEnv):
    """The vector form of :class:`AUVThrustersEnv`."""

    single = AUVThrustersEnv


def register_envs() -> None:
    """Register ``ptauv/AUVTracking-v0`` and ``ptauv/AUVThrusters-v0`` with Gymnasium (done on
    import of this module; again is harmless)."""
    here = __name__
    for env_id, single, vector in (("ptauv/AUVTracking-v0", "AUVTrackingEnv",
                                    "AUVTrackingVectorEnv"),
                                   ("ptauv/AUVThrusters-v0", "AUVThrustersEnv",
                                    "AUVThrustersVectorEnv")):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"{here}:{single}",
                         vector_entry_point=f"{here}:{vector}")


register_envs()
