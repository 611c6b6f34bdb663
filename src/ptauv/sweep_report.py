"""The sweep summary: DIR/summary.md and figures from the per-run table."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ._pytree import DOF_NAMES  # noqa: E402

DEPENDENCE = [("init_pos_error", "initial position error ‖(x,y,z)_e(0)‖ [m]"),
              ("init_att_error", "initial attitude error ‖(θ,ψ)_e(0)‖ [rad]"),
              ("fault_k_max", "max loss fraction k"),
              ("fault_tau_a_max", "max |bias τ_a| [N, N·m]"),
              ("dist_amp_max", "max disturbance amplitude [N, N·m]")]


def _cell_label(row: pd.Series, grid_cols: list[str]) -> str:
    return ", ".join(f"{c[5:]}={row[c]}" for c in grid_cols) or "base"


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path.with_suffix(".png"), dpi=120, bbox_inches="tight")
    fig.savefig(path.with_suffix(".svg"), bbox_inches="tight")
    plt.close(fig)
    return path.with_suffix(".png")


def _fig_ratio_hist(table: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharey=False)
    cols = [f"ratio_{d}" for d in DOF_NAMES] + ["ratio_overall"]
    titles = list(DOF_NAMES) + ["overall"]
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
    return _save(fig, path)


def _fig_dependence(table: pd.DataFrame, path: Path, grid_cols: list[str]) -> Path:
    """Fraction within the bound (top) and median settling/bound (bottom) per octile bin of each
    swept quantity, one line per grid cell."""
    fig, axes = plt.subplots(2, len(DEPENDENCE), figsize=(4 * len(DEPENDENCE), 6.2),
                             sharey="row", squeeze=False)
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
    return _save(fig, path)


def _fig_saturation(table: pd.DataFrame, path: Path) -> Path:
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    data = [table[f"sat_frac_{d}"].to_numpy(dtype=float) for d in DOF_NAMES]
    a1.boxplot(data, tick_labels=list(DOF_NAMES))
    a1.set_ylabel("fraction of time saturated")
    ratio = [table[f"max_tau_c_{d}"].to_numpy(dtype=float) / table[f"tau_max_{d}"].to_numpy()
             for d in DOF_NAMES]
    a2.boxplot(ratio, tick_labels=list(DOF_NAMES))
    a2.axhline(1.0, color="k", ls="--", lw=1)
    a2.set_yscale("log")
    a2.set_ylabel("max |τ_c| / τ_max")
    fig.suptitle("Saturation statistics")
    fig.tight_layout()
    return _save(fig, path)


def write_summary(sweep: Any, table: pd.DataFrame, out: Path) -> Path:
    """DIR/summary.md with figures under DIR/figures/."""
    out = Path(out)
    grid_cols = [c for c in table.columns if c.startswith("grid_")]
    figs = {
        "ratio": _fig_ratio_hist(table, out / "figures" / "settling_ratio_hist"),
        "dependence": _fig_dependence(table, out / "figures" / "fraction_vs_parameters",
                                      grid_cols),
        "saturation": _fig_saturation(table, out / "figures" / "saturation"),
    }
    ok = table["status"] == 0
    L = [f"# Sweep `{sweep.spec.name}`\n"]
    if sweep.spec.description:
        L.append(sweep.spec.description + "\n")
    L.append(f"{len(table)} runs ({len(sweep.cells)} grid cell(s) × {sweep.spec.runs} samples, "
             f"seed {sweep.spec.seed}) of base `{sweep.spec.base}`; horizon "
             f"{sweep.base['simulation']['t_final']:g} s, dt {sweep.base['simulation']['dt']} s, "
             f"metrics on a {sweep.spec.log_interval} s grid (settling-time resolution). "
             f"Diverged or stopped runs: {int((~ok).sum())}.\n")
    L.append("## Fraction of runs within the predefined bound\n")
    L.append("| cell | runs | within bound (overall) | " +
             " | ".join(f"within ({d})" for d in DOF_NAMES) +
             " | median ratio | max ratio | never settled | diverged |")
    L.append("|---|" + "---|" * 11)
    groups = table.groupby("cell")
    for cell, sub in groups:
        label = _cell_label(sub.iloc[0], grid_cols)
        per = []
        for d in DOF_NAMES:
            r = sub[f"ratio_{d}"].to_numpy(dtype=float)
            per.append(f"{np.mean(np.isfinite(r) & (r <= 1.0)):.3f}")
        r = sub["ratio_overall"].to_numpy(dtype=float)
        fin = r[np.isfinite(r)]
        L.append(f"| {cell}: {label} | {len(sub)} | {sub['within_bound'].mean():.3f} | "
                 + " | ".join(per) +
                 f" | {np.median(fin) if fin.size else float('nan'):.3f} | "
                 f"{fin.max() if fin.size else float('nan'):.3f} | "
                 f"{int(np.sum(~np.isfinite(r)))} | {int((sub['status'] != 0).sum())} |")
    L.append(f"\nOverall: **{table['within_bound'].mean():.3f}** of {len(table)} runs settle "
             "within their bound (1 cm / 0.005 rad tolerance).\n")
    L.append("## Worst runs\n")
    worst = table.assign(_key=table["ratio_overall"].fillna(np.inf)).sort_values(
        ["_key", "run_id"], ascending=[False, True]).head(10)
    L.append("| run id | status | overall settling / bound | initial pos / att error | max k "
             "| max \\|τ_a\\| | max dist amp | re-run |")
    L.append("|---|---|---|---|---|---|---|---|")
    for _, row in worst.iterrows():
        ratio = "never" if not np.isfinite(row["ratio_overall"]) else f"{row['ratio_overall']:.3f}"
        status = {0: "ok", 1: "non-finite", 2: "pitch limit"}.get(int(row["status"]), "?")
        L.append(f"| {row['run_id']} | {status} | {ratio} | {row['init_pos_error']:.3f} m / "
                 f"{row['init_att_error']:.3f} rad | {row['fault_k_max']:.3f} | "
                 f"{row['fault_tau_a_max']:.2f} | {row['dist_amp_max']:.2f} | "
                 f"`ptauv sweep {Path(sweep.source).name} --only {row['run_id']}` |")
    L.append("\n## Saturation\n")
    L.append("| DOF | runs saturating | mean fraction of time saturated | max | median "
             "max\\|τ_c\\|/τ_max |\n|---|---|---|---|---|")
    for d in DOF_NAMES:
        f = table[f"sat_frac_{d}"].to_numpy(dtype=float)
        r = table[f"max_tau_c_{d}"].to_numpy(dtype=float) / table[f"tau_max_{d}"].to_numpy()
        L.append(f"| {d} | {np.mean(f > 0):.3f} | {np.nanmean(f):.4f} | {np.nanmax(f):.4f} | "
                 f"{np.nanmedian(r):.2f} |")
    L.append("\n## Figures\n")
    for key, p in figs.items():
        L.append(f"![{key}]({p.relative_to(out).as_posix()})\n")
    L.append("The per-run table is `runs.parquet` (and `runs.csv`): sampled parameters, SPEC "
             "section 9 metrics per DOF, `status` (0 ok, 1 non-finite, 2 pitch limit), "
             "`fail_time` and `fail_quantity`.\n")
    path = out / "summary.md"
    path.write_text("\n".join(L))
    return path
