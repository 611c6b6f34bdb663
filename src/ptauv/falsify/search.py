"""The search problem and the optimisers: the objective (exact and smoothed), the map from the
unit box to batched scenarios, batched forward and reverse-mode evaluation through the
simulator, and a CMA-ES.

Coordinates are normalised: p ∈ [0, 1]^d maps to low + p·(high − low) per searched coordinate
(:class:`~ptauv.falsify.spec.Dim`). The simulator is the one of :mod:`ptauv.sim.engine`. The
gradient is forward mode for up to :data:`ptauv.sim.derivatives.FORWARD_MAX` coordinates (one
tangent per coordinate, every run's at once: the runs are independent), reverse mode above,
each RK4 step wrapped in ``jax.checkpoint`` (one stored carry per step).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..blocks import stack, unstack
from ..sim import derivatives
from ..sim.engine import simulate_pure
from ..sim.metrics import effective_tol
from ..sim.scenario import Scenario, block_at, replace_at
from ..sim.state import FAIL_NONE
from .spec import Dim, Falsification


def objective(kind: str, eta_e: Any, tau_c: Any, scored: Any, tol: Any, tau_max: Any,
              temperature: float) -> tuple[Any, Any]:
    """(exact, smoothed) objective of logged runs; arrays (…, time, 5), ``scored`` (time,) the
    window mask. The smoothed max is (1/β)·logsumexp(β·r) ≥ max r (β = ``temperature``).
    Works on NumPy or JAX arrays (JAX functions throughout: one definition for the search and
    for re-scoring a saved run)."""
    tol = jnp.asarray(tol)
    if kind == "robustness":
        r = (jnp.abs(eta_e) - tol) / tol
        mask = jnp.broadcast_to(scored[:, None], r.shape)
    elif kind == "peak_input":
        r = jnp.abs(tau_c) / jnp.asarray(tau_max)
        mask = jnp.ones(r.shape, dtype=bool)
    else:  # residual: RMS over the window of the normalised error norm
        sq = jnp.sum((eta_e / tol) ** 2, axis=-1)
        n = jnp.sum(scored)
        rms = jnp.sqrt(jnp.sum(jnp.where(scored, sq, 0.0), axis=-1) / n)
        return rms, rms
    flat_r = r.reshape(*r.shape[:-2], -1)
    flat_m = mask.reshape(*mask.shape[:-2], -1)
    exact = jnp.max(jnp.where(flat_m, flat_r, -jnp.inf), axis=-1)
    z = jnp.where(flat_m, temperature * flat_r, -jnp.inf)
    smooth = jax.scipy.special.logsumexp(z, axis=-1) / temperature
    return exact, smooth


class Problem:
    """The falsification problem of a :class:`Falsification`: batched evaluation of points of
    the unit box (``batch`` at a time) through the simulator."""

    def __init__(self, fz: Falsification) -> None:
        self.fz = fz
        self.scn: Scenario = fz.base.scenario
        self.cfg = fz.base.config
        self.size = fz.spec.batch
        self.dims: tuple[Dim, ...] = fz.dims
        self.low = np.array([d.low for d in self.dims])
        self.high = np.array([d.high for d in self.dims])
        self.smooth_mask = np.array([d.smooth for d in self.dims], dtype=float)
        self.tol = effective_tol(self.scn, fz.base.metrics.tol)
        self.tau_max = np.asarray(self.scn.actuator.tau_max, dtype=float)
        times = self.cfg.times
        self.scored = times >= fz.window_start - 1e-9
        self.batch0 = stack([self.scn] * self.size)
        self.axes = (0,) * len(jax.tree_util.tree_leaves(self.batch0))
        self._forward = jax.jit(lambda P: self._evaluate(P, False))
        d = len(self.dims)
        if derivatives.forward_mode(d):  # one tangent per coordinate, all runs at once
            basis = derivatives.per_run_directions(self.size, d)
            self._grad = jax.jit(lambda P: self._forward_grad(P, basis))
        else:
            self._grad = jax.jit(jax.value_and_grad(
                lambda P: self._sum_smooth(P), has_aux=True))

    # -- the map from the unit box to scenarios --------------------------------------------
    def physical(self, P: Any) -> Any:
        """Physical values (…, d) of normalised points P (…, d)."""
        return self.low + P * (self.high - self.low)

    def scenarios(self, P: Any, base: Scenario | None = None) -> Scenario:
        """The batched scenario of points P (n, d): the base with the searched (and fixed)
        coordinates set, each on the block it belongs to (:class:`~ptauv.falsify.spec.Dim`'s
        path). ``base``: a stacked scenario with the same leading size."""
        base = self.batch0 if base is None else base
        X = self.physical(P)
        n = X.shape[0]
        values: dict[tuple[tuple[str, ...], str], Any] = {}

        def put(d: Dim, v: Any) -> None:
            key = (d.path, d.field)
            if d.index is None:
                values[key] = v
                return
            if key not in values:
                values[key] = jnp.asarray(getattr(block_at(base, d.path), d.field),
                                          dtype=jnp.float64)
            values[key] = values[key].at[:, d.index].set(v)

        for d in self.fz.fixed:
            put(d, jnp.full((n,), d.low) if d.index is None else d.low)
        for j, d in enumerate(self.dims):
            put(d, X[:, j])
        out = base
        for path in dict.fromkeys(p for p, _ in values):
            out = replace_at(out, path, **{f: v for (p, f), v in values.items() if p == path})
        return out

    def scenario_at(self, p: np.ndarray) -> Scenario:
        """The concrete (validated, NumPy) scenario of one normalised point p (d,)."""
        one = stack([self.scn])
        batched = self.scenarios(jnp.asarray(p)[None, :], one)
        return unstack(jax.tree_util.tree_map(np.asarray, batched), 1)[0]

    # -- evaluation ----------------------------------------------------------------------
    def _evaluate(self, P: Any, remat: bool) -> tuple[Any, Any]:
        res = simulate_pure(self.scenarios(P), self.cfg, None, True, self.axes, self.size, remat)
        exact, smooth = objective(self.fz.spec.objective.kind, res.logs["eta_e"],
                                  res.logs["tau_c"], jnp.asarray(self.scored), self.tol,
                                  self.tau_max, self.fz.spec.objective.temperature)
        failed = res.fail_code != FAIL_NONE
        return jnp.where(failed, jnp.inf, exact), smooth

    def _sum_smooth(self, P: Any) -> tuple[Any, tuple[Any, Any]]:
        exact, smooth = self._evaluate(P, True)
        return jnp.sum(smooth), (smooth, exact)

    def _forward_grad(self, P: Any, basis: np.ndarray) -> tuple[tuple[Any, Any], Any]:
        """:meth:`_sum_smooth`'s value and gradient in forward mode: the derivative of every
        run's smoothed objective along its own k-th coordinate, for each k."""
        def per_run(P_: Any) -> tuple[Any, Any]:
            exact, smooth = self._evaluate(P_, False)
            return smooth, (smooth, exact)

        (smooth, aux), ds = derivatives.value_and_jvps(per_run, P, basis)  # ds: (d, runs)
        return (jnp.sum(smooth), aux), ds.T

    def forward(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(exact, smoothed) objective of a batch of normalised points (batch, d)."""
        exact, smooth = self._forward(jnp.asarray(P))
        return np.asarray(exact), np.asarray(smooth)

    def gradient(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(smoothed, exact, d smoothed / d P) of a batch (the gradient of each run's smoothed
        objective with respect to its own point; zero in the non-smooth coordinates)."""
        (_, (smooth, exact)), g = self._grad(jnp.asarray(P))
        return np.asarray(smooth), np.asarray(exact), np.asarray(g) * self.smooth_mask


class CMAES:
    """(μ/μ_w, λ)-CMA-ES maximising a function on [0, 1]^n (Hansen, "The CMA Evolution Strategy:
    A Tutorial", arXiv:1604.00772, default parameters of its Table 1); candidates are repaired
    onto the box (clipped) and the repaired points enter the update."""

    def __init__(self, x0: np.ndarray, sigma: float, lam: int, rng: np.random.Generator
                 ) -> None:
        n = len(x0)
        self.n, self.lam, self.rng = n, lam, rng
        self.mean = np.asarray(x0, dtype=float).copy()
        self.sigma = float(sigma)
        mu = lam // 2
        w = np.log(mu + 0.5) - np.log(np.arange(1, mu + 1))
        self.w = w / w.sum()
        self.mu = mu
        self.mueff = 1.0 / np.sum(self.w ** 2)
        me = self.mueff
        self.cc = (4 + me / n) / (n + 4 + 2 * me / n)
        self.cs = (me + 2) / (n + me + 5)
        self.c1 = 2 / ((n + 1.3) ** 2 + me)
        self.cmu = min(1 - self.c1, 2 * (me - 2 + 1 / me) / ((n + 2) ** 2 + me))
        self.damps = 1 + 2 * max(0.0, np.sqrt((me - 1) / (n + 1)) - 1) + self.cs
        self.chin = np.sqrt(n) * (1 - 1 / (4 * n) + 1 / (21 * n * n))
        self.pc = np.zeros(n)
        self.ps = np.zeros(n)
        self.C = np.eye(n)
        self.B = np.eye(n)
        self.D = np.ones(n)
        self.gen = 0

    def ask(self) -> np.ndarray:
        z = self.rng.standard_normal((self.lam, self.n))
        x = self.mean + self.sigma * (z * self.D) @ self.B.T
        return np.clip(x, 0.0, 1.0)

    def tell(self, x: np.ndarray, f: np.ndarray) -> None:
        """Update with candidates x (λ, n) and their values f (larger is better)."""
        idx = np.argsort(-f, kind="stable")[: self.mu]
        old = self.mean
        self.mean = self.w @ x[idx]
        yw = (self.mean - old) / self.sigma
        inv_sqrt = self.B @ np.diag(1 / self.D) @ self.B.T
        self.ps = (1 - self.cs) * self.ps + np.sqrt(self.cs * (2 - self.cs) * self.mueff) * (
            inv_sqrt @ yw)
        self.gen += 1
        hsig = (np.linalg.norm(self.ps) / np.sqrt(1 - (1 - self.cs) ** (2 * self.gen))
                / self.chin) < 1.4 + 2 / (self.n + 1)
        self.pc = (1 - self.cc) * self.pc + hsig * np.sqrt(
            self.cc * (2 - self.cc) * self.mueff) * yw
        art = (x[idx] - old) / self.sigma
        self.C = ((1 - self.c1 - self.cmu) * self.C
                  + self.c1 * (np.outer(self.pc, self.pc)
                               + (1 - hsig) * self.cc * (2 - self.cc) * self.C)
                  + self.cmu * (art.T * self.w) @ art)
        self.sigma *= np.exp((self.cs / self.damps) * (np.linalg.norm(self.ps) / self.chin - 1))
        self.sigma = min(self.sigma, 1.0)
        self.C = (self.C + self.C.T) / 2
        d2, self.B = np.linalg.eigh(self.C)
        self.D = np.sqrt(np.maximum(d2, 1e-20))
