"""The oracle observer's algebraic loop (SPEC 6.1): its estimate F_r = F_known + f_l contains the
true lumped disturbance, which depends on sat(τ_c), which depends on F_r.

For controllers affine in F_r (slope −I) the loop has a closed form per DOF
(:func:`ptauv.model.actuators.solve_fault_loop`); for the others it is solved here by fixed-point
iteration.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array

from ..control.signals import Signals
from ..model.actuators import lumped_disturbance
from .scenario import Scenario
from .state import LoopState

ORACLE_MAX_ITERATIONS = 40
ORACLE_TOLERANCE = 1e-12
"""The loop τ ← command(F_known + f_l(sat τ)) stops when the relative change is below
ORACLE_TOLERANCE (contraction ≈ max k for the paper's faults) or after ORACLE_MAX_ITERATIONS;
in the float32 loop (:mod:`ptauv.sim.precision`) at 16 float32 ulps (1.9e-6), the finest
change float32 resolves."""


def solve_oracle_loop(scn: Scenario, X: LoopState, sig: Signals, F_known: Array,
                      tau0: Array, outs0: dict[str, Array], d: Array, t: Array
                      ) -> tuple[Array, dict[str, Array]]:
    """τ_c of a controller that is not affine in F_r under the oracle observer (whose estimate
    is F_known + f_l(sat τ_c)): fixed-point iteration from ``tau0`` (the command for F_known
    alone, with its internals ``outs0``)."""
    act = scn.actuator

    def body(c: tuple) -> tuple:
        i, tau, _, _ = c
        F_it = F_known + lumped_disturbance(act, act.saturate(tau), d, t)
        tau_new, outs = scn.controller.command(X.ctrl, sig, scn.vehicle, F_it)
        return i + 1, tau_new, tau, outs

    tol = max(ORACLE_TOLERANCE, 16 * float(jnp.finfo(tau0.dtype).eps))  # 1e-12 in float64

    def cond(c: tuple) -> Array:
        i, tau, prev, _ = c
        change = jnp.max(jnp.abs(tau - prev)) / (1.0 + jnp.max(jnp.abs(tau)))
        return (i < ORACLE_MAX_ITERATIONS) & (change > tol)

    c0 = body((0, tau0, tau0, outs0))
    _, tau, _, outs = jax.lax.while_loop(cond, body, c0)
    return tau, outs
