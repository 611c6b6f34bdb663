"""Performance metrics of a run (SPEC section 9).

All functions take NumPy arrays sampled on the logged time grid ``t`` [s] with a trailing DOF axis
of 5 (order x, y, z, θ, ψ). Time resolution is the log interval: a settling time is the first
logged instant after which the error stays inside the tolerance.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..blocks import config_block, param
from ..frames import ETA_UNITS
from ..integrate import trapezoid

DEFAULT_TOL = (0.01, 0.01, 0.01, 0.005, 0.005)
"""Settling tolerances: 1 cm in x, y, z and 0.005 rad in θ, ψ (SPEC section 9)."""


@config_block
class MetricsConfig:
    """How a run is scored (the ``[metrics]`` table of a scenario file)."""

    tol: tuple[float, ...] = param(DEFAULT_TOL, units=ETA_UNITS, gt=0,
                                   doc="settling tolerance per DOF (SPEC 9)", dof=True)


def effective_tol(scn: Any, tol: Sequence[float] = DEFAULT_TOL) -> np.ndarray:
    """The settling tolerance of a run: ``tol``, or with measurement noise
    max(tol_i, 3σ_i) per DOF (σ of the measured η component; :mod:`ptauv.model.sensors`)."""
    t = np.asarray(tol, dtype=float)
    sensors = getattr(scn, "sensors", None)
    if sensors is None:
        return t
    names = type(scn.vehicle).measurement_names()
    return np.maximum(t, 3.0 * np.asarray(sensors.sigma_eta(names), dtype=float))


def settling_time(t: np.ndarray, err: np.ndarray, tol: Sequence[float] = DEFAULT_TOL
                  ) -> np.ndarray:
    """Per-DOF earliest t after which |err| ≤ tol up to the end [s]; NaN if it never settles
    (the error is outside the tolerance at the last sample) or the data are non-finite."""
    t = np.asarray(t)
    e = np.abs(np.asarray(err))
    tol = np.asarray(tol, dtype=float)
    out = np.full(e.shape[-1], np.nan)
    for j in range(e.shape[-1]):
        col = e[:, j]
        outside = ~(col <= tol[j])  # NaN counts as outside
        if not outside.any():
            out[j] = t[0]
            continue
        last = int(np.nonzero(outside)[0][-1])
        if last + 1 < len(t):
            out[j] = t[last + 1]
    return out


def overall_settling_time(ts: np.ndarray) -> float:
    """max over DOFs; NaN if any DOF never settles."""
    ts = np.asarray(ts, dtype=float)
    return float(np.nan) if np.any(np.isnan(ts)) else float(np.max(ts))


def _nanmax0(x: np.ndarray) -> np.ndarray:
    """max over axis 0 ignoring NaN; NaN (no warning) where a column is all NaN or empty."""
    x = np.asarray(x, dtype=float)
    if x.shape[0] == 0:
        return np.full(x.shape[1:], np.nan)
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmax(x, axis=0)


def max_abs(x: np.ndarray) -> np.ndarray:
    """Per-DOF max |x| over time (NaN samples, e.g. after a failure, are ignored)."""
    return _nanmax0(np.abs(np.asarray(x)))


def saturation_fraction(tau_c: np.ndarray, tau_max: Sequence[float]) -> np.ndarray:
    """Per-DOF fraction of logged instants with |τ_c| > τ_max (the command is clipped)."""
    return np.mean(np.abs(np.asarray(tau_c)) > np.asarray(tau_max), axis=0)


def observer_error_max_after(t: np.ndarray, F_r: np.ndarray, f_l: np.ndarray,
                             t0: float) -> np.ndarray:
    """Per-DOF max |F_r − f_l| over t ≥ t0 [N or N·m]."""
    sel = np.asarray(t) >= t0 - 1e-12
    return _nanmax0(np.abs(np.asarray(F_r) - np.asarray(f_l))[sel])


def error_after(t: np.ndarray, err: np.ndarray, t_from: np.ndarray) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Per-DOF (RMS, max) of |err| over t ≥ t_from[j]; NaN where t_from is NaN."""
    t = np.asarray(t)
    e = np.asarray(err)
    rms = np.full(e.shape[-1], np.nan)
    mx = np.full(e.shape[-1], np.nan)
    for j, t0 in enumerate(np.asarray(t_from, dtype=float)):
        if np.isnan(t0):
            continue
        col = e[t >= t0 - 1e-12, j]
        if col.size == 0:
            continue
        rms[j] = float(np.sqrt(np.mean(col**2)))
        mx[j] = float(np.max(np.abs(col)))
    return rms, mx


