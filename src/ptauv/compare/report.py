"""The comparison's outputs from its per-run table: table.md / table.csv (one row per
controller × scenario, Monte Carlo median and worst), report.md (rankings and, per controller,
where it fails or degrades) and the figures.

Aggregation: every metric is "lower is better"; a NaN (the run never settled, stopped, or has
no value after settling) counts as +∞ ("never") in the median and the worst, so a controller
cannot look better by failing. The fraction within the controller's bound comes with its exact
95 % Clopper–Pearson interval (``ptauv.sim.metrics.clopper_pearson``)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import ownership
from ..frames import dofs_in_table
from ..outputs import md_table

METRICS: tuple[tuple[str, str, bool], ...] = (
    ("settling_overall_s", "settling time [s]", False),
    ("iae_position", "IAE position [m·s]", True),
    ("iae_attitude", "IAE attitude [rad·s]", True),
    ("ise_position", "ISE position [m²·s]", True),
    ("ise_attitude", "ISE attitude [rad²·s]", True),
    ("itae_position", "ITAE position [m·s²]", True),
    ("itae_attitude", "ITAE attitude [rad·s²]", True),
    ("rms_after_tol", "max_i RMS error after settling / tol_i", False),
    ("max_after_tol", "max_i max error after settling / tol_i", False),
    ("control_energy_total", "control energy ∫Σ(sat τ_c/τ_max)² dt [s]", False),
    ("total_variation_normalised", "total variation Σ_i TV(τ_c,i)/τ_max,i", True),
    ("peak_tau_c_normalised", "peak max_i |τ_c,i|/τ_max,i", False),
    ("saturation_fraction_any", "fraction of time saturated (any DOF)", False),
)
"""(column, label, log scale in figures): the compared metrics, all lower-is-better."""

PER_DOF = ("settling_{}_s", "iae_{}", "energy_{}", "tv_{}", "sat_frac_{}", "max_tau_c_{}")
"""Per-DOF columns also aggregated into table.csv."""

SHORT = {"settling_overall_s": "settling [s]", "iae_position": "IAE pos",
         "iae_attitude": "IAE att", "itae_position": "ITAE pos", "rms_after_tol": "RMS after/tol",
         "control_energy_total": "energy [s]", "total_variation_normalised": "TV/τmax",
         "peak_tau_c_normalised": "peak/τmax", "saturation_fraction_any": "sat. frac"}
"""The metrics shown in table.md (the CSV holds them all)."""

NAMES = {**SHORT, "ise_position": "ISE pos", "ise_attitude": "ISE att",
         "itae_attitude": "ITAE att", "max_after_tol": "max after/tol"}
"""Short names of every compared metric (report.md)."""


def add_derived(table: pd.DataFrame, tol: dict[str, Any]) -> pd.DataFrame:
    """Columns ``rms_after_tol`` and ``max_after_tol`` (per scenario tolerance)."""
    t = table.copy()
    tols = np.array([tol[s] for s in t["scenario"]], dtype=float)
    dofs = dofs_in_table(t.columns)
    rms = t[[f"rms_after_{d}" for d in dofs]].to_numpy(dtype=float) / tols
    mx = t[[f"max_after_{d}" for d in dofs]].to_numpy(dtype=float) / tols
    with np.errstate(invalid="ignore"):
        t["rms_after_tol"] = np.where(np.isnan(rms).any(axis=1), np.nan, np.max(rms, axis=1))
        t["max_after_tol"] = np.where(np.isnan(mx).any(axis=1), np.nan, np.max(mx, axis=1))
    return t


def _agg(v: np.ndarray) -> tuple[float, float]:
    x = np.where(np.isnan(v), np.inf, v)
    return float(np.median(x)), float(np.max(x))


def aggregate(table: pd.DataFrame, controllers: list[str], scenarios: list[str]
              ) -> pd.DataFrame:
    """One row per (scenario, controller): runs, failures, settled and within-bound fractions
    (with the 95 % Clopper–Pearson interval), and median / worst of every metric."""
    from ..sim.metrics import clopper_pearson

    rows = []
    dofs = dofs_in_table(table.columns)
    for s in scenarios:
        for c in controllers:
            sub = table[(table["scenario"] == s) & (table["controller_label"] == c)]
            n = len(sub)
            row: dict[str, Any] = {"scenario": s, "controller": c,
                                   "controller_kind": sub["controller"].iloc[0],
                                   "observer": sub["observer"].iloc[0], "runs": n,
                                   "failures": int((sub["status"] != 0).sum())}
            settled = int(sub["settled"].sum())
            row["settled_fraction"] = settled / n
            bounded = sub["bound_s"].notna().all()
            row["bound_s"] = float(sub["bound_s"].iloc[0]) if bounded else np.nan
            if bounded:
                k = int(sub["within_bound"].astype(bool).sum())
                lo, hi = clopper_pearson(k, n)
                row.update(within_bound=k / n, within_lo=lo, within_hi=hi)
            else:
                row.update(within_bound=np.nan, within_lo=np.nan, within_hi=np.nan)
            cols = [m for m, _, _ in METRICS] + [p.format(d) for p in PER_DOF for d in dofs]
            for col in cols:
                med, worst = _agg(sub[col].to_numpy(dtype=float))
                row[f"{col}_median"], row[f"{col}_worst"] = med, worst
            rows.append(row)
    return pd.DataFrame(rows)


def _fmt(x: float) -> str:
    if not math.isfinite(x):
        return "∞" if x > 0 else "—"
    if x == 0:
        return "0"
    a = abs(x)
    return f"{x:.3g}" if 1e-3 <= a < 1e4 else f"{x:.2e}"


def _cell(row: pd.Series, col: str) -> str:
    med, worst = row[f"{col}_median"], row[f"{col}_worst"]
    return _fmt(med) if row["runs"] == 1 else f"{_fmt(med)} ({_fmt(worst)})"


def _within(row: pd.Series) -> str:
    if not np.isfinite(row["bound_s"]):
        return "no bound"
    if row["runs"] == 1:
        return "yes" if row["within_bound"] == 1 else "no"
    return f"{row['within_bound']:.3f} [{row['within_lo']:.3f}, {row['within_hi']:.3f}]"


def table_cells(agg: pd.DataFrame) -> tuple[list[str], list[list[str]], list[list[Any]]]:
    """The results table (table.md, report.md, report.html): its header, one row of cells per
    controller × scenario (Monte Carlo cells "median (worst)") and each cell's value to sort
    by (the median; the fraction within the bound)."""
    head = ["scenario", "controller", "runs", "bound [s]", "within bound [95 % CI]", "settled",
            "failures"] + list(SHORT.values())
    rows, values = [], []
    for _, r in agg.iterrows():
        rows.append([r["scenario"], r["controller"], str(r["runs"]),
                     _fmt(r["bound_s"]) if np.isfinite(r["bound_s"]) else "no bound",
                     _within(r), f"{r['settled_fraction']:.3g}", str(r["failures"])]
                    + [_cell(r, c) for c in SHORT])
        values.append([r["scenario"], r["controller"], int(r["runs"]), float(r["bound_s"]),
                       float(r["within_bound"]), float(r["settled_fraction"]),
                       int(r["failures"])] + [float(r[f"{c}_median"]) for c in SHORT])
    return head, rows, values


def rankings(agg: pd.DataFrame, scenarios: list[str]) -> list[str]:
    """Per metric, per scenario: controllers from best to worst by median (ties by worst)."""
    L = []
    for col, label, _ in METRICS:
        L.append(f"### {label}\n")
        L.append("| scenario | ranking (median) |\n|---|---|")
        for s in scenarios:
            sub = agg[agg["scenario"] == s].sort_values([f"{col}_median", f"{col}_worst",
                                                         "controller"])
            L.append(f"| {s} | " + " < ".join(
                f"{r['controller']} ({_fmt(r[f'{col}_median'])})" for _, r in sub.iterrows())
                + " |")
        L.append("")
    return L


DEGRADE = 2.0
"""A metric "degrades" in a scenario when its median is this many times the controller's own
median in the first scenario (the reference conditions of the comparison)."""


def conditions(agg: pd.DataFrame, controllers: list[str], scenarios: list[str]) -> list[str]:
    """For each controller: where it fails (diverged or stopped runs, never settled, outside
    its bound), where it degrades (×DEGRADE against the first scenario) and where it is the best
    or the worst of the compared controllers."""
    L = []
    ref = scenarios[0]
    for c in controllers:
        mine = agg[agg["controller"] == c].set_index("scenario")
        L.append(f"### {c} (`{mine['controller_kind'].iloc[0]}`)\n")
        items = []
        for s in scenarios:
            r = mine.loc[s]
            if r["failures"]:
                items.append(f"**fails** in `{s}`: {r['failures']} of {r['runs']} runs diverged "
                             "or stopped")
            if r["settled_fraction"] < 1:
                k = round(r["settled_fraction"] * r["runs"])
                items.append(f"**does not settle** in `{s}`: {k} of {r['runs']} runs settle "
                             "within the horizon")
            if np.isfinite(r["bound_s"]) and r["within_bound"] < 1:
                items.append(f"**misses its bound** ({_fmt(r['bound_s'])} s) in `{s}`: "
                             f"{_within(r)} within")
            if s != ref:
                worse = []
                for col, _label, _ in METRICS:
                    a, b = r[f"{col}_median"], mine.loc[ref, f"{col}_median"]
                    if np.isfinite(b) and b > 0 and (not np.isfinite(a) or a >= DEGRADE * b):
                        worse.append(f"{NAMES[col]} ×{_fmt(a / b)}")
                if worse:
                    items.append(f"degrades in `{s}` against `{ref}`: " + ", ".join(worse))
            sub = agg[agg["scenario"] == s]
            best = [SHORT[col] for col in SHORT if len(sub) > 1
                    and r[f"{col}_median"] == sub[f"{col}_median"].min()
                    and (sub[f"{col}_median"] == r[f"{col}_median"]).sum() == 1]
            worst = [SHORT[col] for col in SHORT if len(sub) > 1
                     and r[f"{col}_median"] == sub[f"{col}_median"].max()
                     and (sub[f"{col}_median"] == r[f"{col}_median"]).sum() == 1]
            if best:
                items.append(f"best in `{s}` on: {', '.join(best)}")
            if worst:
                items.append(f"worst in `{s}` on: {', '.join(worst)}")
        L += [f"- {x}" for x in items] or ["- no failure or degradation in these scenarios"]
        L.append("")
    return L


def write_outputs(cmp: Any, table: pd.DataFrame, out: Path, figures: bool = True,
                  log: Any = print) -> None:
    """table.md, table.csv, report.md, the figures and (with plotly) report.html of a finished
    comparison."""
    controllers = list(cmp.controllers)
    scenarios = [s.label for s in cmp.scenarios]
    from ..sim.metrics import effective_tol

    tol = {s.label: list(effective_tol(s.sweep.cells[0].spec.scenario,
                                       s.sweep.cells[0].spec.metrics.tol))
           for s in cmp.scenarios}
    table = add_derived(table, tol)
    agg = aggregate(table, controllers, scenarios)
    agg.to_csv(ownership.pending(out / "table.csv"), index=False)
    results = table_cells(agg)  # table.md, report.md and report.html
    md = "\n".join(md_table(*results[:2])) + "\n"
    ownership.pending(out / "table.md").write_text(f"# Comparison `{cmp.spec.name}`\n\n" + md
                                                   + _legend())
    figs = make_figures(cmp, table, out) if figures else []
    L = [f"# Comparison `{cmp.spec.name}`\n"]
    if cmp.spec.description:
        L.append(cmp.spec.description + "\n")
    L.append(f"{len(controllers)} controllers × {len(scenarios)} scenarios, {len(table)} runs "
             f"(seed {cmp.spec.seed}); metrics on a {cmp.spec.log_interval} s grid. Re-run one "
             "pair alone with `ptauv run DIR/scenarios/SCENARIO/CONTROLLER.toml` (nominal "
             "scenarios; for a Monte Carlo scenario that file is the centre of its sample).\n")
    L.append("## Scenarios\n")
    scen_table = scenario_cells(cmp)
    L += md_table(*scen_table)
    if any(s.sweep.cells[0].spec.config.precision == "float32" for s in cmp.scenarios):
        L.append("\nThe loop ran in **float32** (docs/precision.md): verdicts and settling "
                 "times as float64's to one log interval in the measured studies; the error "
                 "floor, chattering and observer error after settling are precision-dependent.")
    L.append("\n## Results\n")
    L.append(md + _legend())
    L.append("## Ranking per metric\n")
    L += rankings(agg, scenarios)
    L.append("## Where each controller fails or degrades\n")
    L.append(f"Degrades: the scenario's median is at least {DEGRADE:g}× the controller's own "
             f"median in `{scenarios[0]}` (the reference conditions; a harder scenario, such as "
             "a larger initial error, raises the error integrals of every controller, so read "
             "these ratios across controllers). Best / worst: the lowest / highest median of "
             "the compared controllers on the metrics of the table.\n")
    L += conditions(agg, controllers, scenarios)
    if figs:
        L.append("## Figures\n")
        for p in figs:
            L.append(f"![{p.stem}]({p.relative_to(out).as_posix()})\n")
    ownership.pending(out / "report.md").write_text("\n".join(L))
    from ..html_report import INSTALL_HINT, available

    if available():
        from .report_html import write_html

        write_html(cmp, table, scen_table, results, legend(), METRICS, out)
    else:
        log(INSTALL_HINT)


def scenario_cells(cmp: Any) -> tuple[list[str], list[list[str]]]:
    """The scenarios table of report.md and report.html."""
    head = ["scenario", "runs per controller", "observer", "control period [s]", "horizon [s]",
            "description"]
    rows = []
    for s in cmp.scenarios:
        spec = s.sweep.cells[0].spec
        cp = spec.config.control_period
        rows.append([s.label, str(s.runs), spec.observer.kind,
                     "continuous" if cp is None else f"{cp:g}", f"{spec.config.t_final:g}",
                     spec.description])
    return head, rows


def legend() -> str:
    """The results table's legend (table.md, report.md, report.html)."""
    return _legend().strip()


