"""The discrete-time controller: a controller and an implementable observer as one sampled-data
block you can lift into vehicle code.

:class:`DiscreteController` pairs a controller with an implementable disturbance observer, the
controller's model of the vehicle, the actuator limits it knows (and, optionally, the thruster
allocation) and a sample period T [s]. Its :meth:`~DiscreteController.step` is a pure function

``step(state, measurement, reference, t) -> (command, state)``

called once per sample, at t_k = k T:

- ``measurement``: the 10-vector [x, y, z, θ, ψ, u, v, w, q, r] — η [m, rad] (NED position,
  pitch and yaw) and ν [m/s, rad/s] (body-frame velocity over ground), as the navigation
  system delivers it at t_k;
- ``reference``: (η_d, η̇_d, η̈_d) at t_k, each a 5-vector in the η frame (what a
  :class:`~ptauv.model.references.Reference` block returns);
- ``command``: a :class:`Command` — τ_c [N, N·m, body], the clipped sat(τ_c), what the
  actuators are expected to deliver (sat(τ_c), or B f with thrusters) and the thruster
  commands f [N] — to apply from t_k until the next sample (zero-order hold).

Within ``step`` the command is computed from the current internal state and the measurement
(``u_k = h(z_k, y_k, r_k)``), and then the controller's and observer's own states (auxiliary
system, filters, the observer's estimator) are integrated over [t_k, t_k + T] with the
measurement, the reference and the applied command held: ``substeps`` classical RK4 steps of
the same state equations the continuous-time simulator integrates (``z_{k+1} = Φ(z_k, y_k,
r_k, u_k)``). Nothing of the simulator is inside: a vehicle's control node calls ``step`` at its
control rate. With ``delay = True`` (one-sample computation delay) the command returned at t_k
is the one computed at t_{k−1} (zero before the first one), and the internal states integrate
with the command actually applied.

Oracle observers need the true lumped disturbance, which no vehicle has: they have no
``step`` and are refused. The simulator's sampled mode (``SimConfig.control_period``) calls
exactly this ``step`` at each sample and integrates only the plant between samples
(:mod:`ptauv.sim.sampled`, :mod:`ptauv.sim.engine`), so a plain Python loop around :func:`step`
reproduces a sampled run (``examples/discrete_loop.py``, ``docs/discrete.md``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
from jax import Array

from ..blocks import ParameterError, option, param, pytree_block, sub_block, to_plain
from ..frames import FORCE_UNITS
from ..integrate import rk4_step
from ..model.actuators import saturate
from ..model.thrusters import ThrusterSystem
from ..model.vehicle import Vehicle, adapt_to_vehicle, check_block_lengths, check_length
from ..paper import PAPER_TAU_MAX
from .base import Controller, Observer, require_implementable
from .signals import Signals, from_state

SAMPLED_WHY = ("sampled control runs the controller's discrete step(), and an oracle observer "
               "needs the true lumped disturbance, which a vehicle does not measure: it has no "
               "discrete step()")
"""Why sampled control refuses an oracle observer (:func:`~ptauv.control.base.
require_implementable`)."""
MAX_SUBSTEP = 1e-3
"""Default internal integration step [s]: ``substeps = ceil(period / MAX_SUBSTEP)``."""


def actuate(tau: Array, tau_max: Any, thrusters: ThrusterSystem | None, t: Array
            ) -> tuple[Array, Array, Any]:
    """The actuation chain from a commanded τ_c [N, N·m]: (sat(τ_c), what the actuators are
    expected to deliver, thruster commands f [N]) — sat(τ_c) and ``()`` without thrusters,
    else the allocation of sat(τ_c) at t: B_alloc f and f. One definition for the
    continuous-time loop and the discrete controller."""
    box = saturate(tau, tau_max)
    if thrusters is None:
        return box, box, ()
    with jax.named_scope("allocation"):
        f, applied = thrusters.command(box, t)
    return box, applied, f


class Command(NamedTuple):
    """What one :meth:`DiscreteController.step` outputs (hold it until the next sample).

    tau: the commanded τ_c [N, N·m] (body frame, before saturation). tau_box: sat(τ_c), clipped
    to ±τ_max. tau_applied: what the controller expects the actuators to deliver and integrates
    its auxiliary system and observer with: sat(τ_c), or B f with thrusters. f: the thruster
    commands [N] (``()`` without thrusters). F_r: the disturbance estimate used [N, N·m].
    outputs: the controller's internals (its :attr:`~ptauv.control.base.Controller.logged`)."""

    tau: Array
    tau_box: Array
    tau_applied: Array
    f: Any
    F_r: Array
    outputs: dict[str, Array]


