"""report.html of a falsification (:mod:`ptauv.html_report`): report.md's text and tables
(the same cells, sortable) and the search history as an interactive figure: every simulated
point's objective by phase (gradient ascent, CMA-ES, Monte Carlo; hover: its coordinates) and
the best found so far."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..html_report import Page, plain

Table = tuple[list[str], list[list[str]]]


def write_html(s: dict[str, Any], history: list[dict[str, Any]], report: str, methods: Table,
               coordinates: Table, out: Path) -> Path:
    """Write DIR/report.html from the summary ``s`` (falsify.json), the history rows
    (history.csv), report.md's text (its prose lines become the page's paragraphs) and its two
    tables (header, cells)."""
    import plotly.graph_objects as go

    page = Page(f"Falsification {s['name']}")
    prose = [ln for ln in report.splitlines()[1:]
             if ln.strip() and not ln.startswith(("|", "!", "#"))]
    page.paragraph(prose[0])
    page.heading("Search against Monte Carlo")
    page.table(*methods, table_id="methods")
    for line in prose[1:]:
        page.paragraph(line)
    page.heading("The worst case")
    page.table(*coordinates, table_id="coordinates")
    names = [d["name"] for d in s["searched"]]
    fig = go.Figure()
    best = -np.inf
    xs, ys = [], []
    for phase in dict.fromkeys(r["phase"] for r in history):
        pts = [(i, r) for i, r in enumerate(history) if r["phase"] == phase]
        fig.add_trace(go.Scatter(
            x=[i for i, _ in pts], y=[r["objective"] for _, r in pts], mode="markers",
            name=phase, text=["<br>".join(f"{n} = {r[n]:.4g}" for n in names)
                              for _, r in pts],
            hovertemplate="evaluation %{x}<br>objective %{y:.4g}<br>%{text}<extra>" + phase
                          + "</extra>"))
    for i, r in enumerate(history):
        if np.isfinite(r["objective"]):
            best = max(best, r["objective"])
        xs.append(i)
        ys.append(best if np.isfinite(best) else None)
    fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines", name="best so far"))
    fig.update_layout(title=f"search history: {plain(s['objective'])} of every simulated point",
                      xaxis_title="evaluation (in order)", yaxis_title=s["objective"],
                      legend_title_text="click to toggle")
    page.heading("History")
    page.figure(fig)
    return page.write(Path(out) / "report.html")
