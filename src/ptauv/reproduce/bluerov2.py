"""``ptauv reproduce bluerov2``: do the paper's predefined-time claims hold on a real vehicle?
(issue 22; docs/bluerov2.md).

The BlueROV2 Heavy preset (``bluerov2_heavy``: the 6-DOF rigid body of von Benzon et al. 2022
with its eight T200 thrusters at 16 V, the spiral at 0.2 m/s, the paper's initial errors plus
10° of roll) with

- controllers: the PT sliding mode (T_c = 15 s, the preset's) and the PT backstepping (practical
  bound √2·T_c1 = 15 s), and the five baselines bandwidth-matched on this vehicle's healthy run
  (the ``bluerov2_heavy_{pd,pid,bl_smc,nftsmc,stsmc}`` presets, docs/compare.md's procedure);
- observers: the PT sliding-mode observer (``ptsmo``, the preset's L_o above one stuck
  thruster's sup|f_l|) everywhere, and the Levant observer on the conditions without a
  thruster fault;
- conditions: (a) healthy; (b) each single thruster failure from 5 s, dead (no thrust), stuck
  at full forward and stuck at full reverse thrust, with a fault-blind allocator; (c) the
  default sensor set; (d) 50 Hz control with a one-sample delay; (e) the controller's and
  observer's model 20 % off (added mass, damping and z_B all +20 %, or all −20 %); (f) two of
  the stuck thrusters of (b) again with fault-aware allocation 0.5 s after the onset.

It runs as one comparison (``ptauv.compare``; table only, no trajectories) and writes
``report.md`` (the table and, per controller, where the predefined-time guarantee holds and
where it stops, with the measured reason) and ``bluerov2.csv``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .. import ownership

PRESET = "bluerov2_heavy"
BASELINES = ("pd", "pid", "bl_smc", "nftsmc", "stsmc")
CONTROLLERS: dict[str, Any] = {
    "pt_smc": PRESET,
    "pt_backstepping": {"kind": "backstepping", "T_c1": 15.0 / math.sqrt(2.0), "aux": "paper"},
    **{k: f"{PRESET}_{k}" for k in BASELINES},
}
OBSERVERS = {"ptsmo": None, "levant": {"kind": "levant", "L": 2000.0}}
"""``None``: the preset's observer."""
FAULT_ONSET = 5.0
THRUSTERS = 8
F_MAX, F_MIN = 51.44, -39.91  # the layout's T200 limits at 16 V [N]
AWARE = ((0, "stuck_rev"), (5, "stuck_rev"))
"""The faults (thruster index, mode) also run with fault-aware allocation: a horizontal and a
vertical thruster stuck at full reverse, both lost by every controller with the fault-blind
allocator."""
DETECTION_DELAY = 0.5
"""Onset to the fault-aware allocator knowing the fault [s]."""


def _thruster_fault(j: int, mode: str) -> dict[str, Any]:
    z = [0.0] * THRUSTERS
    one = [1.0 if i == j else 0.0 for i in range(THRUSTERS)]
    onset = [FAULT_ONSET] * THRUSTERS
    fault: dict[str, Any] = {"onset": onset}
    if mode == "dead":
        fault["loss"] = one
    else:
        fault["stuck"] = one
        fault["stuck_value"] = [(F_MAX if mode == "stuck_fwd" else F_MIN) if i == j else 0.0
                                for i in range(THRUSTERS)]
    fault.setdefault("loss", z)
    return {"thrusters": {"layout": PRESET, "fault": fault}}


def conditions(quick: bool = False) -> list[tuple[str, str, dict[str, Any]]]:
    """(label, group, scenario tables) of every condition (``quick``: healthy and one stuck
    thruster only, the test's)."""
    pct = lambda v: {"added_mass": [v] * 6, "linear_damping": [v] * 6,  # noqa: E731
                     "quadratic_damping": [v] * 6, "z_B": v}
    out: list[tuple[str, str, dict[str, Any]]] = [("healthy", "a", {})]
    for j in range(THRUSTERS):
        for mode in ("dead", "stuck_fwd", "stuck_rev"):
            out.append((f"T{j + 1}_{mode}", "b", _thruster_fault(j, mode)))
    if quick:
        return out[:1] + [c for c in out if c[0] == "T1_stuck_fwd"]
    out += [("sensors", "c", {"sensors": {}}),
            ("rate50_delay", "d", {"simulation": {"control_period": 0.02,
                                                  "control_delay": True}}),
            ("model_plus20", "e", {"controller_model": pct(20.0)}),
            ("model_minus20", "e", {"controller_model": pct(-20.0)})]
    for j, mode in AWARE:  # (f): the same faults, allocated knowing them after a delay
        tables = _thruster_fault(j, mode)
        tables["thrusters"].update(fault_aware=True, detection_delay=DETECTION_DELAY)
        out.append((f"T{j + 1}_{mode}_aware", "f", tables))
    return out