def _legend() -> str:
    return ("\nMonte Carlo cells: median (worst). ∞: a run never settled, stopped or diverged "
            "(counted as the worst value). Within bound: the fraction of runs whose overall "
            "settling time is within the controller's predefined bound, with its 95 % "
            "Clopper–Pearson interval (\"no bound\": the controller guarantees none; "
            "void under saturation for the sliding-mode bounds: docs/compare.md, \"The bounds "
            "under saturation\").\n")


def make_figures(cmp: Any, table: pd.DataFrame, out: Path) -> list[Path]:
    """Per nominal scenario: error norms and effort overlaid, and the 3-D path of every
    controller; per metric: one chart (a bar per controller and scenario, or a box for the
    Monte Carlo scenarios). Returns the PNG paths."""
    import xarray as xr

    from ..plots.compare import errors_and_effort, metric_chart, path_3d

    figs: list[Path] = []
    fig_dir = out / "figures"
    for s in cmp.scenarios:
        if not s.nominal or not s.sweep.spec.trajectories:  # no saved trajectories
            continue
        runs = []
        for i, c in enumerate(cmp.controllers):
            p = out / "runs" / s.label / "trajectories" / f"c{i:02d}-s000000.nc"
            with xr.open_dataset(p) as ds:
                runs.append((c, ds.load()))
        tau_max = np.asarray(s.sweep.cells[0].spec.scenario.actuator.tau_max)
        figs.append(errors_and_effort(runs, tau_max, fig_dir / f"errors_{s.label}",
                                      f"{s.label}: error norms and control effort")[0])
        figs.append(path_3d(runs, fig_dir / f"path3d_{s.label}",
                            f"{s.label}: path of each controller")[0])
    scen = [s.label for s in cmp.scenarios]
    for col, label, log in METRICS:
        figs.append(metric_chart(table, col, label, list(cmp.controllers), scen,
                                 fig_dir / f"metric_{col}", log=log)[0])
    return figs
