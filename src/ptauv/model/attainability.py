"""Attainability of a per-DOF box by a thruster layout: λ*, the per-DOF axis intercepts and the
failure table (``ptauv thrusters``).

λ* is the largest λ such that the whole box λ·[−τ_max, τ_max] (per-DOF
limits, the paper's by default) is attainable, B f = τ with f within the limits. The attainable
set is a convex polytope (a zonotope, the image of the thrust box), so the box is attainable
exactly when its 2^m vertices are (m = 5 or 6 DOF): one linear programme in λ and one thrust
vector per vertex (SciPy's HiGHS). The
per-DOF axis intercepts are the largest ±λ with λ·τ_max,i·e_i attainable (the other DOFs at
zero). A DOF is under-actuated exactly when λ* = 0.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .thrusters import ThrusterLayout


def _box_vertices(tau_max: Sequence[float]) -> np.ndarray:
    t = np.asarray(tau_max, dtype=float)
    return np.array([np.array(s) * t for s in itertools.product((-1.0, 1.0), repeat=len(t))])


def _max_scales(B: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                groups: Sequence[np.ndarray]) -> np.ndarray:
    """For each group (rows: target vectors v), max λ ≥ 0 such that λ·v is attainable for every
    row v of the group; all groups in one LP (HiGHS).

    The groups share no variable, so maximising the sum of their λ's maximises each one: one
    solve instead of one per group (``ptauv thrusters`` solves 37 instead of 407 for auv8)."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    m, n = B.shape
    sizes = [len(g) for g in groups]
    n_g, n_t = len(groups), sum(sizes)
    nv = n_g + n_t * n  # [λ_0 … λ_{G−1}, f for every target]
    c = np.zeros(nv)
    c[:n_g] = -1.0
    Bi, Bj = np.nonzero(B)
    rows, cols, vals = [], [], []
    t = 0
    for g, targets in enumerate(groups):
        for v in np.asarray(targets, dtype=float):
            r0 = t * m
            nz = np.nonzero(v)[0]
            rows.append(r0 + nz)
            cols.append(np.full(len(nz), g))
            vals.append(-v[nz])
            rows.append(r0 + Bi)
            cols.append(n_g + t * n + Bj)
            vals.append(B[Bi, Bj])
            t += 1
    A = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(n_t * m, nv)).tocsr()
    bounds = np.empty((nv, 2))
    bounds[:n_g] = (0.0, np.inf)
    bounds[n_g:] = np.tile(np.stack([lo, hi], 1).astype(float), (n_t, 1))
    res = linprog(c, A_eq=A, b_eq=np.zeros(n_t * m), bounds=bounds, method="highs")
    if res.status == 3:  # some group unbounded (a zero target): solve the groups one by one
        if n_g == 1:
            return np.array([np.inf])
        return np.concatenate([_max_scales(B, lo, hi, [g]) for g in groups])
    if not res.success:  # pragma: no cover - λ = 0, f = 0 is feasible when 0 ∈ [lo, hi]
        return np.zeros(n_g)
    return np.maximum(res.x[:n_g], 0.0) + 0.0  # no "-0.0"


def attainability(layout: ThrusterLayout, tau_max: Sequence[float]) -> float:
    """λ*: the largest λ with the box λ·[−τ_max, τ_max] attainable (its 2^m vertices)."""
    return float(_max_scales(layout.B, layout.f_min, layout.f_max, [_box_vertices(tau_max)])[0])


def _axis_targets(tau_max: Sequence[float]) -> list[np.ndarray]:
    """One group per DOF and sign: −τ_max,i·e_i, +τ_max,i·e_i, for i = 0 … m−1."""
    t = np.asarray(tau_max, dtype=float)
    return [s * t[i] * np.eye(len(t))[i][None] for i in range(len(t)) for s in (-1.0, 1.0)]


def intercepts(layout: ThrusterLayout, tau_max: Sequence[float]) -> np.ndarray:
    """Per DOF (rows) the largest λ with −λτ_max,i·e_i (column 0) and +λτ_max,i·e_i (column 1)
    attainable, the other DOFs held at zero."""
    lam = _max_scales(layout.B, layout.f_min, layout.f_max, _axis_targets(tau_max))
    return lam.reshape(len(tau_max), 2)


def failure_table(layout: ThrusterLayout, tau_max: Sequence[float], max_failed: int = 2
                  ) -> list[dict[str, Any]]:
    """Rank, λ* and the intercepts of the healthy layout and after every failure of up to
    ``max_failed`` thrusters."""
    rows = []
    for k in range(max_failed + 1):
        for which in itertools.combinations(range(layout.n), k):
            lay = layout.failed(which)
            lam = _max_scales(lay.B, lay.f_min, lay.f_max,  # λ* and the intercepts: one LP
                              [_box_vertices(tau_max), *_axis_targets(tau_max)])
            rows.append({"failed": tuple(layout.names[j] for j in which),
                         "rank": lay.rank(), "lambda_star": float(lam[0]),
                         "intercepts": lam[1:].reshape(len(tau_max), 2)})
    return rows