def compare_spec(t_final: float = 30.0, quick: bool = False,
                 controllers: tuple[str, ...] | None = None,
                 observers: tuple[str, ...] | None = None,
                 log_interval: float = 0.01) -> dict[str, Any]:
    """The comparison (a compare-file mapping) the study runs."""
    scenarios: dict[str, Any] = {}
    for o_label, o_table in OBSERVERS.items():
        if observers is not None and o_label not in observers:
            continue
        for label, group, tables in conditions(quick):
            if o_label != "ptsmo" and group in ("b", "f"):
                continue  # thruster faults: the observer whose L_o covers them
            entry: dict[str, Any] = {"base": PRESET, **tables}
            if o_table is not None:
                entry["observer"] = dict(o_table)
            scenarios[f"{o_label}-{label}"] = entry
    ctrl = {k: ({"from": v} if isinstance(v, str) else dict(v)) for k, v in CONTROLLERS.items()
            if controllers is None or k in controllers}
    return {"name": "bluerov2", "seed": 22, "chunk_size": 1, "t_final": t_final,
            "log_interval": log_interval, "trajectories": False,
            "description": "the paper's controllers and five baselines on the BlueROV2 Heavy "
                           "with its thrusters: faults, sensors, sampling, model error",
            "controllers": ctrl, "scenarios": scenarios}


TC_SCAN = (30.0, 15.0, 10.0, 6.0, 3.0, 1.5)
"""The predefined times T_c = T_s + T_f [s] tried on the healthy vehicle (T_s:T_f = 2:1, the
preset's ratio)."""


def tc_scan(t_final: float = 30.0, tcs: tuple[float, ...] = TC_SCAN) -> pd.DataFrame:
    """Which T_c the PT sliding mode achieves on the healthy BlueROV2 with its thrusters: one
    batch, one run per T_c (settling time, within the bound, box saturation, peak thrust)."""
    import dataclasses

    from ..scenario import load_scenario
    from ..sim.results import run_metrics, simulate_batch

    spec = load_scenario(PRESET)
    cfg = dataclasses.replace(spec.config, t_final=t_final)
    scn = spec.scenario
    scns = [dataclasses.replace(scn, controller=dataclasses.replace(
        scn.controller, T_s=2.0 * tc / 3.0, T_f=tc / 3.0)) for tc in tcs]
    ds = simulate_batch(scns, cfg, names=[f"tc{tc:g}" for tc in tcs])
    rows = []
    for i, (tc, s) in enumerate(zip(tcs, scns)):
        one = ds.isel(run=i)
        m = run_metrics(one, s.controller.bound(), np.asarray(s.actuator.tau_max),
                        spec.metrics.tol, s.observer.error_window_start())
        rows.append({"T_c": tc, "status": int(one["status"]),
                     "settling_s": m["settling_time_overall_s"],
                     "within": m["settled_within_bound"],
                     "box_saturation": m["saturation_fraction_any"],
                     "peak_thrust_N": m["peak_thrust_max"],
                     "allocation_short": m["allocation_short_fraction"]})
    return pd.DataFrame(rows)


def run_bluerov2(out: Path, t_final: float | None = None, progress: bool = True,
                 log: Callable[[str], None] = print, workers: int | None = None,
                 quick: bool = False) -> pd.DataFrame:
    """Run the study into ``out`` (DIR/compare/ holds the comparison); returns its table.
    ``quick``: two controllers, the ptsmo observer, two conditions (the test)."""
    from ..compare import compare_from_dict, run_compare

    kw: dict[str, Any] = {}
    if quick:
        kw = {"quick": True, "controllers": ("pt_smc", "pd"), "observers": ("ptsmo",)}
    horizon = t_final or 30.0
    spec = compare_spec(horizon, **kw)
    cmp = compare_from_dict(spec, "bluerov2 study")
    table = run_compare(cmp, out / "compare", workers=workers, progress=progress, log=log,
                        figures=False, overwrite=True)
    rows = summarise(table, conditions(quick))
    log("the predefined times the PT sliding mode achieves (healthy vehicle)")
    scan = tc_scan(horizon, TC_SCAN[1:3] if quick else TC_SCAN)
    write_report(rows, out, horizon, scan)
    return rows


def summarise(table: pd.DataFrame, conds: list[tuple[str, str, Any]]) -> pd.DataFrame:
    """One row per controller × observer × condition."""
    group = {label: g for label, g, _ in conds}
    rows = []
    for _, r in table.iterrows():
        obs, cond = r["scenario"].split("-", 1)
        rows.append({"observer": obs, "condition": cond, "group": group[cond],
                     "controller": r["controller_label"], "status": int(r["status"]),
                     "fail_quantity": r.get("fail_quantity", ""),
                     "bound_s": r["bound_s"], "settling_overall_s": r["settling_overall_s"],
                     "within_bound": r["within_bound"], "settled": bool(r["settled"]),
                     "peak_thrust_N": r["peak_thrust_max"],
                     "box_saturation": r["saturation_fraction_any"],
                     "allocation_short": r["allocation_short_fraction"],
                     "chattering": r["total_variation_normalised"],
                     "final_pos_err_m": float(np.sqrt(sum(r[f"final_err_{d}"] ** 2
                                                          for d in ("x", "y", "z"))))})
    return pd.DataFrame(rows)


