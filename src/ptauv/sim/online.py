"""Run metrics accumulated inside the compiled loop ("online"), so batches need no trajectories.

A sweep of 10⁵ runs × 30 s logged every 0.05 s would hold about 29 GB of trajectories only to be
reduced to one table row per run. With online metrics the loop carries a few 5-vectors per run
instead: at every log instant (the same grid the logged run samples) it updates

- the index of the last sample outside the settling tolerance (→ settling time per DOF),
- Σ e² and the count of samples since then (→ RMS error after settling),
- max |τ_c|, max |sat(τ_c)|, the count of saturated samples, max |F_r − f_l| after the observer's
  window start, max |e| after the controller's bound, the total variation of τ_c before and after
  5 s, and the last |e|,
- max |e| since the last sample outside the tolerance, the count of samples with any DOF
  saturated, the trapezoidal integrals ∫|e|, ∫e², ∫t|e| (per DOF and of the position and
  attitude error norms) and ∫(sat(τ_c)/τ_max)², and the total variation of τ_c over the run
  (:func:`ptauv.sim.metrics.integral_measures`).

:func:`finish` turns the accumulators into the same dictionary as
:func:`ptauv.sim.metrics.metrics_from_arrays` of the logged run: equal on the log grid (settling
times, maxima, counts exactly; the RMS and the total variation to rounding, because they are sums
taken in time order rather than NumPy's pairwise order). Samples after a run stops are treated as
NaN, exactly as the Dataset masks them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp
import numpy as np
from jax import Array

from ..integrate import trapezoid_increment
from .metrics import DEFAULT_TOL, assemble, thrust_entries

T_SPLIT = 5.0
"""The chattering index's split time [s] (as :func:`ptauv.sim.metrics.chattering_index`)."""

_EPS_T = 1e-12  # the time-window slack of ptauv.sim.metrics


class MetricInputs(NamedTuple):
    """What the online metrics need besides the run (one value per run in a batch).

    tol: settling tolerance per DOF [m, m, m, rad, rad]; bound: the controller's settling bound
    [s] (NaN: no bound); obs_t0: start of the observer-error window [s].
    """

    tol: Array
    bound: Array
    obs_t0: Array


class Accumulators(NamedTuple):
    """The per-run online metric state (all per DOF unless noted)."""

    n: Array            # samples taken (scalar)
    last_out: Array     # index of the last sample outside the tolerance (−1: none)
    tail_sq: Array      # Σ e² since last_out
    tail_n: Array       # samples since last_out
    max_tc: Array       # max |τ_c| (NaN samples ignored; NaN until a finite sample)
    max_ts: Array       # max |sat(τ_c)|
    sat_n: Array        # samples with |τ_c| > τ_max
    obs_max: Array      # max |F_r − f_l| over t ≥ obs_t0 (NaN ignored)
    after_max: Array    # max |e| over t ≥ bound (NaN propagates, as NumPy's max)
    after_n: Array      # samples with t ≥ bound
    tv_early: Array     # Σ |Δτ_c| between samples with t ≤ T_SPLIT
    tv_late: Array      # Σ |Δτ_c| between samples with t ≥ T_SPLIT
    prev_tc: Array      # τ_c of the previous sample
    prev_t: Array       # time of the previous sample [s] (scalar)
    final_err: Array    # |e| of the latest sample
    eta_d0: Array       # η_d of the first sample
    tail_max: Array     # max |e| since last_out
    sat_any_n: Array    # samples with any DOF saturated (scalar)
    iae: Array          # trapezoidal ∫|e| dt
    ise: Array          # ∫ e² dt
    itae: Array         # ∫ t|e| dt
    iae_norm: Array     # ∫‖e‖ dt of [position, attitude] (2)
    itae_norm: Array    # ∫ t‖e‖ dt of [position, attitude] (2)
    energy: Array       # ∫ (sat(τ_c)/τ_max)² dt
    tv: Array           # Σ |Δτ_c| over the run
    prev_e: Array       # e of the previous sample
    prev_u: Array       # sat(τ_c)/τ_max of the previous sample
    thrust: Any = ()    # with thrusters: (max |f_cmd| per thruster, samples where the
    # allocation falls short of the box command); () without (the loop is unchanged)


