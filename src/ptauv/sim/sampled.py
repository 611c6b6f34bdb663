"""Sampled control (``SimConfig.control_period``): the discrete controller the simulator runs
at each sample (:mod:`ptauv.control.discrete`), and the plant alone over one control period with
a command held (a stand-in vehicle for driving ``step()`` from plain Python)."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from ..control.base import require_implementable
from ..control.discrete import SAMPLED_WHY, Command, DiscreteController, actuate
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


def held_command(scn: Scenario, tau_c: Array, t: Array) -> Command:
    """The command the plant's actuators receive for a commanded τ_c [N, N·m] at t [s]:
    sat(τ_c), allocated to the thrusters with ``[thrusters]``
    (:func:`~ptauv.control.discrete.actuate`); no disturbance estimate, no internals (only a
    controller has them). For driving :func:`plant_rate` from outside a controller."""
    box, applied, f = actuate(tau_c, scn.actuator.tau_max, scn.thrusters, t)
    return Command(tau_c, box, applied, f, jnp.zeros_like(tau_c), {})


def plant_rate(scn: Scenario, t: Array, x: LoopState, command: Command, vc: Any = (),
               force: Array | None = None) -> LoopState:
    """dX/dt of the plant alone at time t [s] with ``command`` held: the simulator's sampled
    right-hand side (:func:`~ptauv.sim.dynamics.closed_loop` with ``held``), whose controller
    and observer parts are zero. ``vc``: the ocean current [m/s, NED] (with ``scn.current``).
    ``force``: an extra body-frame generalised force [N, N·m] acting where the disturbance
    acts (ν̇ gains M⁻¹ force), e.g. a disturbance given as an input signal."""
    meas = jnp.zeros(2 * type(scn.vehicle).n_dof()) if scn.sensors is not None else ()
    dX = closed_loop(scn, t, x, vc=vc, meas=meas, held=command)[0]
    if force is not None:
        dX = dX._replace(nu=dX.nu + scn.vehicle.M_inv_mul(force))
    return dX


def plant_steps(scn: Scenario, dt: float, n: int, x: LoopState, command: Command,
                k: Array | int, vc: Any = (), force: Array | None = None) -> LoopState:
    """The plant alone over ``n`` RK4 steps of ``dt`` [s] from t = k·dt, with ``command`` (and
    ``force``, :func:`plant_rate`) held: a zero-order hold over n·dt."""

    def body(i: Any, x_: LoopState) -> LoopState:
        f = lambda t_, y_: (plant_rate(scn, t_, y_, command, vc, force), None)
        return rk4_step(f, (k + i) * dt, x_, dt, with_aux=False)[0]

    return jax.lax.fori_loop(0, n, body, x)


def constant_current(scn: Scenario) -> Any:
    """V_c [m/s, NED] of a constant current (``()`` in still water); a Gauss–Markov current,
    which evolves with the simulator's step, raises ``ValueError``."""
    if scn.current is not None and scn.current.varies:
        raise ValueError("a Gauss-Markov current is not supported here (constant currents "
                         "only): it evolves with the simulator's own step")
    return scn.current.initial() if scn.current is not None else ()


def plant_period(scn: Scenario, cfg: SimConfig, x: LoopState, command: Command,
                 k: Array | int) -> LoopState:
    """The plant alone over one control period from step k (t = k·dt) with ``command`` held:
    ``control_period / dt`` RK4 steps of the simulator's own sampled right-hand side. A
    stand-in for the vehicle when driving a :class:`~ptauv.control.discrete.DiscreteController`
    from plain Python (``examples/discrete_loop.py``); ``x`` needs only the plant parts
    (``ctrl = obs = ()``). Still water or a constant current (a Gauss–Markov current evolves
    with the simulator's step and is refused here). Compile it with ``jax.jit(...,
    static_argnums=1)``."""
    return plant_steps(scn, cfg.dt, cfg.control_every, x, command, k, constant_current(scn))
