"""report.html of a falsification (:mod:`ptauv.html_report`): report.md's text and tables
(the same cells, sortable) and the search history as an interactive figure: every simulated
point's objective by phase (gradient ascent, CMA-ES, Monte Carlo; hover: its coordinates) and
the best found so far."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..html_report import Page, note, plain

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
    obj = np.array([r["objective"] for r in history], dtype=float)
    finite = obj[np.isfinite(obj)]
    # a failed run (diverged, pitch limit) scores +∞, the strongest counterexample: drawn at
    # the top of the axis with its own marker, and counted as the best from then on
    top = float(finite.max() + 0.1 * (np.ptp(finite) or 1.0)) if finite.size else 1.0
    failed = 0
    for phase in dict.fromkeys(r["phase"] for r in history):
        pts = [(i, r) for i, r in enumerate(history) if r["phase"] == phase]
        fin = [(i, r) for i, r in pts if np.isfinite(r["objective"])]
        inf = [(i, r) for i, r in pts if r["objective"] == np.inf]
        failed += len(inf)
        for sel, marker, label in ((fin, "circle", phase), (inf, "x", f"{phase}: failed (+∞)")):
            if not sel:
                continue
            fig.add_trace(go.Scatter(
                x=[i for i, _ in sel], y=[r["objective"] if np.isfinite(r["objective"]) else top
                                          for _, r in sel], mode="markers", name=label,
                marker_symbol=marker,
                text=["<br>".join(f"{n} = {r[n]:.4g}" for n in names) for _, r in sel],
                hovertemplate="evaluation %{x}<br>objective "
                + ("%{y:.4g}" if marker == "circle" else "+∞ (run failed)")
                + "<br>%{text}<extra></extra>"))
    best = np.maximum.accumulate(np.where(np.isnan(obj), -np.inf, obj))
    fig.add_trace(go.Scatter(x=list(range(len(obj))),
                             y=[float(b) if np.isfinite(b) else (top if b > 0 else None)
                                for b in best], mode="lines", name="best so far"))
    if failed:
        note(fig, f"{failed} evaluation(s) failed (diverged or pitch limit: objective +∞), "
             "drawn at the top")
    fig.update_layout(title=f"search history: {plain(s['objective'])} of every simulated point",
                      xaxis_title="evaluation (in order)", yaxis_title=s["objective"],
                      legend_title_text="click to toggle")
    page.heading("History")
    page.figure(fig)
    return page.write(Path(out) / "report.html")
