"""``ptauv reproduce robustness``: how the predefined-time guarantees degrade with measurement
noise, control rate and an ocean current (issue 13).

Controllers: the PT sliding-mode controller (``case1_ic1_tc15``), the PT backstepping controller
(``case2_ic1_tc15``) and the boundary-layer SMC baseline (``case1_ic1_bl_smc``); observers: the
implementable ``levant``, ``ptsmo`` and ``ndo``. Conditions (the paper's Case 1 from IC1 with its
faults and disturbance otherwise):

- noise: no sensors, then the default sensor set (docs/sensors_ocean.md) with every σ × 1, 3, 10,
  control at 100 Hz;
- control rate: 1000, 100, 50, 20, 10 Hz (the discrete-time controller, `docs/discrete.md`;
  true state);
- current: a constant 0.3 m/s cross current (east), control at 100 Hz, true state.

It runs as one comparison (``ptauv.compare``: one scenario per observer × condition, the
controllers as cells) and writes ``robustness.md`` with the table, the curves and, for each
controller and observer, the first condition on each axis where a predefined-time claim
(settling within the bound) stops holding.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import ownership
from ..model.sensors import default_sigma

CONTROLLERS = {"pt_smc": "case1_ic1_tc15", "pt_backstepping": "case2_ic1_tc15",
               "bl_smc": "case1_ic1_bl_smc"}
OBSERVERS = {"levant": {"kind": "levant", "L": 2000.0},
             "ptsmo": "case1_ic1_tc15_ptsmo", "ndo": {"kind": "ndo"}}
NOISE = (0, 1, 3, 10)
RATES = (1000, 100, 50, 20, 10)
CURRENT = 0.3
BASE_RATE = 100


def _observer_table(ref: Any) -> dict[str, Any]:
    if isinstance(ref, dict):
        return dict(ref)
    from ..scenario import load_scenario

    return load_scenario(ref).to_dict()["observer"]


def conditions(noise: tuple[float, ...] = NOISE, rates: tuple[int, ...] = RATES,
               current: float = CURRENT) -> list[tuple[str, str, float, dict[str, Any]]]:
    """(label, axis, level, scenario tables) of every condition."""
    out: list[tuple[str, str, float, dict[str, Any]]] = []
    for k in noise:
        tables: dict[str, Any] = {"simulation": {"control_period": 1.0 / BASE_RATE}}
        if k:
            tables["sensors"] = {key: (np.asarray(v) * k).tolist() if isinstance(v, list)
                                 else v * k for key, v in default_sigma().items()}
        out.append((f"noise{k:g}", "noise", float(k), tables))
    for r in rates:
        out.append((f"rate{r}", "rate", float(r),
                    {"simulation": {"control_period": 1.0 / r}}))
    out.append(("current", "current", current,
                {"simulation": {"control_period": 1.0 / BASE_RATE},
                 "current": {"velocity": [0.0, current, 0.0]}}))
    return out


def compare_spec(t_final: float = 30.0, noise: tuple[float, ...] = NOISE,
                 rates: tuple[int, ...] = RATES, observers: tuple[str, ...] | None = None,
                 log_interval: float = 0.01, controllers: tuple[str, ...] | None = None
                 ) -> dict[str, Any]:
    """The comparison (a compare-file mapping) the study runs (``observers``, ``controllers``:
    a subset of :data:`OBSERVERS`, :data:`CONTROLLERS` by label; default all)."""
    obs = {k: v for k, v in OBSERVERS.items() if observers is None or k in observers}
    ctrl = {k: v for k, v in CONTROLLERS.items() if controllers is None or k in controllers}
    scenarios: dict[str, Any] = {}
    for o_label, o_ref in obs.items():
        for c_label, _, _, tables in conditions(noise, rates):
            scenarios[f"{o_label}-{c_label}"] = {"base": "case1_ic1_tc15", **tables,
                                                "observer": _observer_table(o_ref)}
    return {"name": "robustness", "seed": 13, "chunk_size": 1, "t_final": t_final,
            "log_interval": log_interval,
            "description": "PT controllers and a baseline under noise, control rate and current",
            "controllers": {k: {"from": v} for k, v in ctrl.items()},
            "scenarios": scenarios}


AXES = (("noise", "noise level (× the default sensor set; 0: true state)"),
        ("rate", "control rate [Hz]"))
METRICS = (("settling_overall_s", "settling time [s] (∞: not settled)"),
           ("rms_true", "RMS true position error after settling [m]"),
           ("total_variation_normalised", "chattering Σ TV(τ_c)/τ_max"),
           ("saturation_fraction_any", "fraction of time saturated"))


def run_robustness(out: Path, t_final: float | None = None, progress: bool = True,
                   log: Callable[[str], None] = print, workers: int | None = None,
                   quick: bool = False) -> pd.DataFrame:
    """Run the study into ``out`` (DIR/compare/ holds the comparison); returns its table."""
    from ..compare import compare_from_dict, run_compare

    kw: dict[str, Any] = {}
    if quick:  # the test: one observer, the PT SMC and the baseline, fewer levels (noise0 is
        # also the 100 Hz rate level: control at 100 Hz on the true state)
        kw = {"noise": (0, 3), "rates": (10,), "observers": ("levant",),
              "controllers": ("pt_smc", "bl_smc")}
    spec = compare_spec(t_final or 30.0, **kw)
    cmp = compare_from_dict(spec, "robustness study")
    table = run_compare(cmp, out / "compare", workers=workers, progress=progress, log=log,
                        figures=False, overwrite=True)
    rows = _summarise(table, conditions(kw.get("noise", NOISE), kw.get("rates", RATES)))
    write_report(rows, out, t_final or 30.0)
    return rows


def _summarise(table: pd.DataFrame, conds_run: list[tuple[str, str, float, Any]]
               ) -> pd.DataFrame:
    conds = {label: (axis, level) for label, axis, level, _ in conds_run}
    rows = []
    for _, r in table.iterrows():
        obs, cond = r["scenario"].split("-", 1)
        axis, level = conds[cond]
        rows.append({"observer": obs, "condition": cond, "axis": axis, "level": level,
                     "controller": r["controller_label"], "bound_s": r["bound_s"],
                     "settling_overall_s": r["settling_overall_s"],
                     "within_bound": r["within_bound"], "status": r["status"],
                     "rms_true": float(np.sqrt(sum(r[f"rms_after_{d}"] ** 2
                                                   for d in ("x", "y", "z")))),
                     "total_variation_normalised": r["total_variation_normalised"],
                     "saturation_fraction_any": r["saturation_fraction_any"]})
    return pd.DataFrame(rows)


def _first(g: pd.DataFrame, axis: str, descending: bool) -> str:
    """The first level along ``axis`` (ascending noise, descending rate) whose run does not
    settle within its bound."""
    s = g[g["axis"] == axis].sort_values("level", ascending=not descending)
    bad = s[~s["within_bound"].astype("boolean").fillna(False).astype(bool)]
    return "holds at every level" if bad.empty else f"{bad['level'].iloc[0]:g}"


def write_report(rows: pd.DataFrame, out: Path, t_final: float) -> None:
    """robustness.md, robustness.csv and the curves."""
    from ..plots.studies import robustness_curves

    out.mkdir(parents=True, exist_ok=True)
    rows.to_csv(ownership.pending(out / "robustness.csv"), index=False)
    figs = [robustness_curves(rows, axis, xlabel, METRICS, out / "figures" / f"robustness_{axis}")
            for axis, xlabel in AXES if not rows[rows["axis"] == axis].empty]
    L = ["# Robustness of the predefined-time claims\n",
         f"Case 1 from IC1 (paper faults and disturbance), {t_final:g} s, tolerance max(1 cm or "
         "0.005 rad, 3σ of the measurement). Noise: the default sensor set "
         "(docs/sensors_ocean.md) with every σ scaled, control at 100 Hz; rate: the "
         "discrete-time controller (docs/discrete.md) on the true state; current: 0.3 m/s "
         "east, 100 Hz, true state. `x` on a curve: not settled within the horizon. Runs: "
         "`compare/` (a `ptauv compare` directory).\n",
         "## Where each predefined-time claim stops holding\n",
         "| controller | observer | bound [s] | noise: first level not within bound | rate: "
         "highest rate [Hz] not within bound | current 0.3 m/s |",
         "|---|---|---|---|---|---|"]
    for (ctrl, obs), g in rows.groupby(["controller", "observer"], sort=False):
        if g["bound_s"].isna().all():
            continue

        cur = g[g["axis"] == "current"]
        cur_txt = ("holds" if len(cur) and bool(cur["within_bound"].iloc[0]) else
                   "fails" if len(cur) else "—")
        L.append(f"| {ctrl} | {obs} | {g['bound_s'].iloc[0]:g} | {_first(g, 'noise', False)} | "
                 f"{_first(g, 'rate', True)} | {cur_txt} |")
    L.append("\n## Every run\n")
    L.append("| observer | condition | controller | settling [s] | within bound | RMS true "
             "position error after settling [m] | chattering | saturated |")
    L.append("|---|---|---|---|---|---|---|---|")
    for _, r in rows.iterrows():
        st = r["settling_overall_s"]
        wb = r["within_bound"]
        rms = "—" if not np.isfinite(r["rms_true"]) else f"{r['rms_true']:.3g}"
        L.append(f"| {r['observer']} | {r['condition']} | {r['controller']} | "
                 f"{'never' if not np.isfinite(st) else f'{st:.3g}'} | "
                 f"{'no bound' if pd.isna(wb) else ('yes' if wb else 'no')} | "
                 f"{rms} | {r['total_variation_normalised']:.3g} | "
                 f"{r['saturation_fraction_any']:.3g} |")
    L.append("\n## Figures\n")
    for p in figs:
        L.append(f"![{p.stem}]({p.relative_to(out).as_posix()})\n")
    ownership.pending(out / "robustness.md").write_text("\n".join(L) + "\n")