def metric_inputs(scns: Any, tol: Any = DEFAULT_TOL) -> MetricInputs:
    """The per-run :class:`MetricInputs` of a list of scenarios (one row each): the tolerance,
    each controller's bound (NaN: none) and its observer's error-window start."""
    from .metrics import effective_tol

    bounds = [scn.controller.bound() for scn in scns]
    return MetricInputs(
        tol=jnp.asarray(np.stack([effective_tol(scn, tol) for scn in scns])),
        bound=jnp.asarray([np.nan if b is None else float(b) for b in bounds]),
        obs_t0=jnp.asarray([float(scn.observer.error_window_start()) for scn in scns]))


def init(n: int = 5, dtype: Any = float, n_thr: int = 0) -> Accumulators:
    """Accumulators before the first sample (``n``: the vehicle's DOFs; ``n_thr``: its
    thrusters, 0 without a thruster layer)."""
    z = jnp.zeros(n, dtype)
    nan = jnp.full(n, jnp.nan, dtype)
    zi = jnp.zeros(n, int)
    z2 = jnp.zeros(2, dtype)
    return Accumulators(jnp.asarray(0, int), zi - 1, z, zi, nan, nan, zi, nan,
                        jnp.full(n, -jnp.inf, dtype), zi, z, z, z, jnp.asarray(0.0, dtype),
                        z, z, z, jnp.asarray(0, int), z, z, z, z2, z2, z, z, z, z,
                        (jnp.full(n_thr, jnp.nan, dtype), jnp.asarray(0, int))
                        if n_thr else ())


def _norms(e: Array) -> Array:
    """[‖e_xyz‖, ‖e_θψ‖]."""
    return jnp.stack([jnp.sqrt(jnp.sum(e[:3] ** 2)), jnp.sqrt(jnp.sum(e[3:] ** 2))])


def _nanmax(acc: Array, x: Array) -> Array:
    return jnp.where(jnp.isnan(x), acc, jnp.where(jnp.isnan(acc), x, jnp.maximum(acc, x)))


def update(acc: Accumulators, t: Array, log: dict[str, Array], masked: Array,
           tau_max: Array, mi: MetricInputs) -> Accumulators:
    """Add the sample logged at time ``t`` [s]; ``masked``: the run had stopped before t (the
    sample counts as NaN)."""
    nan = jnp.nan
    e = jnp.where(masked, nan, log["eta_e"])
    tc = jnp.where(masked, nan, log["tau_c"])
    ts = jnp.where(masked, nan, log["tau_sat"])
    oe = jnp.where(masked, nan, jnp.abs(log["F_r"] - log["f_l"]))
    ae = jnp.abs(e)
    outside = ~(ae <= mi.tol)  # NaN counts as outside
    i = acc.n
    first = i == 0
    dtv = jnp.abs(tc - acc.prev_tc)
    in_after = t >= mi.bound - _EPS_T
    u = ts / tau_max
    pt = acc.prev_t
    ap = jnp.abs(acc.prev_e)
    n, n_prev = _norms(e), _norms(acc.prev_e)

    def trap(total: Array, cur: Array, prev: Array) -> Array:
        return jnp.where(first, total, total + trapezoid_increment(pt, t, prev, cur))

    return Accumulators(
        n=i + 1,
        last_out=jnp.where(outside, i, acc.last_out),
        tail_sq=jnp.where(outside, 0.0, acc.tail_sq + e * e),
        tail_n=jnp.where(outside, 0, acc.tail_n + 1),
        max_tc=_nanmax(acc.max_tc, jnp.abs(tc)),
        max_ts=_nanmax(acc.max_ts, jnp.abs(ts)),
        sat_n=acc.sat_n + (jnp.abs(tc) > tau_max),
        obs_max=jnp.where(t >= mi.obs_t0 - _EPS_T, _nanmax(acc.obs_max, oe), acc.obs_max),
        after_max=jnp.where(in_after, jnp.maximum(acc.after_max, ae), acc.after_max),
        after_n=acc.after_n + in_after,
        # a difference counts in a window when both its samples are in it (the early window is
        # a prefix of the grid, the late one a suffix)
        tv_early=jnp.where(~first & (t <= T_SPLIT + _EPS_T), acc.tv_early + dtv, acc.tv_early),
        tv_late=jnp.where(~first & (acc.prev_t >= T_SPLIT - _EPS_T), acc.tv_late + dtv,
                          acc.tv_late),
        prev_tc=tc,
        prev_t=jnp.asarray(t, acc.prev_t.dtype),
        final_err=ae,
        eta_d0=jnp.where(first, log["eta_d"], acc.eta_d0),
        tail_max=jnp.where(outside, 0.0, jnp.maximum(acc.tail_max, ae)),
        sat_any_n=acc.sat_any_n + jnp.any(jnp.abs(tc) > tau_max),
        iae=trap(acc.iae, ae, ap),
        ise=trap(acc.ise, e * e, acc.prev_e * acc.prev_e),
        itae=trap(acc.itae, t * ae, pt * ap),
        iae_norm=trap(acc.iae_norm, n, n_prev),
        itae_norm=trap(acc.itae_norm, t * n, pt * n_prev),
        energy=trap(acc.energy, u * u, acc.prev_u * acc.prev_u),
        tv=jnp.where(first, acc.tv, acc.tv + dtv),
        prev_e=e,
        prev_u=u,
        thrust=_thrust(acc.thrust, log, masked),
    )


