"""Reproducing the paper: one module per case (:mod:`.case1`, :mod:`.case2`), a shared
pipeline (:mod:`.common`), and both cases with one combined report (:func:`reproduce_all`)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .. import __version__, ownership
from ..outputs import now, write_provenance
from .case1 import CASE1_EXTRA_RUNS, CASE1_PAPER_RUNS, case1_report, reproduce_case1, run_case1
from .case2 import CASE2_REFERENCE, CASE2_RUNS, case2_report, reproduce_case2, run_case2
from .common import Report, load_presets


def reproduce_all(out: Path, t_final: float | None = None, progress: bool = True,
                  log: Callable[[str], None] = print) -> dict[str, Any]:
    """Both cases under DIR/case1 and DIR/case2, plus DIR/report.md (both reports, headings one
    level down, figure links relative to DIR) and DIR/metrics.json."""
    out = Path(out)
    start = now()
    load_presets(presets("all"), t_final)  # refuse an invalid --t-final before anything runs
    runs = {"case1": run_case1(out / "case1", t_final, progress, log),
            "case2": run_case2(out / "case2", t_final, progress, log)}
    reports = {"case1": case1_report, "case2": case2_report}
    parts = ["# ptauv reproduction of the paper (Cases 1 and 2)\n",
             "Each case's own report, results and figures are in `case1/` and `case2/`.\n"]
    for case, cr in runs.items():
        parts.append(reports[case](cr.by, cr.figures, cr.out,
                                   Report(level=1, prefix=f"{case}/")).text().removesuffix("\n"))
    ownership.pending(out / "report.md").write_text("\n\n".join(parts) + "\n")
    doc = {"case": "all", "ptauv_version": __version__,
           "cases": {case: cr.doc for case, cr in runs.items()}}
    ownership.pending(out / "metrics.json").write_text(json.dumps(doc, indent=2, allow_nan=False))
    write_provenance(out, start=start, inputs=[f"preset:{n}" for n in presets("all")])
    log(f"wrote {out / 'report.md'} and {out / 'metrics.json'}")
    return doc


def presets(case: str) -> list[str]:
    """The presets a case runs."""
    c1 = CASE1_PAPER_RUNS + CASE1_EXTRA_RUNS
    c2 = CASE2_RUNS + [CASE2_REFERENCE]
    return {"case1": c1, "case2": c2, "all": c1 + [n for n in c2 if n not in c1]}[case]


CASES: dict[str, Callable[..., Any]] = {"case1": reproduce_case1, "case2": reproduce_case2,
                                        "all": reproduce_all}
"""The cases ``ptauv reproduce`` knows, by name."""


def reproduce(case: str, out: Path, t_final: float | None = None, progress: bool = True,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run a case by name; returns its metrics document (``{"case": ..., "runs": [...]}``, or
    ``{"case": "all", "cases": {...}}``)."""
    return CASES[case](out, t_final=t_final, progress=progress, log=log)


__all__ = ["CASES", "presets", "reproduce", "reproduce_all", "reproduce_case1", "reproduce_case2",
           "CASE1_PAPER_RUNS", "CASE1_EXTRA_RUNS", "CASE2_RUNS", "CASE2_REFERENCE"]
