"""Figures of a sweep's per-run table (PNG and SVG), without pyplot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..frames import dofs_in_table
from .runs import new_figure, save

DEPENDENCE = [("init_pos_error", "initial position error ‖(x,y,z)_e(0)‖ [m]"),
              ("init_att_error", "initial attitude error ‖(θ,ψ)_e(0)‖ (with roll: φ,θ,ψ) "
               "[rad]"),
              ("fault_k_max", "max loss fraction k"),
              ("fault_tau_a_max", "max |bias τ_a| [N, N·m]"),
              ("dist_amp_max", "max disturbance amplitude [N, N·m]")]


def ratio_histogram(table: pd.DataFrame, path: Path) -> Path:
    dofs = dofs_in_table(table.columns)
    ncol = (len(dofs) + 2) // 2
    fig = new_figure(figsize=(11 * ncol / 3, 6))
    axes = fig.subplots(2, ncol, sharey=False)
    cols = [f"ratio_{d}" for d in dofs] + ["ratio_overall"]
    titles = list(dofs) + ["overall"]
    for ax in axes.ravel()[len(cols):]:
        ax.set_visible(False)
    for ax, col, title in zip(axes.ravel(), cols, titles):
        v = table[col].to_numpy(dtype=float)
        finite = v[np.isfinite(v)]
        if finite.size:
            ax.hist(finite, bins=40, color="tab:blue", alpha=0.8)
        ax.axvline(1.0, color="k", ls="--", lw=1)
        never = int(np.sum(~np.isfinite(v)))
        ax.set_title(f"{title}" + (f" ({never} never settled)" if never else ""), fontsize=9)
        ax.set_xlabel("settling time / predefined bound", fontsize=8)
    fig.suptitle("Distribution of settling time over its predefined bound (1 = the bound)")
    fig.tight_layout()
    return save(fig, path, dpi=120)[0]


def dependence(table: pd.DataFrame, path: Path, grid_cols: list[str]) -> Path:
    """Fraction within the bound (top) and median settling/bound (bottom) per octile bin of each
    swept quantity, one line per grid cell."""
    fig = new_figure(figsize=(4 * len(DEPENDENCE), 6.2))
    axes = fig.subplots(2, len(DEPENDENCE), sharey="row", squeeze=False)
    groups = list(table.groupby(grid_cols)) if grid_cols else [((), table)]
    for j, (col, label) in enumerate(DEPENDENCE):
        top, bottom = axes[0, j], axes[1, j]
        for key, sub in groups:
            x = sub[col].to_numpy(dtype=float)
            wb = sub["within_bound"].to_numpy(dtype=float)
            ratio = sub["ratio_overall"].to_numpy(dtype=float)
            lab = ", ".join(map(str, key if isinstance(key, tuple) else (key,))) or "all"
            if np.ptp(x) == 0:
                fin = ratio[np.isfinite(ratio)]
                top.plot([x[0]], [wb.mean()], "o", label=lab)
                bottom.plot([x[0]], [np.median(fin) if fin.size else np.nan], "o")
                continue
            edges = np.unique(np.quantile(x, np.linspace(0, 1, 9)))
            idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
            bins = range(len(edges) - 1)
            frac = [wb[idx == b].mean() if np.any(idx == b) else np.nan for b in bins]
            med = [np.nanmedian(ratio[idx == b]) if np.any(np.isfinite(ratio[idx == b]))
                   else np.nan for b in bins]
            mid = 0.5 * (edges[:-1] + edges[1:])
            top.plot(mid, frac, "o-", ms=3, label=lab)
            bottom.plot(mid, med, "o-", ms=3)
        top.set_ylim(-0.05, 1.05)
        bottom.axhline(1.0, color="k", ls="--", lw=0.8)
        bottom.set_xlabel(label, fontsize=8)
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("fraction within bound")
    axes[1, 0].set_ylabel("median settling / bound")
    if grid_cols:
        axes[0, 0].legend(fontsize=7)
    fig.suptitle("Dependence on the swept parameters (octile bins)")
    fig.tight_layout()
    return save(fig, path, dpi=120)[0]


def saturation(table: pd.DataFrame, path: Path) -> Path:
    fig = new_figure(figsize=(10, 3.6))
    a1, a2 = fig.subplots(1, 2)
    dofs = dofs_in_table(table.columns)
    data = [table[f"sat_frac_{d}"].to_numpy(dtype=float) for d in dofs]
    a1.boxplot(data, tick_labels=list(dofs))
    a1.set_ylabel("fraction of time saturated")
    ratio = [table[f"max_tau_c_{d}"].to_numpy(dtype=float) / table[f"tau_max_{d}"].to_numpy()
             for d in dofs]
    a2.boxplot(ratio, tick_labels=list(dofs))
    a2.axhline(1.0, color="k", ls="--", lw=1)
    a2.set_yscale("log")
    a2.set_ylabel("max |τ_c| / τ_max")
    fig.suptitle("Saturation statistics")
    fig.tight_layout()
    return save(fig, path, dpi=120)[0]