def _outcome(r: pd.Series) -> str:
    if r["status"] != 0:
        return "stopped"
    if not r["settled"]:
        return "never"
    if pd.isna(r["within_bound"]):
        return "settled (no bound)"
    return "within T_c" if bool(r["within_bound"]) else "late"


def _why(r: pd.Series) -> str:
    """The measured reason a bounded run is not within its bound."""
    if r["status"] != 0:
        return f"the run stopped ({r['fail_quantity']})"
    parts = []
    if not r["settled"]:
        parts.append(f"never settles (final position error {r['final_pos_err_m']:.3g} m)")
    else:
        parts.append(f"settles at {r['settling_overall_s']:.3g} s > {r['bound_s']:g} s")
    if np.isfinite(r["allocation_short"]) and r["allocation_short"] > 0.01:
        parts.append(f"the thrusters fall short of the commanded box force "
                     f"{100 * r['allocation_short']:.0f} % of the time")
    if r["box_saturation"] > 0.01:
        parts.append(f"the command saturates the box {100 * r['box_saturation']:.0f} % of the "
                     "time")
    return "; ".join(parts)


def write_report(rows: pd.DataFrame, out: Path, t_final: float,
                 scan: pd.DataFrame | None = None) -> None:
    """report.md and bluerov2.csv (``scan``: :func:`tc_scan`'s table)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = rows.assign(outcome=[_outcome(r) for _, r in rows.iterrows()])
    rows.to_csv(ownership.pending(out / "bluerov2.csv"), index=False)
    L = ["# The paper's predefined-time claims on the BlueROV2 Heavy\n",
         f"Preset `{PRESET}` (docs/bluerov2.md): 6-DOF rigid body of von Benzon et al. (2022), "
         "eight T200 thrusters at 16 V (allocation on the 6×8 matrix, fault-blind except in "
         f"the `_aware` conditions: fault-aware {DETECTION_DELAY:g} s after the onset), spiral of "
         f"radius 2 m at 0.2 m/s, initial errors 0.5 m / 10° / 20°, {t_final:g} s, "
         "tolerance 1 cm / 0.005 rad (max with 3σ under sensor noise). Thruster faults from "
         f"{FAULT_ONSET:g} s: dead, stuck at +{F_MAX} N or {F_MIN} N. Outcome: *within T_c* — "
         "settled within the controller's predefined bound; *late* — settled after it; "
         "*never* — not settled at the horizon; *stopped* — non-finite or past the pitch "
         "limit. Runs: `compare/` (a `ptauv compare` directory).\n"]
    L.append("## Where the predefined-time guarantee holds\n")
    for (ctrl, obs), g in rows.groupby(["controller", "observer"], sort=False):
        if g["bound_s"].isna().all():
            continue
        ok = g[g["outcome"] == "within T_c"]
        bad = g[g["outcome"] != "within T_c"]
        head = (f"- **{ctrl}** with `{obs}` (bound {g['bound_s'].iloc[0]:g} s): within the "
                f"bound in {len(ok)} of {len(g)} conditions")
        if bad.empty:
            L.append(head + ".")
            continue
        L.append(head + "; not in:")
        for _, r in bad.iterrows():
            L.append(f"  - `{r['condition']}`: {_why(r)}")
    if scan is not None:
        L.append("\n## Which T_c the PT sliding mode achieves (healthy, T_s:T_f = 2:1)\n")
        L.append("| T_c [s] | settling [s] | within T_c | box saturated | allocation short | "
                 "peak thrust [N] |\n|---|---|---|---|---|---|")
        for _, r in scan.iterrows():
            st = r["settling_s"]
            st_txt = "never" if st is None or not np.isfinite(st) else f"{st:.3g}"
            within = "stopped" if r["status"] else ("yes" if r["within"] else "no")
            L.append(f"| {r['T_c']:g} | {st_txt} | {within} | {r['box_saturation']:.3f} | "
                     f"{r['allocation_short']:.3f} | {r['peak_thrust_N']:.1f} |")
    L.append("\n## Every run\n")
    L.append("| observer | condition | controller | outcome | settling [s] | peak thrust [N] | "
             "box saturated | allocation short | chattering Σ TV(τ_c)/τ_max |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for _, r in rows.iterrows():
        st = r["settling_overall_s"]
        L.append(f"| {r['observer']} | {r['condition']} | {r['controller']} | {r['outcome']} | "
                 f"{'—' if not np.isfinite(st) else f'{st:.3g}'} | "
                 f"{r['peak_thrust_N']:.1f} | {r['box_saturation']:.3f} | "
                 f"{r['allocation_short']:.3f} | {r['chattering']:.3g} |")
    ownership.pending(out / "report.md").write_text("\n".join(L) + "\n")
