"""Sampled control (``SimConfig.control_period``): the discrete controller the simulator runs
at each sample (:mod:`ptauv.control.discrete`), and the plant alone over one control period with
a command held (a stand-in vehicle for driving ``step()`` from plain Python)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from ..control.base import require_implementable
from ..control.discrete import SAMPLED_WHY, Command, DiscreteController
from ..integrate import rk4_step
from .config import SimConfig
from .dynamics import closed_loop
from .scenario import Scenario
from .state import LoopState


def discrete_controller(scn: Scenario, cfg: SimConfig) -> DiscreteController:
    """The :class:`~ptauv.control.discrete.DiscreteController` the sampled simulator runs for
    ``scn`` with ``cfg.control_period``: the scenario's controller and observer, the controller's
    model of the vehicle, the actuator limits, the thruster allocation, one internal RK4 step
    per simulation step (``substeps = control_period / dt``) and ``cfg.control_delay``.
    Raises :class:`~ptauv.blocks.ParameterError` for an oracle observer."""
    if cfg.control_period is None:
        raise ValueError("the scenario's configuration has no control_period (continuous-time "
                         "control has no discrete controller)")
    require_implementable(scn.observer, "simulation.control_period", cfg.control_period,
                          SAMPLED_WHY)
    return DiscreteController(controller=scn.controller, observer=scn.observer,
                              model=scn.control_model(), tau_max=scn.actuator.tau_max,
                              thrusters=scn.thrusters, period=cfg.control_period,
                              substeps=cfg.control_every, delay=cfg.control_delay)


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
    meas = jnp.zeros(2 * type(scn.vehicle).n_dof()) if scn.sensors is not None else ()

    def body(i: Any, x_: LoopState) -> LoopState:
        f = lambda t_, y_: closed_loop(scn, t_, y_, vc=vc, meas=meas, held=command)
        return rk4_step(f, (k + i) * cfg.dt, x_, cfg.dt, with_aux=False)[0]

    return jax.lax.fori_loop(0, cfg.control_every, body, x)
