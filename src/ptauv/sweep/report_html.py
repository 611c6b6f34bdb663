"""report.html of a sweep (:mod:`ptauv.html_report`): summary.md's tables (the same cells,
sortable), every run in one sortable table, and interactive figures: the settling/bound ratio
per grid cell, and the ratio against the initial error and the fault severity (hover: the
run id)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..html_report import Page, scatter
from ..sim.state import STATUS_WORDS

_RUN_COLUMNS = (("run_id", "run id"), ("status", "status"), ("ratio_overall",
                "settling / bound"), ("settling_overall_s", "settling [s]"),
                ("bound_s", "bound [s]"), ("init_pos_error", "initial pos error [m]"),
                ("init_att_error", "initial att error [rad]"), ("fault_k_max", "max k"),
                ("fault_tau_a_max", "max |τ_a|"), ("dist_amp_max", "max dist amp"))


def _num(v: Any) -> str:
    x = float(v)
    if not np.isfinite(x):
        return "never" if np.isnan(x) else "∞"
    return f"{x:.4g}"


def write_html(sweep: Any, table: pd.DataFrame, out: Path, intro: list[str],
               cells_table: tuple[list[str], list[list[str]]],
               worst_table: tuple[list[str], list[list[str]]], names: dict[Any, str]) -> Path:
    """Write DIR/report.html; ``intro``: summary.md's description and run-count lines;
    ``cells_table``, ``worst_table``: its per-cell and worst-runs tables (header, cells);
    ``names``: each grid cell's label."""
    grid_cols = [c for c in table.columns if c.startswith("grid_")]
    page = Page(f"Sweep {sweep.spec.name}")
    for line in intro:
        page.paragraph(line.strip())
    page.paragraph("Click a column header to sort; click a legend entry to hide or show a "
                   "cell; drag to zoom, double-click to reset.", note=True)
    page.heading("Fraction of runs within the predefined bound")
    page.table(*cells_table, table_id="cells")
    page.heading("Worst runs")
    page.table(*worst_table, table_id="worst")
    cells = {c: sub for c, sub in table.groupby("cell")}
    for x, label in (("init_pos_error", "initial position error [m]"),
                     ("fault_k_max", "largest loss of effectiveness k")):
        groups = {}
        for c, sub in cells.items():
            r = sub["ratio_overall"].to_numpy(dtype=float)
            groups[names[c]] = (sub[x].to_numpy(dtype=float),
                                np.where(np.isfinite(r), r, np.nan), list(sub["run_id"]))
        fig = scatter(groups, f"settling time / bound against the {label}", label,
                      "settling / bound")
        fig.add_hline(y=1.0, line_dash="dash", annotation_text="bound")
        page.figure(fig)
    page.heading("Every run")
    cols = [(c, h) for c, h in _RUN_COLUMNS if c in table.columns] + [(g, g) for g in grid_cols]
    rows, values = [], []
    for _, r in table.iterrows():
        rows.append([STATUS_WORDS.get(int(r[c]), "?") if c == "status" else
                     str(r[c]) if c == "run_id" or c in grid_cols else _num(r[c])
                     for c, _ in cols])
        # a run that never settled sorts as the worst (∞), as summary.md ranks it
        values.append([r[c] if c == "run_id" or c in grid_cols else
                       (np.inf if np.isnan(float(r[c])) else float(r[c])) for c, _ in cols])
    page.table([h for _, h in cols], rows, values, table_id="runs", scroll=True)
    page.paragraph("The full per-run table is runs.parquet / runs.csv.", note=True)
    return page.write(Path(out) / "report.html")