def chattering_index(t: np.ndarray, tau_c: np.ndarray, t_split: float = 5.0
                     ) -> dict[str, np.ndarray]:
    """Total variation of τ_c per second, per DOF, before and after ``t_split`` [N/s, N·m/s].

    Computed on the logged samples: a coarse log interval under-reports fast oscillation.
    """
    t = np.asarray(t)
    x = np.asarray(tau_c)
    out = {}
    for key, sel in (("early", t <= t_split + 1e-12), ("late", t >= t_split - 1e-12)):
        ts, xs = t[sel], x[sel]
        span = ts[-1] - ts[0] if len(ts) > 1 else np.nan
        out[key] = np.sum(np.abs(np.diff(xs, axis=0)), axis=0) / span
    return out


def _trapz(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """∫ y dt over the grid ``t`` along axis 0 (:func:`ptauv.integrate.trapezoid`)."""
    return trapezoid(np.asarray(t, dtype=float), np.asarray(y, dtype=float), axis=0)


def integral_measures(t: np.ndarray, eta_e: np.ndarray, tau_sat: np.ndarray,
                      tau_c: np.ndarray, tau_max: Sequence[float]) -> dict[str, np.ndarray]:
    """The integral and effort measures of a run (trapezoidal rule on the log grid ``t``):

    - ``iae``, ``ise``, ``itae``: per DOF ∫|e_i| dt, ∫e_i² dt, ∫t|e_i| dt [m·s, m²·s, m·s²;
      rad for θ, ψ];
    - ``iae_norm``, ``itae_norm``: [position, attitude] ∫‖e‖ dt and ∫t‖e‖ dt of the position
      error (x, y, z) and the attitude error (θ, ψ) (Euclidean norms); the ISE of a group is the
      sum of its DOFs' ISE;
    - ``energy``: per DOF ∫ (sat(τ_c)_i / τ_max,i)² dt [s] (normalised control energy);
    - ``tv``: per DOF total variation Σ|Δτ_c,i| of the command over the whole run [N, N·m].

    A run that stopped (NaN samples) has NaN integrals.
    """
    e = np.asarray(eta_e, dtype=float)
    ae = np.abs(e)
    tt = np.asarray(t, dtype=float)[:, None]
    norms = np.stack([np.sqrt(np.sum(e[:, :3] ** 2, axis=1)),
                      np.sqrt(np.sum(e[:, 3:] ** 2, axis=1))], axis=1)
    u = np.asarray(tau_sat, dtype=float) / np.asarray(tau_max, dtype=float)
    x = np.asarray(tau_c, dtype=float)
    tv = np.sum(np.abs(np.diff(x, axis=0)), axis=0) if len(x) > 1 else np.zeros(x.shape[1:])
    return {"iae": _trapz(t, ae), "ise": _trapz(t, e * e), "itae": _trapz(t, tt * ae),
            "iae_norm": _trapz(t, norms), "itae_norm": _trapz(t, tt * norms),
            "energy": _trapz(t, u * u), "tv": tv}


def metrics_from_arrays(t: np.ndarray, eta_e: np.ndarray, tau_c: np.ndarray,
                        tau_sat: np.ndarray, F_r: np.ndarray, f_l: np.ndarray,
                        bound_s: float | None, tau_max: Sequence[float],
                        tol: Sequence[float] = DEFAULT_TOL,
                        observer_t0: float = 0.0,
                        thrust: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                        ) -> dict[str, Any]:
    """The SPEC section 9 metrics of one run from its (time, dof) arrays, as plain Python values
    (None for NaN: never settled / no data). ``bound_s`` is the controller's guaranteed settling
    bound, or ``None`` for a controller without one: then ``bound_s``, ``settled_within_bound``
    and ``max_abs_error_after`` are ``None`` ("no bound"). ``thrust``: with thrusters, the
    logged (f_cmd, tau_box, tau_alloc), adding :func:`thrust_entries`."""
    st = settling_time(t, eta_e, tol)
    rms, tail_max = error_after(t, eta_e, st)
    ch = chattering_index(t, tau_c)
    after = (error_after(t, eta_e, np.full(np.shape(eta_e)[-1], bound_s))[1]
             if bound_s is not None else None)
    sat_any = float(np.mean(np.any(np.abs(np.asarray(tau_c)) > np.asarray(tau_max), axis=1)))
    out = assemble(bound_s, tol, st, max_abs(tau_c), max_abs(tau_sat), tau_max,
                   saturation_fraction(tau_c, tau_max),
                   observer_error_max_after(t, F_r, f_l, observer_t0), np.abs(eta_e[-1]), rms,
                   after, ch["early"], ch["late"], tail_max, sat_any,
                   integral_measures(t, eta_e, tau_sat, tau_c, tau_max))
    if thrust is not None:
        f, box, alloc = (np.asarray(a, dtype=float) for a in thrust)
        out.update(thrust_entries(max_abs(f), float(np.mean(allocation_short(box, alloc)))))
    return out


def allocation_short(tau_box: Any, tau_alloc: Any, xp: Any = np) -> Any:
    """Per sample (last axis: DOFs): the allocation fell short of the box command, max_i
    |τ_alloc,i − τ_box,i| > 10⁻⁶ (1 + max_i |τ_box,i|) — the thrusters could not deliver it
    (``xp``: NumPy, or ``jax.numpy`` inside the loop; a NaN sample counts as not short)."""
    gap = xp.max(xp.abs(tau_alloc - tau_box), axis=-1)
    return gap > 1e-6 * (1.0 + xp.max(xp.abs(tau_box), axis=-1))


def thrust_entries(peak: np.ndarray, short_fraction: float) -> dict[str, Any]:
    """The thruster metrics of a run with a thruster layer: ``peak_thrust`` (max |f_cmd| per
    thruster [N]), ``peak_thrust_max`` (the largest [N]) and ``allocation_short_fraction`` (the
    fraction of log samples where the allocation fell short of the box command)."""
    peak = np.asarray(peak, dtype=float)
    return {"peak_thrust": _lst(peak),
            "peak_thrust_max": _num(float(np.nanmax(peak)) if np.any(np.isfinite(peak))
                                    else np.nan),
            "allocation_short_fraction": _num(float(short_fraction))}


def assemble(bound_s: float | None, tol: Sequence[float], settle: np.ndarray,
             max_tau_c: np.ndarray, max_tau_sat: np.ndarray, tau_max: Sequence[float],
             sat_frac: np.ndarray, obs_err: np.ndarray, final_err: np.ndarray,
             rms_after: np.ndarray, max_after_bound: np.ndarray | None,
             chatter_early: np.ndarray, chatter_late: np.ndarray, max_after_settle: np.ndarray,
             sat_any: float, integrals: dict[str, np.ndarray]) -> dict[str, Any]:
    """The metrics dictionary from its per-DOF parts (NaN → None), shared by the logged path
    (:func:`metrics_from_arrays`) and the online one (:func:`ptauv.sim.online.finish`).
    ``integrals``: the dictionary of :func:`integral_measures`."""
    overall = overall_settling_time(settle)
    has_bound = bound_s is not None
    tmax = np.asarray(tau_max, dtype=float)
    ise = np.asarray(integrals["ise"], dtype=float)
    energy = np.asarray(integrals["energy"], dtype=float)
    tv = np.asarray(integrals["tv"], dtype=float)
    return {
        "bound_s": float(bound_s) if has_bound else None,
        "tolerance": list(map(float, tol)),
        "settling_time_s": _lst(settle),
        "settling_time_overall_s": _num(overall),
        "settled_within_bound": (bool(np.isfinite(overall) and overall <= bound_s)
                                 if has_bound else None),
        "max_abs_tau_commanded": _lst(max_tau_c),
        "max_abs_tau_applied": _lst(max_tau_sat),
        "tau_max": _lst(np.asarray(tau_max, dtype=float)),
        "saturation_fraction": _lst(sat_frac),
        "observer_error_max_after_Tc0": _lst(obs_err),
        "final_abs_error": _lst(final_err),
        "rms_error_after_settling": _lst(rms_after),
        "max_abs_error_after": (_lst(max_after_bound) if has_bound and max_after_bound is not None
                                else [None] * len(settle)),
        "chattering_index": {"first_5s": _lst(chatter_early), "after_5s": _lst(chatter_late)},
        "max_abs_error_after_settling": _lst(max_after_settle),
        "saturation_fraction_any": _num(float(sat_any)),
        "iae": _lst(integrals["iae"]),
        "ise": _lst(ise),
        "itae": _lst(integrals["itae"]),
        "iae_position": _num(float(integrals["iae_norm"][0])),
        "iae_attitude": _num(float(integrals["iae_norm"][1])),
        "ise_position": _num(float(np.sum(ise[:3]))),
        "ise_attitude": _num(float(np.sum(ise[3:]))),
        "itae_position": _num(float(integrals["itae_norm"][0])),
        "itae_attitude": _num(float(integrals["itae_norm"][1])),
        "control_energy": _lst(energy),
        "control_energy_total": _num(float(np.sum(energy))),
        "total_variation_tau_c": _lst(tv),
        "total_variation_normalised": _num(float(np.sum(tv / tmax))),
        "peak_tau_c_normalised": _num(float(np.max(np.asarray(max_tau_c, dtype=float) / tmax))
                                      if np.all(np.isfinite(max_tau_c)) else np.nan),
    }


def _num(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def _lst(a: np.ndarray) -> list[float | None]:
    return [_num(float(v)) for v in np.asarray(a, dtype=float)]


def clopper_pearson(k: int, n: int, conf: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper–Pearson) two-sided confidence interval of a binomial proportion k/n.

    lower solves P(X ≥ k | p) = α/2 and upper P(X ≤ k | p) = α/2 (α = 1 − conf), by bisection
    on the binomial CDF (no SciPy needed); k = 0 gives lower 0, k = n upper 1, so 1000 of 1000
    gives [(α/2)^(1/1000), 1] = [0.9963, 1] at 95 %. (NaN, NaN) for n = 0.
    """
    import math

    k, n = int(k), int(n)
    if n == 0:
        return float("nan"), float("nan")
    if not 0 <= k <= n:
        raise ValueError(f"k = {k} must be within 0..n = {n}")
    alpha = 1.0 - float(conf)
    lf = np.concatenate([[0.0], np.cumsum(np.log(np.arange(1, n + 1)))])  # log i!
    i = np.arange(n + 1)
    logc = lf[n] - lf[i] - lf[n - i]

    def cdf(p: float, upto: int) -> float:  # P(X ≤ upto | p)
        if p <= 0.0:
            return 1.0
        if p >= 1.0:
            return 1.0 if upto >= n else 0.0
        lp = logc + i * math.log(p) + (n - i) * math.log1p(-p)
        return float(np.sum(np.exp(lp[: upto + 1])))

    def solve(upto: int, target: float) -> float:  # P(X ≤ upto | p) = target (decreasing in p)
        lo, hi = 0.0, 1.0
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if cdf(mid, upto) > target else (lo, mid)
        return 0.5 * (lo + hi)

    lower = 0.0 if k == 0 else solve(k - 1, 1.0 - alpha / 2)  # P(X ≥ k) = α/2
    upper = 1.0 if k == n else solve(k, alpha / 2)  # P(X ≤ k) = α/2
    return lower, upper
