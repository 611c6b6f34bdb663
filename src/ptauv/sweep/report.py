"""The sweep summary: DIR/summary.md (and its figures) from the per-run table."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import ownership
from ..frames import dofs_in_table
from ..outputs import md_table
from ..plots.sweep import dependence, ratio_histogram, saturation
from ..sim.state import STATUS_WORDS


def cell_label(row: pd.Series, grid_cols: list[str]) -> str:
    return ", ".join(f"{c[5:]}={row[c]}" for c in grid_cols) or "base"


def within_fraction(sub: pd.DataFrame) -> tuple[float, float, float]:
    """(fraction of the runs of ``sub`` within their bound, its 95 % Clopper–Pearson
    interval)."""
    from ..sim.metrics import clopper_pearson

    w = sub["within_bound"].astype(float)
    lo, hi = clopper_pearson(int(w.sum()), len(w))
    return float(w.mean()), lo, hi


def _within(sub: pd.DataFrame) -> str:
    """Fraction of runs within their bound with its 95 % Clopper–Pearson interval, or
    "no bound" when the controller has none."""
    if sub["bound_s"].isna().all():
        return "no bound"
    frac, lo, hi = within_fraction(sub)
    return f"{frac:.3f} [{lo:.3f}, {hi:.3f}]"


def write_summary(sweep: Any, table: pd.DataFrame, out: Path, log: Any = print,
                  figures: bool = True) -> Path:
    """DIR/summary.md with figures under DIR/figures/, and (with plotly) DIR/report.html;
    ``figures=False``: summary.md alone (its tables)."""
    out = Path(out)
    grid_cols = [c for c in table.columns if c.startswith("grid_")]
    figs = {
        "ratio": ratio_histogram(table, out / "figures" / "settling_ratio_hist"),
        "dependence": dependence(table, out / "figures" / "fraction_vs_parameters", grid_cols),
        "saturation": saturation(table, out / "figures" / "saturation"),
    } if figures else {}
    ok = table["status"] == 0
    dofs = dofs_in_table(table.columns)
    L = [f"# Sweep `{sweep.spec.name}`\n"]
    if sweep.spec.description:
        L.append(sweep.spec.description + "\n")
    L.append(f"{len(table)} runs ({len(sweep.cells)} grid cell(s) × {sweep.spec.runs} samples, "
             f"seed {sweep.spec.seed}) of base `{sweep.spec.base}`; horizon "
             f"{sweep.base.config.t_final:g} s, dt {sweep.base.config.dt} s, "
             + ("**float32 loop** (docs/precision.md: settling times within one log interval "
                "of float64's, error floors and chattering precision-dependent), "
                if sweep.base.config.precision == "float32" else "")
             + f"metrics on a {sweep.spec.log_interval} s grid (settling-time resolution). "
             f"Diverged or stopped runs: {int((~ok).sum())}.\n")
    L.append("## Fraction of runs within the predefined bound\n")
    cells = cell_rows(table, grid_cols, dofs)  # summary.md and report.html
    L += md_table(*cells)
    bounded = table[table["bound_s"].notna()]
    if len(bounded) == len(table):
        L.append(f"\nOverall: **{_within(table)}** of {len(table)} runs settle within their "
                 "bound (1 cm / 0.005 rad tolerance; [95 % Clopper–Pearson interval]).\n")
    elif len(bounded):
        L.append(f"\nOverall: **{_within(bounded)}** of the {len(bounded)} runs whose controller "
                 f"has a predefined bound settle within it; {len(table) - len(bounded)} runs "
                 "have no bound.\n")
    else:
        L.append("\nNo controller in this sweep has a predefined bound (no bound).\n")
    L.append("## Worst runs\n")
    rerun = (f"ptauv sweep {shlex.quote(str(Path(sweep.source).resolve()))} --out "
             f"{shlex.quote(str(out.resolve()))}")
    L += md_table(*worst_rows(table, rerun))
    L.append("\n## Saturation\n")
    L.append("| DOF | runs saturating | mean fraction of time saturated | max | median "
             "max\\|τ_c\\|/τ_max |\n|---|---|---|---|---|")
    for d in dofs:
        f = table[f"sat_frac_{d}"].to_numpy(dtype=float)
        r = table[f"max_tau_c_{d}"].to_numpy(dtype=float) / table[f"tau_max_{d}"].to_numpy()
        L.append(f"| {d} | {np.mean(f > 0):.3f} | {np.nanmean(f):.4f} | {np.nanmax(f):.4f} | "
                 f"{np.nanmedian(r):.2f} |")
    L.append("\n## Figures\n" if figs else "")
    for key, p in figs.items():
        L.append(f"![{key}]({p.relative_to(out).as_posix()})\n")
    L.append("The per-run table is `runs.parquet` (and `runs.csv`): sampled parameters, SPEC "
             "section 9 metrics per DOF, `status` (0 ok, 1 non-finite, 2 pitch limit), "
             "`fail_time` and `fail_quantity`.\n")
    path = ownership.pending(out / "summary.md")
    path.write_text("\n".join(L))
    from ..html_report import INSTALL_HINT, available

    if not figures:
        pass
    elif available():
        from .report_html import write_html

        names = {c: f"{c}: {cell_label(sub.iloc[0], grid_cols)}"
                 for c, sub in table.groupby("cell")}
        write_html(sweep, table, out, L[1:3] if sweep.spec.description else L[1:2],
                   cells, worst_rows(table, None), names)
    else:
        log(INSTALL_HINT)
    return path


def cell_rows(table: pd.DataFrame, grid_cols: list[str], dofs: list[str]
              ) -> tuple[list[str], list[list[str]]]:
    """The per-cell table of summary.md and report.html: runs, the fraction within the bound
    (overall and per DOF), the settling/bound ratios, never settled and diverged."""
    head = (["cell", "runs", "within bound (overall)"] + [f"within ({d})" for d in dofs]
            + ["median ratio", "max ratio", "never settled", "diverged"])
    rows = []
    for cell, sub in table.groupby("cell"):
        label = cell_label(sub.iloc[0], grid_cols)
        per = []
        for d in dofs:
            r = sub[f"ratio_{d}"].to_numpy(dtype=float)
            per.append(f"{np.mean(np.isfinite(r) & (r <= 1.0)):.3f}")
        r = sub["ratio_overall"].to_numpy(dtype=float)
        fin = r[np.isfinite(r)]
        rows.append([f"{cell}: {label}", str(len(sub)), _within(sub)] + per
                    + [f"{np.median(fin) if fin.size else float('nan'):.3f}",
                       f"{fin.max() if fin.size else float('nan'):.3f}",
                       str(int(np.sum(~np.isfinite(r)))), str(int((sub["status"] != 0).sum()))])
    return head, rows


def worst_rows(table: pd.DataFrame, rerun: str | None, n: int = 10
               ) -> tuple[list[str], list[list[str]]]:
    """The worst runs (largest settling/bound ratio first; never settled first of all), as
    summary.md and report.html list them; ``rerun``: the command prefix of the re-run column
    (``None``: no column)."""
    worst = table.assign(_key=table["ratio_overall"].fillna(np.inf)).sort_values(
        ["_key", "run_id"], ascending=[False, True]).head(n)
    head = ["run id", "status", "overall settling / bound", "initial pos / att error", "max k",
            "max \\|τ_a\\|", "max dist amp"] + (["re-run"] if rerun is not None else [])
    rows = []
    for _, row in worst.iterrows():
        ratio = "never" if not np.isfinite(row["ratio_overall"]) else f"{row['ratio_overall']:.3f}"
        status = STATUS_WORDS.get(int(row["status"]), "?")
        rows.append([row["run_id"], status, ratio, f"{row['init_pos_error']:.3f} m / "
                     f"{row['init_att_error']:.3f} rad", f"{row['fault_k_max']:.3f}",
                     f"{row['fault_tau_a_max']:.2f}", f"{row['dist_amp_max']:.2f}"]
                    + ([f"`{rerun} --only {row['run_id']}`"] if rerun is not None else []))
    return head, rows
