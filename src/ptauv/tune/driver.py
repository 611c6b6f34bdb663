"""``ptauv tune``: gradient-based tuning of a controller's gains through the differentiable
simulator, over a training set of scenarios, validated on a held-out set (``docs/tune.md``).

The user's predefined bound stays fixed (for the sliding-mode controller T_c = T_s + T_f is kept
and the split T_s/T_c tuned, with C1, p1, p2 and k_χ; for backstepping c1, c2, T1 and p1 with
T_c1 fixed); with an implementable observer also its gains. Constraints hold by construction:
each gain is kept inside its declared range (:meth:`ptauv.blocks.Param.tuning_map`).
Backstepping's c2 is only kept positive: its proof asks c2 > 1, but the paper's own Case 2 uses
c2 = 1 (on that boundary), so c2 > 1 would exclude the paper's gains.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np

from .. import ownership
from .cost import COST_TERMS, Objective
from .spec import Tuning, gains_of, split_fields, theta0


def run_tune(tn: Tuning, out: Path, *, overwrite: bool = False, figures: bool = True,
             log: Callable[[str], None] = print) -> dict[str, Any]:
    """Tune, validate, write ``preset.toml`` (the base with the tuned gains), ``table.md`` /
    ``table.csv`` (before / after on both sets), ``history.csv``, ``report.md``,
    ``tune.json``, ``figures/cost.png``, ``provenance.json``."""
    import optax
    import pandas as pd

    from ..outputs import now, open_dir, write_provenance
    from ..plots.studies import tune_history

    start = now()
    out = open_dir(out, "tune", overwrite=overwrite)
    sp = tn.spec
    train = Objective(tn, tn.sweep.batch(0, range(sp.train)))
    held = Objective(tn, tn.sweep.batch(0, range(sp.train, sp.train + sp.held_out)), train)
    th = theta0(tn.sweep.base.scenario.controller, tn.names, tn.sweep.base.scenario.observer)
    opt = optax.adam(sp.learning_rate)
    state = opt.init(th)
    hist: list[dict[str, Any]] = []
    best_th, best_j = th.copy(), math.inf
    t0 = time.perf_counter()
    t_iter: list[float] = []
    for it in range(sp.steps + 1):
        ti = time.perf_counter()
        (j, (terms, failed)), g = train.value_and_grad(jnp.asarray(th))
        j = float(j)
        t_iter.append(time.perf_counter() - ti)
        row = {"iteration": it, "cost_smooth": j, "failures": int(np.sum(np.asarray(failed)))}
        row.update({k: float(np.mean(np.asarray(v))) for k, v in terms.items()})
        row.update(gains_of(train.ctrl0, tn.names, jnp.asarray(th), train.obs0))
        hist.append({k: float(v) if not isinstance(v, int) else v for k, v in row.items()})
        if np.isfinite(j) and j < best_j and not np.any(np.asarray(failed)):
            best_j, best_th = j, th.copy()
        if it == sp.steps:
            break
        g = np.nan_to_num(np.asarray(g))
        updates, state = opt.update(g, state, th)
        th = np.asarray(optax.apply_updates(th, updates))
    wall = time.perf_counter() - t0
    log(f"tuned {len(tn.names)} gains in {sp.steps} steps ({wall:.0f} s); training cost "
        f"{hist[0]['cost_smooth']:.4g} → {best_j:.4g} (smooth)")
    th0 = theta0(tn.sweep.base.scenario.controller, tn.names, tn.sweep.base.scenario.observer)
    rows = []
    for set_name, obj in (("train", train), ("held_out", held)):
        for which, theta in (("paper", th0), ("tuned", best_th)):
            rows.append({"set": set_name, "gains": which, **obj.report(theta)})
    table = pd.DataFrame(rows)
    table.to_csv(ownership.pending(out / "table.csv"), index=False)
    pd.DataFrame(hist).to_csv(ownership.pending(out / "history.csv"), index=False)
    tuned = {k: float(v) for k, v in gains_of(train.ctrl0, tn.names, jnp.asarray(best_th),
                                               train.obs0).items()}
    base = tn.sweep.base
    gc, go = split_fields(tuned)
    ctrl = dataclasses.replace(base.scenario.controller, **gc)
    obs = dataclasses.replace(base.scenario.observer, **go)
    preset = dataclasses.replace(
        base, name=f"{sp.name}_tuned", scenario=dataclasses.replace(
            base.scenario, controller=ctrl, observer=obs),
        description=f"{base.name} with gains tuned by ptauv tune {sp.name}")

    def paper_value(k: str) -> float:
        owner = base.scenario.observer if k.startswith("observer.") else base.scenario.controller
        return float(np.asarray(getattr(owner, k.split(".", 1)[-1])))

    ownership.pending(out / "preset.toml").write_text(preset.to_toml())
    summary = {"name": sp.name, "base": sp.base, "controller": ctrl.kind,
               "tuned": list(tn.names), "gains_paper": {k: paper_value(k) for k in tuned},
               "gains_tuned": tuned, "bound_s": {"paper": base.scenario.controller.bound(),
                                                 "tuned": ctrl.bound()},
               "table": rows, "wall_s": wall,
               "seconds_per_gradient": float(np.median(t_iter[1:])) if len(t_iter) > 1
               else math.nan, "compile_s": t_iter[0]}
    ownership.pending(out / "tune.json").write_text(json.dumps(summary, indent=2, default=float))
    ownership.pending(out / "table.md").write_text(_table_md(table))
    ownership.pending(out / "report.md").write_text(_report(summary, table))
    if figures:
        tune_history(pd.DataFrame(hist), out / "figures" / "cost")
    write_provenance(out, start=start, inputs=[tn.source, *base.inputs],
                     seeds={"seed": sp.seed})
    return summary


def _table_md(table: Any) -> str:
    cols = ["set", "gains", "cost", *COST_TERMS, "failures"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in table.iterrows():
        lines.append("| " + " | ".join(str(r[c]) if c in ("set", "gains", "failures")
                                        else f"{r[c]:.4g}" for c in cols) + " |")
    return "\n".join(lines) + "\n"


def _report(s: dict[str, Any], table: Any) -> str:
    held = table[table.set == "held_out"].set_index("gains")
    better = held.loc["tuned", "cost"] < held.loc["paper", "cost"]
    b0, b1 = s["bound_s"]["paper"], s["bound_s"]["tuned"]
    bound = ("no predefined bound" if b0 is None else
             f"predefined bound kept: {b0:g} s → {b1:g} s")
    lines = [f"# Tuning `{s['name']}`", "",
             f"Controller `{s['controller']}` from `{s['base']}`; tuned: {', '.join(s['tuned'])}; "
             f"{bound}.", "", "| gain | base | tuned |", "|---|---|---|"]
    for k, v in s["gains_tuned"].items():
        lines.append(f"| {k} | {s['gains_paper'][k]:.6g} | {v:.6g} |")
    lines += ["", _table_md(table),
              ("The tuned gains **lower the held-out cost**" if better else
               "The tuned gains do **not** lower the held-out cost")
              + f" ({held.loc['paper', 'cost']:.4g} → {held.loc['tuned', 'cost']:.4g}).", "",
              f"Wall {s['wall_s']:.0f} s; {s['seconds_per_gradient']:.2f} s per gradient of the "
              f"training set (compile {s['compile_s']:.0f} s).", "",
              "![cost](figures/cost.png)", ""]
    return "\n".join(lines)
