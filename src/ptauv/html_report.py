"""Self-contained, explorable HTML reports (``report.html``) for ``compare``, ``sweep`` and
``falsify`` (``pip install 'ptauv[report]'``; ``docs/report_html.md``).

One page per study: the tables of its ``report.md`` (the same cells, sortable by clicking a
column's header: numeric columns sort by value), and interactive plotly figures (hover values,
toggle traces from the legend, zoom and pan). Everything is inside the file: plotly's
JavaScript is embedded once per page, no font, style sheet, MathJax or script is fetched, so
the page opens offline (from a USB stick). Labels are plain Unicode, never LaTeX.

The core never imports this module; the study drivers call :func:`available` and write the page
only when plotly is installed (they say once how to get it otherwise).
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import ownership

INSTALL_HINT = ("report.html not written: the explorable report needs plotly "
                "(pip install 'ptauv[report]')")
"""What the study commands print, once, without plotly."""

_SORT_JS = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('th').forEach(function (th, col) {
    th.addEventListener('click', function () {
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      var asc = th.getAttribute('data-order') !== 'asc';
      table.querySelectorAll('th').forEach(function (h) { h.removeAttribute('data-order'); });
      th.setAttribute('data-order', asc ? 'asc' : 'desc');
      rows.sort(function (a, b) {
        var x = a.cells[col].getAttribute('data-value');
        var y = b.cells[col].getAttribute('data-value');
        var nx = parseFloat(x), ny = parseFloat(y);
        var r = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : String(x).localeCompare(String(y));
        return asc ? r : -r;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"""

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1em; color: #222; }
h1, h2 { font-weight: 600; }
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
td:first-child, th:first-child, td.text { text-align: left; }
th { background: #f2f2f2; cursor: pointer; user-select: none; }
th[data-order='asc']::after { content: ' ▲'; }
th[data-order='desc']::after { content: ' ▼'; }
tbody tr:nth-child(even) { background: #fafafa; }
.note { color: #555; font-size: 0.9em; }
.scroll { max-height: 36em; overflow: auto; }
"""


def available() -> bool:
    """True when plotly (the ``report`` extra) can be imported."""
    try:
        import plotly  # noqa: F401
    except ImportError:
        return False
    return True


def plain(md: str) -> str:
    """A report.md cell or line as plain text: no ``**``, no backquotes, ``\\|`` → ``|``."""
    return str(md).replace("\\|", "|").replace("**", "").replace("`", "")


def _hover(label: str) -> str:
    """A label as literal text inside a plotly hovertemplate (no markup, no %{…} field)."""
    return html.escape(str(label)).replace("%{", "%\u200b{")


def _sort_value(v: Any) -> str:
    if isinstance(v, bool):
        return str(int(v))
    if isinstance(v, (int, float)):
        if math.isnan(v):
            return "-1e308"  # no value: sorts first ascending
        return repr(float(v)) if math.isfinite(v) else ("1e308" if v > 0 else "-1e308")
    return str(v)


class Page:
    """An HTML page built in order: headings, paragraphs, sortable tables and plotly figures;
    :meth:`write` saves it with plotly's JavaScript embedded once."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.parts: list[str] = [f"<h1>{html.escape(title)}</h1>"]
        self.n_tables = 0

    def heading(self, text: str, level: int = 2) -> None:
        self.parts.append(f"<h{level}>{html.escape(text)}</h{level}>")

    def paragraph(self, text: str, note: bool = False) -> None:
        cls = ' class="note"' if note else ""
        self.parts.append(f"<p{cls}>{html.escape(plain(text))}</p>")

    def table(self, head: Sequence[str], rows: Sequence[Sequence[str]],
              values: Sequence[Sequence[Any]] | None = None, *, table_id: str = "",
              scroll: bool = False) -> None:
        """A sortable table: ``rows`` are the cells as displayed (the strings report.md has),
        ``values`` the numbers they sort by (default: the cells)."""
        self.n_tables += 1
        tid = table_id or f"table{self.n_tables}"
        L = [f'<table class="sortable" id="{html.escape(tid)}"><thead><tr>']
        L += [f"<th>{html.escape(plain(h))}</th>" for h in head]
        L.append("</tr></thead><tbody>")
        for i, row in enumerate(rows):
            vals = values[i] if values is not None else row
            L.append("<tr>" + "".join(
                f'<td data-value="{html.escape(_sort_value(v), quote=True)}"'
                + ("" if isinstance(v, (int, float)) and not isinstance(v, bool)
                   else ' class="text"') + f">{html.escape(plain(c))}</td>"
                for c, v in zip(row, vals, strict=True)) + "</tr>")
        L.append("</tbody></table>")
        body = "".join(L)
        self.parts.append(f'<div class="scroll">{body}</div>' if scroll else body)

    def figure(self, fig: Any) -> None:
        """A plotly figure (its JavaScript is the page's, embedded once)."""
        fig.update_layout(margin=dict(l=60, r=20, t=50, b=50))
        self.parts.append(fig.to_html(full_html=False, include_plotlyjs=False,
                                      include_mathjax=False,
                                      config={"displaylogo": False, "responsive": True}))

    def write(self, path: Path) -> Path:
        from plotly.offline import get_plotlyjs

        doc = ("<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
               f"<title>{html.escape(self.title)}</title><style>{_CSS}</style>"
               f"<script type=\"text/javascript\">{get_plotlyjs()}</script></head><body>"
               + "\n".join(self.parts)
               + f"<script>{_SORT_JS}</script></body></html>")
        path = ownership.pending(Path(path))
        path.write_text(doc, encoding="utf-8")  # a name the output policy knows (no temp file)
        return path


def note(fig: Any, text: str) -> Any:
    """``fig`` with ``text`` written above its plot area (what a figure cannot draw)."""
    fig.add_annotation(text=text, showarrow=False, xref="paper", yref="paper", x=0.0, y=1.06,
                       xanchor="left")
    return fig


def _left_out(fig: Any, n: int, where: str = "") -> Any:
    if n:
        note(fig, f"{n} run(s) without a finite value (never settled, stopped or diverged"
             f"{where}) are not shown")
    return fig


def box_by_group(values: dict[str, list[tuple[str, float, str]]], title: str, y_label: str,
                 log: bool = False) -> Any:
    """One box (with every point, hover: the run) per group (e.g. controller) along a category
    axis (e.g. scenario): ``values[group] = [(category, value, run label), …]``; a legend entry
    per group toggles it. Non-finite values are left out (the table counts them)."""
    import plotly.graph_objects as go

    fig = go.Figure()
    dropped = 0
    for group, all_pts in values.items():
        pts = [p for p in all_pts if math.isfinite(p[1]) and (p[1] > 0 or not log)]
        dropped += len(all_pts) - len(pts)
        fig.add_trace(go.Box(x=[p[0] for p in pts], y=[p[1] for p in pts], name=group,
                             text=[_hover(p[2]) for p in pts], boxpoints="all", jitter=0.3,
                             pointpos=0, hovertemplate="%{text}<br>%{y:.4g}<extra>"
                             + _hover(group) + "</extra>"))
    fig.update_layout(title=title, boxmode="group", yaxis_title=y_label,
                      yaxis_type="log" if log else "linear", legend_title_text="click to toggle")
    return _left_out(fig, dropped, ": ∞ in the table")


def lines(series: dict[str, tuple[Sequence[float], Sequence[float]]], title: str,
          x_label: str, y_label: str, log: bool = False) -> Any:
    """One line per named series (x, y); the legend toggles them."""
    import plotly.graph_objects as go

    fig = go.Figure()
    for name, (x, y) in series.items():
        fig.add_trace(go.Scatter(x=list(map(float, x)), y=list(map(float, y)), mode="lines",
                                 name=name))
    fig.update_layout(title=title, xaxis_title=x_label, yaxis_title=y_label,
                      yaxis_type="log" if log else "linear", hovermode="x unified",
                      legend_title_text="click to toggle")
    return fig


def scatter(groups: dict[str, tuple[Sequence[float], Sequence[float], Sequence[str]]],
            title: str, x_label: str, y_label: str) -> Any:
    """Points per group (x, y, hover label); the legend toggles groups."""
    import plotly.graph_objects as go

    fig = go.Figure()
    dropped = 0
    for name, (x, y, text) in groups.items():
        keep = [i for i, v in enumerate(y) if math.isfinite(float(v))]
        dropped += len(y) - len(keep)
        fig.add_trace(go.Scatter(x=[float(x[i]) for i in keep], y=[float(y[i]) for i in keep],
                                 text=[_hover(text[i]) for i in keep], mode="markers", name=name,
                                 hovertemplate="%{text}<br>x %{x:.4g}<br>y %{y:.4g}"
                                 "<extra></extra>"))
    fig.update_layout(title=title, xaxis_title=x_label, yaxis_title=y_label,
                      legend_title_text="click to toggle")
    return _left_out(fig, dropped)
