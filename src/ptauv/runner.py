"""The run service: simulate a validated scenario, score it, and write its outputs.

Used by ``ptauv run``, by the paper reproductions (:mod:`ptauv.reproduce`) and by
``ptauv sweep --only``: one place that turns a :class:`~ptauv.scenario.ScenarioSpec` into a
Dataset, a metrics entry, result files and figures.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__, background, ownership
from .result_io import series, write_result_files
from .scenario import ScenarioSpec
from .sim.config import SimConfig
from .sim.results import run_metrics, simulate
from .sim.scenario import Scenario
from .sim.state import FAIL_LABELS, FAIL_NONE


@dataclasses.dataclass
class RunResult:
    """One finished run: its scenario file, runtime objects, Dataset and metrics."""

    spec: ScenarioSpec
    scenario: Scenario
    config: SimConfig
    ds: Any
    metrics: dict[str, Any]

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def failure(self) -> str | None:
        """The divergence message, or None for a run that finished."""
        m = self.metrics
        if m["status"] == "ok":
            return None
        return (f"{self.name}: simulation stopped at t = {m['fail_time']:.6g} s: {m['status']} "
                f"in {m['fail_quantity']}")


def with_horizon(spec: ScenarioSpec, t_final: float | None) -> ScenarioSpec:
    """``spec`` with another horizon (``--t-final``), validated exactly as ``t_final`` in the
    file (a :class:`~ptauv.scenario.ScenarioError` with the file's message otherwise)."""
    if t_final is None:
        return spec
    return spec.with_overrides(f"--t-final {t_final!r}", t_final=t_final)


def metrics_entry(spec: ScenarioSpec, scn: Scenario, cfg: SimConfig, ds: Any) -> dict[str, Any]:
    """The metrics.json entry of one run: SPEC section 9 metrics, identification, and the
    controller's own metrics (:meth:`~ptauv.control.base.Controller.extra_metrics`)."""
    ctrl, obs = scn.controller, scn.observer
    bound = ctrl.bound()
    t_c0 = obs.error_window_start()
    from .sim.metrics import effective_tol

    m = run_metrics(ds, bound, np.asarray(scn.actuator.tau_max),
                    effective_tol(scn, spec.metrics.tol), observer_t0=t_c0)
    code = int(ds["status"])
    entry: dict[str, Any] = {
        "name": spec.name,
        "description": spec.description,
        "controller": ctrl.kind,
        "observer": obs.label,
        "observer_is_oracle": bool(obs.oracle),
        "aux": ctrl.aux,
        "initial_state": np.asarray(scn.eta0).tolist(),
        "T_c": bound,
        "observer_T_c0": t_c0,
        "dt": cfg.dt,
        "precision": cfg.precision,
        "t_final": cfg.t_final,
        "log_interval": cfg.log_interval,
        "status": FAIL_LABELS[code],
        "fail_time": None if code == FAIL_NONE else float(ds["fail_time"]),
        "fail_quantity": None if code == FAIL_NONE else str(ds["fail_quantity"].values),
        **m,
    }
    logs = {v: series(ds, v) for v in ds.data_vars if ds[v].ndim == 2}
    entry.update(ctrl.extra_metrics(ds["time"].values, logs))
    return entry


def run_spec(spec: ScenarioSpec, t_final: float | None = None,
             raise_on_failure: bool = True) -> RunResult:
    """Simulate one validated scenario and compute its metrics. A run that diverges raises
    :class:`~ptauv.sim.results.SimulationDiverged`, or with ``raise_on_failure=False`` returns
    its result with the failure recorded (``metrics["status"]``, values after it NaN)."""
    spec = with_horizon(spec, t_final)
    scn, cfg = spec.build()
    ds = simulate(scn, cfg, name=spec.name, raise_on_failure=raise_on_failure)
    ds.attrs["scenario_name"] = spec.name
    ds.attrs["scenario_toml"] = spec.to_toml()
    return RunResult(spec, scn, cfg, ds, metrics_entry(spec, scn, cfg, ds))


def write_results(results: Sequence[RunResult], out: Path) -> None:
    """DIR/results/NAME.nc and NAME.csv for each run (by a helper process inside
    :func:`ptauv.background.background`)."""
    for r in results:
        ownership.pending(*(out / "results" / f"{r.name}.{ext}" for ext in ("nc", "csv")))
        background.call(write_result_files, r.ds, out / "results", r.name)


def write_metrics(case: str, results: Sequence[RunResult], out: Path,
                  extra: dict[str, Any] | None = None) -> Path:
    """DIR/metrics.json: every run's metrics entry (strict JSON: no NaN)."""
    doc = {"case": case, "ptauv_version": __version__, "runs": [r.metrics for r in results]}
    if extra:
        doc.update(extra)
    path = out / "metrics.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    ownership.pending(path).write_text(json.dumps(doc, indent=2, allow_nan=False))
    return path


def progress(items: Sequence[Any], label: str, show: bool,
             key: Any = str) -> Iterator[Any]:
    """Iterate ``items`` with a rich progress bar (when ``show``), naming each by ``key``."""
    if not show:
        yield from items
        return
    from rich.markup import escape
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress("[progress.description]{task.description}", BarColumn(),
                  MofNCompleteColumn(), TimeElapsedColumn(), transient=False) as prog:
        task = prog.add_task(escape(label), total=len(items))
        for it in items:
            prog.update(task, description=escape(f"{label}: {key(it)}"))
            yield it
            prog.advance(task)


def plot_horizon(r: RunResult) -> float:
    """The time span shown in a run's figures: twice the bound, or the whole horizon."""
    b = r.metrics["bound_s"]
    return min(r.config.t_final, 2 * b) if b is not None and math.isfinite(b) else \
        r.config.t_final


FIGURE_CHOICES = {"png,svg": ("png", "svg"), "png": ("png",), "svg": ("svg",), "none": ()}
"""``--figures`` values and the formats they write."""


def run_and_write(spec: ScenarioSpec, out: Path, t_final: float | None = None,
                  provenance: bool = True,
                  figures: tuple[str, ...] = ("png", "svg")) -> RunResult:
    """``ptauv run``: results, metrics.json, two figures (in ``figures`` formats; none when
    empty) and provenance.json (last) for one scenario in the prepared directory ``out``. A
    diverged run is written too, its failure recorded in the metrics (``status``,
    ``fail_time``, ``fail_quantity``)."""
    from .outputs import now, write_provenance

    start = now()
    r = run_spec(spec, t_final, raise_on_failure=False)
    write_results([r], out)
    write_metrics("custom", [r], out)
    if figures:  # (inside ptauv.background.background: drawn by helper processes)
        from .plots.runs import plot_control, plot_errors

        tmax = plot_horizon(r)
        b = r.metrics["bound_s"]
        marks = [(b, "bound")] if b is not None else []
        title = f"{r.name}: {r.scenario.label()}"  # from the blocks that ran
        plot_errors([(r.name, r.ds)], out / "figures" / f"{r.name}_errors", title, marks, tmax,
                    formats=figures)
        plot_control(r.ds, np.asarray(r.scenario.actuator.tau_max), out / "figures" /
                     f"{r.name}_control", title, tmax, formats=figures)
    if provenance:
        write_provenance(out, start=start, inputs=spec.inputs)
    return r