class DiscreteState(NamedTuple):
    """The discrete controller's state: the controller's and the observer's own states (the
    same pytrees their ``init_state`` returns) and, with a one-sample delay, the
    :class:`Command` computed at the previous sample (``()`` otherwise)."""

    ctrl: Any
    obs: Any
    pending: Any = ()


@pytree_block
class DiscreteController:
    """A controller + implementable observer sampled with period ``period`` (module docstring).

    Attributes:
        controller, observer: the blocks (any registered controller; an observer that is not an
            oracle).
        model: the vehicle as the controller and observer model it (e.g. the true vehicle, or
            :meth:`ptauv.model.mismatch.ModelMismatch.apply` of it).
        tau_max: the actuator limits the controller saturates its command to [N, N·m].
        thrusters: optional thruster allocation (:class:`~ptauv.model.thrusters.ThrusterSystem`);
            the command then includes the thruster commands f.
        period: sample period T [s]. substeps: RK4 steps per period for the internal states
            (static). delay: one-sample computation delay (static).
    """

    controller: Controller = sub_block(registered=("controller", "smc"))
    observer: Observer = sub_block(registered=("observer", "levant"))
    model: Vehicle = sub_block(registered=("vehicle", "auv5"))
    tau_max: Any = param(PAPER_TAU_MAX, units=FORCE_UNITS, gt=0,
                         doc="actuator limits the command is clipped to", dof=True)
    thrusters: ThrusterSystem | None = sub_block(None)
    period: Any = param(0.02, units="s", gt=0, doc="sample period T")
    substeps: int = dataclasses.field(default=20, metadata={"static": True})
    delay: bool = option(False, doc="apply each command one sample late (computation delay)")

    def _validate(self) -> None:
        if not isinstance(self.substeps, int) or isinstance(self.substeps, bool) \
                or self.substeps < 1:
            raise ParameterError("substeps", self.substeps, "a whole number ≥ 1")
        require_implementable(self.observer, "observer", self.observer.kind, SAMPLED_WHY)
        check_length("tau_max", self.tau_max, self.model)
        for name in ("controller", "observer"):
            check_block_lengths(getattr(self, name), self.model,
                                name=lambda p, name=name: f"{name}.{p}")

    @classmethod
    def create(cls, controller: Controller, observer: Observer, model: Vehicle,
               tau_max: Any, period: float, *, substeps: int | None = None,
               delay: bool = False, thrusters: ThrusterSystem | None = None
               ) -> DiscreteController:
        """Build one; ``substeps`` defaults to ``ceil(period / 1 ms)`` (internal step ≤ 1 ms).
        Per-DOF parameters of the controller and observer still at a uniform default (a gain
        of 4 on every DOF, ζ̂(0) = 0) are given the model's number of DOFs."""
        if substeps is None:
            substeps = max(1, math.ceil(float(period) / MAX_SUBSTEP - 1e-9))
        n = type(model).n_dof()
        controller, observer = adapt_to_vehicle(controller, n), adapt_to_vehicle(observer, n)
        return cls(controller=controller, observer=observer, model=model, tau_max=tau_max,
                   thrusters=thrusters, period=period, substeps=substeps, delay=delay)

    # -- the equations ------------------------------------------------------------------------
    def signals(self, measurement: Array, reference: Any, t: Array) -> Signals:
        """What the controller and observer see: the measurement (η then ν) and the reference
        (η_d, η̇_d, η̈_d) at t; a 5-component reference on a 6-DOF model gets roll 0."""
        y = jnp.asarray(measurement)
        n = y.shape[-1] // 2
        ref = self.model.lift_reference(tuple(jnp.asarray(r) for r in reference), None)
        # the observer and controller states are integrated in sub-steps of period/substeps
        return from_state(jnp.asarray(t, dtype=float), y[:n], y[n:], ref,
                          dt=jnp.asarray(self.period, dtype=float) / self.substeps)

    def init(self, measurement: Array, reference: Any, t: Array | float = 0.0) -> DiscreteState:
        """The state at the first sample t (default 0 s)."""
        sig = self.signals(measurement, reference, t)
        st = DiscreteState(self.controller.init_state(sig, self.model),
                           self.observer.init_state(sig, self.model))
        if not self.delay:
            return st
        first = self._command(st.ctrl, st.obs, sig)
        zero = jax.tree_util.tree_map(jnp.zeros_like, first)
        return st._replace(pending=self._actuate(zero.tau, sig.t, zero.F_r, zero.outputs))

    def _actuate(self, tau: Array, t: Array, F_r: Array, outputs: dict[str, Array]) -> Command:
        box, applied, f = actuate(tau, self.tau_max, self.thrusters, t)
        return Command(tau, box, applied, f, F_r, outputs)

    def _command(self, ctrl: Any, obs: Any, sig: Signals) -> Command:
        F_r = self.observer.estimate(obs, sig, self.model)
        tau, outputs = self.controller.command(ctrl, sig, self.model, F_r)
        return self._actuate(tau, sig.t, F_r, outputs)

    def _rates(self, z: tuple[Any, Any], sig: Signals, applied: Command) -> tuple[Any, Any]:
        """d(ctrl, obs)/dt with the measurement, the reference and the command held."""
        ctrl, obs = z
        F_r = self.observer.estimate(obs, sig, self.model)
        _, outs = self.controller.command(ctrl, sig, self.model, F_r)
        cd = self.controller.state_derivative(ctrl, sig, self.model, applied.tau,
                                              applied.tau_applied, F_r, outs)
        od = self.observer.state_derivative(obs, sig, self.model, applied.tau_applied,
                                            jnp.zeros_like(applied.tau))
        return cd, od

    def step(self, state: DiscreteState, measurement: Array, reference: Any,
             t: Array | float) -> tuple[Command, DiscreteState]:
        """One sample at t [s]: the command to hold until t + T, and the state at t + T."""
        sig = self.signals(measurement, reference, t)
        fresh = self._command(state.ctrl, state.obs, sig)
        applied = state.pending if self.delay else fresh
        h = self.period / self.substeps

        def body(i: Any, z: tuple[Any, Any]) -> tuple[Any, Any]:
            zn, _ = rk4_step(lambda _t, z_: (self._rates(z_, sig, applied), None),
                             sig.t + i * h, z, h, with_aux=False)
            return zn

        ctrl, obs = jax.lax.fori_loop(0, self.substeps, body, (state.ctrl, state.obs))
        return applied, DiscreteState(ctrl, obs, fresh if self.delay else ())

    def start(self, measurement: Array, reference: Any, t: Array | float = 0.0
              ) -> tuple[Command, DiscreteState]:
        """The first sample: :meth:`init` and then :meth:`step` at t (what the simulator does at
        t = 0). Compiled together (:func:`start`), the initial internal states and the first
        command are computed from the same expressions, so, e.g., the PT backstepping filter's
        σ1 = α_c − α_1d is exactly 0 at t = 0 (a separately compiled ``init`` can leave it at
        1e-17, which that law's |σ1|^p terms turn into a 1e-6 N difference in τ_c)."""
        return self.step(self.init(measurement, reference, t), measurement, reference, t)

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@jax.jit
def step(dc: DiscreteController, state: DiscreteState, measurement: Array, reference: Any,
         t: Array | float) -> tuple[Command, DiscreteState]:
    """Compiled :meth:`DiscreteController.step` (the block is an argument: new gains of the
    same structure reuse the compiled program)."""
    return dc.step(state, measurement, reference, t)


@jax.jit
def start(dc: DiscreteController, measurement: Array, reference: Any,
          t: Array | float = 0.0) -> tuple[Command, DiscreteState]:
    """Compiled :meth:`DiscreteController.start` (init, then the first step)."""
    return dc.start(measurement, reference, t)


@jax.jit
def init(dc: DiscreteController, measurement: Array, reference: Any,
         t: Array | float = 0.0) -> DiscreteState:
    """Compiled :meth:`DiscreteController.init`."""
    return dc.init(measurement, reference, t)
