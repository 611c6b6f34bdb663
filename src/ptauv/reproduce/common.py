"""The reproduction pipeline shared by the paper's cases, and report formatting helpers."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import ownership
from ..outputs import now, write_provenance
from ..runner import RunResult, progress, run_spec, with_horizon, write_metrics, write_results
from ..scenario import ScenarioSpec, load_scenario


@dataclasses.dataclass
class Report:
    """A Markdown report whose heading levels and figure links can be shifted, so a combined
    report embeds a case's report without rewriting text (``level`` adds ``#``s, ``prefix`` is
    prepended to figure paths)."""

    level: int = 0
    prefix: str = ""
    lines: list[str] = dataclasses.field(default_factory=list)

    def h(self, n: int, text: str) -> None:
        self.lines.append("#" * (n + self.level) + f" {text}\n")

    def p(self, text: str) -> None:
        self.lines.append(text)

    def figure(self, key: str, path: Path, out: Path) -> None:
        self.lines.append(f"![{key}]({self.prefix}{path.relative_to(out).as_posix()})\n")

    def text(self) -> str:
        return "\n".join(self.lines)


@dataclasses.dataclass
class CaseRun:
    """What a case's reproduction produced: runs by name, figures, and its metrics document."""

    by: dict[str, RunResult]
    figures: dict[str, Path]
    doc: dict[str, Any]
    out: Path


ReportFn = Callable[[dict[str, RunResult], dict[str, Path], Path, Report], Report]


def load_presets(names: Sequence[str], t_final: float | None = None) -> list[ScenarioSpec]:
    """Load and validate presets (with the ``--t-final`` override), before anything runs."""
    return [with_horizon(load_scenario(n), t_final) for n in names]


def run_many(specs: Sequence[ScenarioSpec], show: bool, label: str,
             done: Callable[[RunResult], None] | None = None) -> list[RunResult]:
    """Run validated scenarios (with a progress bar); ``done`` is called with each result as
    it is ready (e.g. to write its files while the next one runs)."""
    out = []
    for s in progress(list(specs), label, show, key=lambda s: s.name):
        out.append(run_spec(s))
        if done is not None:
            done(out[-1])
    return out


def reproduce(case: str, names: Sequence[str], figures: Callable[..., dict[str, Path]],
              report: ReportFn, out: Path, t_final: float | None, show: bool,
              log: Callable[[str], None], reference: str | None = None) -> CaseRun:
    """The shared pipeline of a case: run the presets, write results, figures, metrics.json
    and report.md. A ``reference`` run is simulated for comparison but not part of the case's
    results (its metrics go under ``reference_case1``)."""
    out = Path(out)
    specs = load_presets(list(names) + ([reference] if reference else []), t_final)
    start = now()

    def done(r: RunResult) -> None:  # its files now (by a helper process, in the background)
        if r.name != reference:
            write_results([r], out)

    results = run_many(specs, show, case, done)
    by = {r.name: r for r in results}
    results = [r for r in results if r.name != reference]
    figs = figures(by, out / "figures")
    extra = {"reference_case1": by[reference].metrics} if reference else None
    doc_path = write_metrics(case, results, out, extra)
    path = out / "report.md"
    ownership.pending(path).write_text(report(by, figs, out, Report()).text())
    write_provenance(out, start=start, inputs=[i for s in specs for i in s.inputs])
    log(f"wrote {doc_path}, {path} and {len(figs)} figures under {out}")
    return CaseRun(by, figs, json.loads(doc_path.read_text()), out)


def fmt(x: Any, nd: int = 2) -> str:
    """A number for tables: ``never`` for None, yes/**no** for booleans."""
    if x is None:
        return "never"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    return f"{x:.{nd}f}"


def fmt_bound(x: float | None, nd: int = 1) -> str:
    return "no bound" if x is None else f"{x:.{nd}f}"


def fmt_within(m: dict[str, Any]) -> str:
    return "no bound" if m["bound_s"] is None else fmt(m["settled_within_bound"])


def vec(v: Sequence[Any], nd: int = 1) -> str:
    return " / ".join(fmt(x, nd) for x in v)


def sci(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2e}"


def metrics_table(results: Sequence[RunResult]) -> str:
    head = ("| run | observer | aux | bound [s] | settling x/y/z/θ/ψ [s] | overall [s] | within "
            "bound | max\\|τ_c\\| | max\\|sat τ_c\\| | saturated fraction | max\\|F_r−f_l\\| after "
            "T_c0 | final \\|η_e\\| |")
    lines = [head, "|" + "---|" * 12]
    for r in results:
        m = r.metrics
        lines.append(
            f"| {r.name} | {m['observer']} | {m['aux']} | {fmt_bound(m['bound_s'])} | "
            f"{vec(m['settling_time_s'], 2)} | {fmt(m['settling_time_overall_s'])} | "
            f"{fmt_within(m)} | {vec(m['max_abs_tau_commanded'], 0)} | "
            f"{vec(m['max_abs_tau_applied'], 0)} | {vec(m['saturation_fraction'], 3)} | "
            f"{vec(m['observer_error_max_after_Tc0'], 3)} | "
            f"{' / '.join(f'{x:.1e}' for x in m['final_abs_error'])} |")
    return "\n".join(lines)


def max_diff(a: RunResult, b: RunResult, var: str) -> float:
    return float(np.nanmax(np.abs(a.ds[var].values - b.ds[var].values)))
