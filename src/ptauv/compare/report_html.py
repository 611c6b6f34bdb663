"""report.html of a comparison (:mod:`ptauv.html_report`): the scenarios and results tables of
report.md (the same cells, sortable), one interactive chart per compared metric (every run as
a point, a box per controller and scenario; hover: the run) and, per nominal scenario with
saved trajectories, the position and attitude error norms of every controller over time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..html_report import Page, box_by_group, lines

Table = tuple[list[str], list[list[str]]]


def write_html(cmp: Any, table: pd.DataFrame, scenarios: Table,
               results: tuple[list[str], list[list[str]], list[list[Any]]], legend: str,
               metrics: Any, out: Path) -> Path:
    """Write DIR/report.html from the per-run ``table`` (with the derived columns), report.md's
    scenarios and results tables (header, cells[, sort values]), its legend and the compared
    ``metrics`` ((column, label, log scale), ``ptauv.compare.report.METRICS``)."""
    page = Page(f"Comparison {cmp.spec.name}")
    if cmp.spec.description:
        page.paragraph(cmp.spec.description)
    page.paragraph(f"{len(cmp.controllers)} controllers × {len(cmp.scenarios)} scenarios, "
                   f"{len(table)} runs (seed {cmp.spec.seed}); metrics on a "
                   f"{cmp.spec.log_interval} s grid. Click a column header to sort; click a "
                   "legend entry to hide or show a controller; drag to zoom, double-click to "
                   "reset.", note=True)
    page.heading("Scenarios")
    page.table(*scenarios, table_id="scenarios")
    page.heading("Results")
    page.table(*results, table_id="results")
    page.paragraph(legend, note=True)
    scen = [s.label for s in cmp.scenarios]
    page.heading("Metrics, every run")
    for col, label, log in metrics:
        pts: dict[str, list[tuple[str, float, str]]] = {}
        for c in cmp.controllers:
            sub = table[table["controller_label"] == c]
            pts[c] = [(r["scenario"], float(r[col]), f"{r['scenario']} {c} {r['run_id']}")
                      for _, r in sub.iterrows() if r["scenario"] in scen]
        page.figure(box_by_group(pts, label, label, log=log))
    nominal = [s for s in cmp.scenarios if s.nominal and s.sweep.spec.trajectories]
    if nominal:
        import xarray as xr

        page.heading("Tracking errors of the nominal scenarios")
        for s in nominal:
            for part, sl, unit in (("position", slice(0, 3), "m"), ("attitude", slice(3, None),
                                                                    "rad")):
                series = {}
                for i, c in enumerate(cmp.controllers):
                    p = out / "runs" / s.label / "trajectories" / f"c{i:02d}-s000000.nc"
                    with xr.open_dataset(p) as ds:
                        e = np.asarray(ds["eta_e"].values)[:, sl]
                        series[c] = (ds["time"].values, np.linalg.norm(e, axis=1))
                page.figure(lines(series, f"{s.label}: {part} error norm", "t [s]",
                                  f"‖η_e {part}‖ [{unit}]", log=True))
    return page.write(out / "report.html")
