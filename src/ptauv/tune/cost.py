"""The tuning cost and its evaluation through the simulator.

Cost per run (each integral by the trapezoidal rule on the log grid, :func:`ptauv.integrate.
trapezoid`, as every metric):

J = ∫ t Σ_i |e_i|/tol_i dt  +  λ ∫ Σ_i (sat τ_c,i/τ_max,i)² dt
    +  μ · saturated fraction  +  ν Σ_k Σ_i |τ_c,i(t_k+1) − τ_c,i(t_k)|/τ_max,i

(ITAE in tolerances [s²], control energy [s], the fraction of logged instants with any DOF
saturated, chattering as total variation). The gradient uses a smooth saturated fraction
(a logistic of (|τ_c|/τ_max − 1)/w per DOF); reported values use the exact indicator.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..integrate import trapezoid
from ..sim import derivatives
from ..sim.engine import simulate_pure
from ..sim.metrics import effective_tol
from ..sim.state import FAIL_NONE
from .spec import CostSection, Tuning, gains_of, split_fields, theta0

COST_TERMS = ("itae", "energy", "saturation", "chattering")


def cost_terms(t: Any, eta_e: Any, tau_c: Any, tol: Any, tau_max: Any, width: float,
               smooth: bool) -> dict[str, Any]:
    """The four cost terms per run (arrays (…, time, 5)); ``smooth``: the logistic saturation
    indicator (for gradients) instead of the exact one."""
    t = jnp.asarray(t)
    itae = trapezoid(t, t * jnp.sum(jnp.abs(eta_e) / jnp.asarray(tol), axis=-1), axis=-1)
    u = tau_c / jnp.asarray(tau_max)
    energy = trapezoid(t, jnp.sum(jnp.clip(u, -1.0, 1.0) ** 2, axis=-1), axis=-1)
    if smooth:
        s = jax.nn.sigmoid((jnp.abs(u) - 1.0) / width)
        sat = jnp.mean(1.0 - jnp.prod(1.0 - s, axis=-1), axis=-1)
    else:
        sat = jnp.mean(jnp.any(jnp.abs(u) > 1.0, axis=-1), axis=-1)
    tv = jnp.sum(jnp.abs(jnp.diff(u, axis=-2)), axis=(-2, -1))
    return {"itae": itae, "energy": energy, "saturation": sat, "chattering": tv}


def total(terms: dict[str, Any], w: CostSection) -> Any:
    return (terms["itae"] + w.energy * terms["energy"] + w.saturation * terms["saturation"]
            + w.chattering * terms["chattering"])


class Objective:
    """The mean cost of a set of scenarios (a stacked batch) as a function of θ."""

    def __init__(self, tn: Tuning, batch: Any, like: Objective | None = None) -> None:
        """``like``: an objective of the same tuning whose compiled programs this one uses
        when its set has as many runs (the held-out set with the training set's)."""
        self.tn = tn
        base = tn.sweep.base
        self.cfg = base.config
        self.batch = batch
        self.n = int(np.shape(batch.eta0)[0])
        self.axes = (0,) * len(jax.tree_util.tree_leaves(batch))
        self.ctrl0 = base.scenario.controller
        self.obs0 = base.scenario.observer
        self.tol = effective_tol(base.scenario, base.metrics.tol)
        self.tau_max = np.asarray(base.scenario.actuator.tau_max, dtype=float)
        self.t = jnp.asarray(self.cfg.times)
        # the batch is an argument, not a constant of the programs: the training and held-out
        # sets (of one size) share them, and XLA compiles faster
        if like is not None and like.tn is tn and like.n == self.n:
            self._vg, self._exact = like._vg, like._exact
        else:
            n_theta = int(np.size(theta0(self.ctrl0, tn.names, self.obs0)))
            self._vg = jax.jit(derivatives.value_and_grad(
                lambda th, b, remat: self._mean(th, b, True, remat), n_theta))
            self._exact = jax.jit(lambda th, b: self._terms(th, b, False, False))

    def value_and_grad(self, theta: Any) -> tuple[tuple[Any, Any], Any]:
        """θ → ((mean smoothed cost, (terms, failed)), gradient): forward mode for up to
        :data:`~ptauv.sim.derivatives.FORWARD_MAX` gains, reverse mode above."""
        return self._vg(theta, self.batch)

    def exact(self, theta: Any) -> tuple[dict[str, Any], Any]:
        """θ → (exact cost terms per run, failed per run)."""
        return self._exact(theta, self.batch)

    def _terms(self, theta: Any, batch: Any, smooth: bool, remat: bool
               ) -> tuple[dict[str, Any], Any]:
        gc, go = split_fields(gains_of(self.ctrl0, self.tn.names, theta, self.obs0))
        wide = lambda d: {k: jnp.broadcast_to(v, (self.n, *jnp.shape(v)))  # noqa: E731
                          for k, v in d.items()}
        batch = dataclasses.replace(
            batch, controller=dataclasses.replace(batch.controller, **wide(gc)),
            observer=dataclasses.replace(batch.observer, **wide(go)))
        res = simulate_pure(batch, self.cfg, None, True, self.axes, self.n, remat)
        terms = cost_terms(self.t, res.logs["eta_e"], res.logs["tau_c"], self.tol,
                           self.tau_max, self.tn.spec.cost.saturation_width, smooth)
        return terms, res.fail_code != FAIL_NONE

    def _mean(self, theta: Any, batch: Any, smooth: bool, remat: bool) -> tuple[Any, Any]:
        terms, failed = self._terms(theta, batch, smooth, remat)
        j = total(terms, self.tn.spec.cost)
        return jnp.mean(jnp.where(failed, 1e12, j)), (terms, failed)

    def report(self, theta: Any) -> dict[str, float]:
        """Exact mean cost terms and total over the set (a failed run counts as ∞)."""
        terms, failed = self.exact(jnp.asarray(theta))
        terms = {k: np.asarray(v) for k, v in terms.items()}
        j = np.asarray(total(terms, self.tn.spec.cost))
        j = np.where(np.asarray(failed), np.inf, j)
        out = {k: float(np.mean(v)) for k, v in terms.items()}
        out["cost"] = float(np.mean(j))
        out["failures"] = int(np.sum(np.asarray(failed)))
        return out
