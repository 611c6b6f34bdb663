"""Actuator block (SPEC section 3): saturation and fault schedules, body frame.

τ_act = (I − K(t)) sat(τ_c) − τ_a(t) + d(t), with K the per-DOF *loss of effectiveness*
(0 ≤ k < 1, 0 healthy) and τ_a an additive bias [N or N·m]. A fault on DOF i starts at
``onset[i]`` [s] and ramps linearly to its final (k, τ_a) over ``ramp[i]`` [s] (0 = a step).
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp
from jax import Array

from ..blocks import param, pytree_block, sub_block, to_plain
from ..frames import FORCE_UNITS
from ..paper import PAPER_TAU_MAX

_Z5 = (0.0, 0.0, 0.0, 0.0, 0.0)


def saturate(tau_c: Array, tau_max: Any) -> Array:
    """sat(τ_c) = clip(τ_c, −τ_max, τ_max) per DOF [N, N·m] (body frame)."""
    return jnp.clip(tau_c, -jnp.asarray(tau_max), jnp.asarray(tau_max))


def fault_level(onset: Any, ramp: Any, t: Array) -> Array:
    """Activation in [0, 1] of faults starting at ``onset`` [s] and ramping linearly over
    ``ramp`` [s] (0: a step at onset), elementwise (per DOF or per thruster)."""
    ramp = jnp.asarray(ramp)
    safe = jnp.where(ramp > 0, ramp, 1.0)
    lin = jnp.clip((t - onset) / safe, 0.0, 1.0)
    step = jnp.where(t >= onset, 1.0, 0.0)
    return jnp.where(ramp > 0, lin, step)


@pytree_block
class FaultSchedule:
    """Per-DOF actuator fault: loss fraction ``k`` ∈ [0, 1), bias ``tau_a`` [N, N·m],
    ``onset`` time [s] and linear ``ramp`` duration [s] (≥ 0; 0 means a step at onset).

    The default is the paper's case (K = diag(0.2, 0.1, 0, 0.2, 0.2), τ_a = [3, 5, 5, 1, 1],
    present from t = 0: the onset is assumed).
    """

    k: Any = param((0.2, 0.1, 0.0, 0.2, 0.2), doc="loss of effectiveness per DOF (paper)",
                   ge=0, lt=1, sample=True, search="smooth", why="k is a loss fraction (a "
                   "negative loss would be a gain); k = 1 is total loss of that DOF's "
                   "actuation: it violates the paper's Hypothesis 1 (the vehicle stays "
                   "controllable) and no controller can compensate it", dof=True)
    tau_a: Any = param((3.0, 5.0, 5.0, 1.0, 1.0), units=FORCE_UNITS,
                       doc="additive bias per DOF (paper)", sample=True, search="smooth", dof=True)
    onset: Any = param(_Z5, units="s", doc="fault onset per DOF (assumed 0: present from t = 0)",
                       ge=0, sample=True, search="step", dof=True)
    ramp: Any = param(_Z5, units="s", doc="linear ramp duration per DOF (0 = a step)", ge=0,
                      sample=True, dof=True)

    study_table = "fault"
    """The studies' table of these parameters (``[sample.fault]``, ``[search.fault]``)."""

    @classmethod
    def healthy(cls) -> FaultSchedule:
        """No fault on any DOF."""
        return cls(k=_Z5, tau_a=_Z5, onset=_Z5, ramp=_Z5)

    def level(self, t: Array) -> Array:
        """Fault activation level in [0, 1] per DOF at time t [s]."""
        return fault_level(self.onset, self.ramp, t)

    def at(self, t: Array) -> tuple[Array, Array]:
        """(k(t), τ_a(t)) per DOF."""
        s = self.level(t)
        return s * jnp.asarray(self.k), s * jnp.asarray(self.tau_a)

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@pytree_block
class ActuatorParams:
    """Actuator limits and faults: symmetric saturation ``tau_max`` per DOF (body frame) and
    the :class:`FaultSchedule` ``fault``."""

    tau_max: Any = param(PAPER_TAU_MAX, units=FORCE_UNITS, gt=0,
                         doc="saturation limits per DOF (paper, section 4)",
                         why="saturation limits are magnitudes", dof=True)
    fault: FaultSchedule = sub_block(FaultSchedule())

    def saturate(self, tau_c: Array) -> Array:
        """sat(τ_c) = clip(τ_c, −τ_max, τ_max) (:func:`saturate`)."""
        return saturate(tau_c, self.tau_max)

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


def applied_input(act: ActuatorParams, tau_sat: Array, d: Array, t: Array) -> Array:
    """τ_act = (I − K(t)) sat(τ_c) − τ_a(t) + d(t) (body frame)."""
    k, tau_a = act.fault.at(t)
    return (1.0 - k) * tau_sat - tau_a + d


def lumped_disturbance(act: ActuatorParams, tau_sat: Array, d: Array, t: Array) -> Array:
    """f_l = −K(t) sat(τ_c) − τ_a(t) + d(t), so τ_act = sat(τ_c) + f_l (SPEC section 3)."""
    k, tau_a = act.fault.at(t)
    return -k * tau_sat - tau_a + d


def solve_fault_loop(b: Array, k: Array, tau_max: Array) -> Array:
    """Unique solution τ of τ = b + k sat(τ) per DOF, for 0 ≤ k < 1 (SPEC 6.1).

    τ = b/(1−k) if that lies within ±τ_max, else b + k τ_max sign(b).
    """
    lin = b / (1.0 - k)
    return jnp.where(jnp.abs(lin) <= tau_max, lin, b + k * tau_max * jnp.sign(b))
