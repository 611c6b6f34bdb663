"""``ptauv falsify``: gradient ascent and CMA-ES against a predefined-time claim, compared with a
Monte Carlo sweep of the same cost; the worst case as a runnable scenario, figures, a report
and the search history (``docs/falsify.md``)."""

from __future__ import annotations

import dataclasses
import json
import math
import resource
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import ownership
from ..outputs import md_table
from .search import CMAES, Problem, objective
from .spec import Falsification


def _rows(phase: str, it: int, P: np.ndarray, exact: np.ndarray, smooth: np.ndarray | None,
          cost: float, prob: Problem) -> list[dict[str, Any]]:
    X = prob.physical(P)
    out = []
    for m in range(P.shape[0]):
        row = {"phase": phase, "iteration": it, "member": m, "cost": cost,
               "objective": float(exact[m]),
               "smoothed": float(smooth[m]) if smooth is not None else math.nan}
        row.update({d.name: float(X[m, j]) for j, d in enumerate(prob.dims)})
        out.append(row)
    return out


def _best(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    return max(rows, key=lambda r: r["objective"]) if rows else None


def search(fz: Falsification, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the search and the Monte Carlo baseline; returns the history rows, the best point of
    each and the measured costs (see :func:`run_falsify` for the files)."""
    import optax

    spec = fz.spec
    prob = Problem(fz)
    S, B, d = spec.batch, spec.budget, len(prob.dims)
    t_start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    timing: dict[str, float] = {}

    # forward cost: the first call compiles; a second call, not counted, measures it
    P0 = np.random.default_rng([spec.seed, 3]).uniform(size=(S, d))
    t0 = time.perf_counter()
    prob.forward(P0)
    timing["compile_forward_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    prob.forward(P0)
    t_fwd = time.perf_counter() - t0
    timing["forward_batch_s"] = t_fwd

    # 1. gradient ascent (projected Adam in the unit box) from S random starts
    cost = 0.0
    grad_budget = spec.gradient.share * B
    grad_rows: list[dict[str, Any]] = []
    ratio = math.nan
    if grad_budget > 0 and prob.smooth_mask.any():
        P = np.random.default_rng([spec.seed, 1]).uniform(size=(S, d))
        opt = optax.adam(spec.gradient.learning_rate)
        state = opt.init(P)
        it = 0
        t_grad: list[float] = []
        n_iter = 2  # revised once the gradient's cost is measured
        while it < n_iter:
            t0 = time.perf_counter()
            smooth, exact, g = prob.gradient(P)
            dt = time.perf_counter() - t0
            if it == 0:
                timing["compile_gradient_s"] = dt
            else:
                t_grad.append(dt)
                measured = float(np.median(t_grad)) / t_fwd
                ratio = measured if spec.gradient.cost == "measured" else float(
                    spec.gradient.cost)
                n_iter = max(2, int(grad_budget // (S * ratio)))
                timing["gradient_cost_measured"] = measured
            grad_rows += _rows("gradient", it, P, exact, smooth, math.nan, prob)
            updates, state = opt.update(-g, state, P)
            P = np.clip(np.asarray(optax.apply_updates(P, updates)), 0.0, 1.0)
            it += 1
        timing["gradient_batch_s"] = float(np.median(t_grad))
        for r in grad_rows:  # every iteration costs S·ratio simulations
            r["cost"] = (r["iteration"] + 1) * S * ratio
        cost = it * S * ratio
        rows += grad_rows
        log(f"gradient: {it} iterations × {S} starts (one gradient = {ratio:.2f} simulations), "
            f"best ρ = {_best(grad_rows)['objective']:.4g}")

    # 2. CMA-ES from the best point so far (all coordinates, onsets included)
    gens = int(max(0.0, B - cost) // S)
    cma_rows: list[dict[str, Any]] = []
    if gens > 0:
        best = _best(grad_rows)
        x0 = (np.array([(best[dm.name] - dm.low) / (dm.high - dm.low) for dm in prob.dims])
              if best is not None else np.full(d, 0.5))
        es = CMAES(x0, spec.cmaes.sigma, S, np.random.default_rng([spec.seed, 2]))
        for gen in range(gens):
            X = es.ask()
            exact, smooth = prob.forward(X)
            cost += S
            cma_rows += _rows("cmaes", gen, X, exact, smooth, cost, prob)
            es.tell(X, np.where(np.isfinite(exact), exact, 1e6))
        rows += cma_rows
        log(f"CMA-ES: {gens} generations × {S}, best ρ = {_best(cma_rows)['objective']:.4g}")
    search_cost = cost
    t_search = time.perf_counter() - t_start

    # 3. Monte Carlo with the same cost (uniform in the ranges)
    n_mc = max(1, math.ceil(search_cost / S))
    rng = np.random.default_rng([spec.seed, 0])
    mc_rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for b in range(n_mc):
        P = rng.uniform(size=(S, d))
        exact, smooth = prob.forward(P)
        mc_rows += _rows("monte_carlo", b, P, exact, smooth, (b + 1) * S, prob)
    t_mc = time.perf_counter() - t0
    rows += mc_rows
    log(f"Monte Carlo: {n_mc * S} runs, worst ρ = {_best(mc_rows)['objective']:.4g}")
    timing.update(search_wall_s=t_search, monte_carlo_wall_s=t_mc,
                  simulations_per_s=S / t_fwd,
                  gradients_per_s=(S / timing["gradient_batch_s"]
                                   if "gradient_batch_s" in timing else math.nan),
                  peak_memory_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
    search_rows = grad_rows + cma_rows
    return {"rows": rows, "problem": prob, "search_best": _best(search_rows),
            "mc_best": _best(mc_rows), "search_cost": search_cost, "mc_runs": n_mc * S,
            "gradient_cost_ratio": ratio, "timing": timing,
            "gradient_iterations": len({r["iteration"] for r in grad_rows}),
            "cmaes_generations": gens}


def rescore(fz: Falsification, ds: Any) -> float:
    """The exact objective of a saved run (its Dataset), scored as the search scores it."""
    prob_tol = np.asarray(fz.base.metrics.tol)
    from ..sim.metrics import effective_tol

    tol = effective_tol(fz.base.scenario, prob_tol)
    times = ds.time.values
    scored = times >= fz.window_start - 1e-9
    exact, _ = objective(fz.spec.objective.kind, ds.eta_e.values, ds.tau_c.values, scored, tol,
                         np.asarray(fz.base.scenario.actuator.tau_max),
                         fz.spec.objective.temperature)
    return float(exact)


def run_falsify(fz: Falsification, out: Path, *, overwrite: bool = False,
                figures: bool = True, log: Callable[[str], None] = print) -> dict[str, Any]:
    """``ptauv falsify``: search, write ``worst.toml`` (the worst case, runnable with
    ``ptauv run``), ``worst/`` (its run: results, metrics, figures), ``history.csv``,
    ``figures/history.png``, ``report.md``, ``falsify.json`` and ``provenance.json``."""
    import pandas as pd

    from ..outputs import now, open_dir, write_provenance
    from ..plots.studies import falsify_history
    from ..runner import run_and_write
    from ..scenario import load_scenario

    start = now()
    out = open_dir(out, "falsify", overwrite=overwrite)
    res = search(fz, log)
    prob: Problem = res["problem"]
    pd.DataFrame(res["rows"]).to_csv(ownership.pending(out / "history.csv"), index=False)
    best = res["search_best"]
    mc = res["mc_best"]
    worst_from = "search"
    if best is None or mc["objective"] > best["objective"]:
        worst_from = "monte_carlo"  # honest: the worst point found, whoever found it
    w = mc if worst_from == "monte_carlo" else best
    p = np.array([(w[dm.name] - dm.low) / (dm.high - dm.low) for dm in prob.dims])
    scn = prob.scenario_at(p)
    spec = dataclasses.replace(
        fz.base, name=f"{fz.spec.name}_worst", scenario=scn,
        description=f"worst case found by ptauv falsify {fz.spec.name} ({worst_from}): "
        f"{fz.spec.objective.kind} = {w['objective']:.6g}")
    ownership.pending(out / "worst.toml").write_text(spec.to_toml())
    rerun = run_and_write(load_scenario(out / "worst.toml"),
                          open_dir(out / "worst", "run", lock=False),
                          figures=("png",) if figures else ())
    rho_rerun = rescore(fz, rerun.ds)
    if figures:
        falsify_history(res["rows"], fz.spec.objective.kind, out / "figures" / "history")
    summary = {
        "name": fz.spec.name, "base": fz.spec.base, "objective": fz.spec.objective.kind,
        "window_start_s": fz.window_start, "budget": fz.spec.budget, "batch": fz.spec.batch,
        "searched": [d._asdict() for d in prob.dims],
        "search_cost_simulations": res["search_cost"], "monte_carlo_runs": res["mc_runs"],
        "gradient_cost_ratio": res["gradient_cost_ratio"],
        "gradient_iterations": res["gradient_iterations"],
        "cmaes_generations": res["cmaes_generations"],
        "search_best": best, "monte_carlo_best": mc, "worst_from": worst_from,
        "worst_objective_rerun": rho_rerun,
        "falsified": bool(fz.spec.objective.kind == "robustness" and w["objective"] > 0),
        "timing": res["timing"],
    }
    ownership.pending(out / "falsify.json").write_text(json.dumps(summary, indent=2, default=float))
    methods, coordinates = method_rows(summary), coordinate_rows(summary)  # .md and .html
    report = _report(fz, summary, methods, coordinates)
    ownership.pending(out / "report.md").write_text(report)
    from ..html_report import INSTALL_HINT, available

    if available():
        from .report_html import write_html

        write_html(summary, res["rows"], report, methods, coordinates, out)
    else:
        log(INSTALL_HINT)
    write_provenance(out, start=start, inputs=[fz.source, *fz.base.inputs],
                     seeds={"seed": fz.spec.seed})
    return summary


Table = tuple[list[str], list[list[str]]]
"""A report table: its header and rows of cells."""


def method_rows(s: dict[str, Any]) -> Table:
    """The search-against-Monte-Carlo table of report.md and report.html."""
    b, m, kind = s["search_best"], s["monte_carlo_best"], s["objective"]
    head = ["method", "cost [simulations]", f"best {kind}" + (" ρ" if kind == "robustness"
                                                              else "")]
    if kind == "robustness":
        head.append("max \\|e_i\\|/tol_i after the bound (ρ + 1)")

    def cells(r: dict[str, Any]) -> list[str]:
        v = r["objective"]
        return [f"{v:.6g}"] + ([f"{v + 1:.3e}"] if kind == "robustness" else [])

    rows = []
    if b is not None:
        phases = " + ".join(p for p, key in (("gradient", "gradient_iterations"),
                                             ("CMA-ES", "cmaes_generations")) if s.get(key))
        rows.append([f"search ({phases or 'nothing ran'})",
                     f"{s['search_cost_simulations']:.0f} of {s['budget']}"] + cells(b))
    rows.append(["Monte Carlo (uniform)", f"{s['monte_carlo_runs']}"] + cells(m))
    return head, rows


def coordinate_rows(s: dict[str, Any]) -> Table:
    """The searched coordinates with their range and the worst case's value."""
    w = s["monte_carlo_best"] if s["worst_from"] == "monte_carlo" else s["search_best"]
    return (["coordinate", "low", "high", "worst"],
            [[d["name"], f"{d['low']:g}", f"{d['high']:g}", f"{w[d['name']]:.6g}"]
             for d in s["searched"]])


def _report(fz: Falsification, s: dict[str, Any], methods: Table, coordinates: Table) -> str:
    """report.md from the summary and its two tables (:func:`method_rows`,
    :func:`coordinate_rows`)."""
    b, m = s["search_best"], s["monte_carlo_best"]
    kind = s["objective"]
    lines = [f"# Falsification `{s['name']}`", "",
             f"Base `{s['base']}`; objective **{kind}**"
             + (f", scored for t ≥ {s['window_start_s']:g} s" if kind != "peak_input" else "")
             + f"; budget {s['budget']} simulations, batch {s['batch']}.", ""]
    lines += md_table(*methods)
    lines.append("")
    if b is not None:
        diff = b["objective"] - m["objective"]
        verdict = ("at least as bad as" if diff >= 0 else "**less bad than**")
        lines.append(f"The search's worst case is {verdict} the Monte Carlo worst "
                     f"(difference {diff:+.4g}).")
    if kind == "robustness":
        lines.append("**The predefined-time claim is falsified** (ρ > 0: an error outside its "
                     "tolerance after the bound)." if s["falsified"] else
                     "The claim was **not** falsified within this budget (ρ ≤ 0 everywhere "
                     "searched); that is evidence, not proof.")
    lines += ["", f"Worst case ({s['worst_from']}): `worst.toml` (run it with `ptauv run`); "
              f"re-run objective {s['worst_objective_rerun']:.6g}.", ""]
    lines += md_table(*coordinates)
    t = s["timing"]
    how = ("measured" if fz.spec.gradient.cost == "measured" else
           f"as set in the file; measured here: {t.get('gradient_cost_measured', math.nan):.3g}")
    lines += ["", f"Gradient cost: {s['gradient_cost_ratio']:.3g} simulations per gradient "
              f"({how}). "
              f"Throughput: {t['simulations_per_s']:.3g} simulations/s, "
              f"{t.get('gradients_per_s', math.nan):.3g} gradients/s (batch {s['batch']}); "
              f"compile {t['compile_forward_s']:.1f} s forward, "
              f"{t.get('compile_gradient_s', math.nan):.1f} s gradient; search "
              f"{t['search_wall_s']:.1f} s, Monte Carlo {t['monte_carlo_wall_s']:.1f} s; peak "
              f"memory {t['peak_memory_mib']:.0f} MiB.", "",
              "![history](figures/history.png)", ""]
    return "\n".join(lines)
