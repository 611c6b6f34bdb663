"""A ptauv controller with an implementable observer as a policy for the Gymnasium
environments (:mod:`.gymnasium_env`, ``docs/gymnasium.md``)."""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import numpy as np

from ..blocks import ParameterError
from ..control.discrete import start
from ..control.discrete import step as control_step
from ..sim.config import SimConfig
from ..sim.sampled import discrete_controller
from . import gym_core as core


class ControllerPolicy:
    """A ptauv controller + implementable observer (the discrete controller of
    ``docs/discrete.md``) as a policy for a single :class:`AUVTrackingEnv`: ``reset(env)`` at
    each episode start, then ``action = policy(obs)`` each step. The action is τ_c / τ_max
    clipped to [−1, 1] (what the plant's saturation would apply) or the thruster commands,
    normalised. ``controller``, ``observer``: blocks replacing the scenario's (its own by
    default; an oracle observer is refused: it needs the true disturbance)."""

    def __init__(self, controller: Any = None, observer: Any = None) -> None:
        self.controller, self.observer = controller, observer
        self._dc = self._state = None
        self._k = 0

    def reset(self, env: Any) -> None:
        env = env.unwrapped
        scn = env.scenario
        for name in ("controller", "observer"):
            if getattr(self, name) is not None:
                scn = dataclasses.replace(scn, **{name: getattr(self, name)})
        if scn.observer.oracle:
            raise ParameterError("observer", scn.observer.kind, "an implementable observer "
                                 "(levant, ptsmo, ndo, none): ControllerPolicy(observer=...)",
                                 "the oracle reads the true lumped disturbance, which a policy "
                                 "does not observe")
        cfg = SimConfig(dt=env.spec_.dt, t_final=env.period, log_interval=env.period,
                        control_period=env.period)
        self._dc, self._spec, self._scn = discrete_controller(scn, cfg), env.spec_, scn
        self._mid, self._half = (np.asarray(v) for v in core.scale(scn, env.spec_))
        self._state, self._k = None, 0

    def __call__(self, obs: Any) -> np.ndarray:
        if self._dc is None:
            raise RuntimeError("call policy.reset(env) at the start of each episode")
        n = type(self._scn.vehicle).n_dof()
        o = jax.numpy.asarray(obs, dtype=float)
        y, ref = o[:2 * n], (o[2 * n:3 * n], o[3 * n:4 * n], o[4 * n:5 * n])
        t = jax.numpy.asarray(self._k * self._spec.substeps) * self._spec.dt
        if self._state is None:
            cmd, self._state = start(self._dc, y, ref, t)
        else:
            cmd, self._state = control_step(self._dc, self._state, y, ref, t)
        self._k += 1
        value = np.asarray(cmd.tau if self._spec.action == "force" else cmd.f)
        return np.clip((value - self._mid) / self._half, -1.0, 1.0)