def _thrust(th: Any, log: dict[str, Array], masked: Array) -> Any:
    if not th:
        return th
    from .metrics import allocation_short

    f = jnp.where(masked, jnp.nan, log["f_cmd"])
    short = allocation_short(jnp.where(masked, jnp.nan, log["tau_box"]),
                             jnp.where(masked, jnp.nan, log["tau_alloc"]), jnp)
    return _nanmax(th[0], jnp.abs(f)), th[1] + short


def finish(acc: Any, times: np.ndarray, bound_s: float | None, tau_max: Any,
           tol: Any = DEFAULT_TOL) -> dict[str, Any]:
    """One run's accumulators (NumPy arrays, no run axis) on the log grid ``times`` [s] → the
    dictionary of :func:`ptauv.sim.metrics.metrics_from_arrays` (the observer window was
    applied in the loop)."""
    t = np.asarray(times, dtype=float)
    n = len(t)
    if int(acc.n) != n:
        raise ValueError(f"the accumulators hold {int(acc.n)} samples, the grid {n}")
    last = np.asarray(acc.last_out)
    settle = np.where(last < 0, t[0], t[np.minimum(last + 1, n - 1)])
    settle = np.where(last + 1 >= n, np.nan, settle)
    tail_n = np.asarray(acc.tail_n)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.where(np.isnan(settle) | (tail_n == 0), np.nan,
                       np.sqrt(np.asarray(acc.tail_sq) / np.maximum(tail_n, 1)))
    early, late = t[t <= T_SPLIT + _EPS_T], t[t >= T_SPLIT - _EPS_T]
    span_e = early[-1] - early[0] if len(early) > 1 else np.nan
    span_l = late[-1] - late[0] if len(late) > 1 else np.nan
    after = np.where(np.asarray(acc.after_n) > 0, np.asarray(acc.after_max), np.nan)
    tail_max = np.where(np.isnan(settle) | (tail_n == 0), np.nan, np.asarray(acc.tail_max))
    integrals = {k: np.asarray(getattr(acc, k)) for k in ("iae", "ise", "itae", "iae_norm",
                                                          "itae_norm", "energy", "tv")}
    out = assemble(bound_s, tol, settle, np.asarray(acc.max_tc), np.asarray(acc.max_ts),
                   tau_max, np.asarray(acc.sat_n) / n, np.asarray(acc.obs_max),
                   np.asarray(acc.final_err), rms, after,
                   np.asarray(acc.tv_early) / span_e, np.asarray(acc.tv_late) / span_l,
                   tail_max, int(acc.sat_any_n) / n, integrals)
    if acc.thrust:
        out.update(thrust_entries(np.asarray(acc.thrust[0]), int(acc.thrust[1]) / n))
    return out


def finish_batch(res: Any, times: np.ndarray, scns: Any, tol: Any = DEFAULT_TOL
                 ) -> list[dict[str, Any]]:
    """:func:`finish` for every run of a batched result ``res`` (a ``SimResult`` with
    ``metrics``), one dictionary per scenario of ``scns`` (the first ``len(scns)`` runs)."""
    import jax

    from .metrics import effective_tol

    acc = jax.tree_util.tree_map(np.asarray, res.metrics)
    return [finish(jax.tree_util.tree_map(lambda a, i=i: a[i], acc), times,
                   scn.controller.bound(), np.asarray(scn.actuator.tau_max),
                   effective_tol(scn, tol))
            for i, scn in enumerate(scns)]
