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


def _max_scale(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, targets: np.ndarray) -> float:
    """max λ ≥ 0 such that λ·v is attainable for every row v of ``targets`` (one LP)."""
    from scipy.optimize import linprog

    m, n = B.shape
    k = len(targets)
    nv = 1 + k * n
    c = np.zeros(nv)
    c[0] = -1.0
    A = np.zeros((k * m, nv))
    for i, v in enumerate(targets):
        A[i * m:(i + 1) * m, 0] = -v
        A[i * m:(i + 1) * m, 1 + i * n:1 + (i + 1) * n] = B
    bounds = [(0.0, None)] + [(float(a), float(b)) for a, b in zip(lo, hi)] * k
    res = linprog(c, A_eq=A, b_eq=np.zeros(k * m), bounds=bounds, method="highs")
    if res.status == 3:  # unbounded: no thrust limit binds (cannot happen with finite limits)
        return float("inf")
    if not res.success:  # pragma: no cover - λ = 0, f = 0 is feasible when 0 ∈ [lo, hi]
        return 0.0
    return max(float(res.x[0]), 0.0) + 0.0  # no "-0.0"


def attainability(layout: ThrusterLayout, tau_max: Sequence[float]) -> float:
    """λ*: the largest λ with the box λ·[−τ_max, τ_max] attainable (its 2^m vertices)."""
    return _max_scale(layout.B, layout.f_min, layout.f_max, _box_vertices(tau_max))


def intercepts(layout: ThrusterLayout, tau_max: Sequence[float]) -> np.ndarray:
    """Per DOF (rows) the largest λ with −λτ_max,i·e_i (column 0) and +λτ_max,i·e_i (column 1)
    attainable, the other DOFs held at zero."""
    t = np.asarray(tau_max, dtype=float)
    out = np.zeros((len(t), 2))
    for i in range(len(t)):
        for k, s in enumerate((-1.0, 1.0)):
            e = np.zeros(len(t))
            e[i] = s * t[i]
            out[i, k] = _max_scale(layout.B, layout.f_min, layout.f_max, e[None])
    return out


def failure_table(layout: ThrusterLayout, tau_max: Sequence[float], max_failed: int = 2
                  ) -> list[dict[str, Any]]:
    """Rank, λ* and the intercepts of the healthy layout and after every failure of up to
    ``max_failed`` thrusters."""
    rows = []
    for k in range(max_failed + 1):
        for which in itertools.combinations(range(layout.n), k):
            lay = layout.failed(which)
            rows.append({"failed": tuple(layout.names[j] for j in which),
                         "rank": lay.rank(), "lambda_star": attainability(lay, tau_max),
                         "intercepts": intercepts(lay, tau_max)})
    return rows
