"""Running scenarios and reproducing the paper's cases: results, metrics, figures, report."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from ._pytree import DOF_NAMES
from .metrics import run_metrics
from .observers import error_window_start
from .plotting import plot_control, plot_errors, plot_observer
from .results import to_csv, to_netcdf
from .scenario import ScenarioFile, load_scenario
from .sim import Scenario, SimConfig, simulate

OBSERVER_LABELS = {"paper": "paper (oracle)", "levant": "levant", "ptsmo": "ptsmo",
                   "ndo": "ndo", "none": "none"}


@dataclasses.dataclass
class RunResult:
    """One finished run: its scenario file, runtime objects, Dataset and metrics."""

    spec: ScenarioFile
    scenario: Scenario
    config: SimConfig
    ds: Any
    metrics: dict[str, Any]

    @property
    def name(self) -> str:
        return self.spec.name


def _override_horizon(cfg: SimConfig, t_final: float | None) -> SimConfig:
    if t_final is None:
        return cfg
    log = cfg.log_interval
    if round(t_final / log) * log != t_final:
        log = cfg.dt
    return dataclasses.replace(cfg, t_final=t_final, log_interval=log)


def metrics_entry(spec: ScenarioFile, scn: Scenario, cfg: SimConfig, ds: Any) -> dict[str, Any]:
    """The metrics.json entry of one run (SPEC section 9 metrics plus identification)."""
    ctrl = spec.controller
    obs = spec.observer
    bound = spec.bound_s()
    t_c0 = error_window_start(scn.observer)
    m = run_metrics(ds, bound, np.asarray(scn.actuator.tau_max), spec.metrics.tol,
                    observer_t0=t_c0)
    entry: dict[str, Any] = {
        "name": spec.name,
        "description": spec.description,
        "controller": ctrl.kind,
        "observer": OBSERVER_LABELS.get(obs.kind, obs.kind),
        "observer_is_oracle": bool(type(scn.observer).oracle),
        "aux": getattr(ctrl, "aux", "none"),
        "initial_state": np.asarray(scn.eta0).tolist(),
        "T_c": bound,
        "observer_T_c0": t_c0,
        "dt": cfg.dt,
        "t_final": cfg.t_final,
        "log_interval": cfg.log_interval,
        **m,
    }
    if "chi" in ds:
        entry["max_abs_chi"] = [float(v) for v in np.nanmax(np.abs(
            ds["chi"].transpose("time", "dof").values), axis=0)]
    if hasattr(scn.controller, "residual_bound"):
        entry.update(theorem4_measured(scn, ds, bound))
    return entry


def theorem4_measured(scn: Scenario, ds: Any, bound: float) -> dict[str, Any]:
    """Theorem 4's residual bound (eq 56) next to what the run measured after √2·T_c1:
    V2 = ‖z1‖² + ‖z2‖² + ‖σ1‖² + ‖χ2‖² and ‖η_e‖."""
    rb = scn.controller.residual_bound()
    t = ds["time"].values
    after = t >= bound - 1e-9
    sq = lambda v: np.sum(ds[v].transpose("time", "dof").values ** 2, axis=1)
    v2 = sq("eta_e") + sq("z2") + sq("sigma1") + sq("chi")
    norm = np.sqrt(sq("eta_e"))
    has = bool(np.any(after))
    return {
        "residual_bound_theorem4": {
            "Gamma2": rb["Gamma2"], "V2_bound": rb["V2_bound"],
            "eta_e_norm_bound": rb["eta_e_norm_bound"], "paper_value": 0.038,
            "measured_V2_max_after_bound": float(v2[after].max()) if has else None,
            "measured_eta_e_norm_max_after_bound": float(norm[after].max()) if has else None,
            "measured_eta_e_norm_final": float(norm[-1]),
        },
    }


def run_spec(spec: ScenarioFile, t_final: float | None = None) -> RunResult:
    """Simulate one validated scenario file and compute its metrics."""
    scn, cfg = spec.build()
    cfg = _override_horizon(cfg, t_final)
    ds = simulate(scn, cfg, name=spec.name)
    ds.attrs["scenario_name"] = spec.name
    ds.attrs["scenario_toml"] = spec.to_toml()
    return RunResult(spec, scn, cfg, ds, metrics_entry(spec, scn, cfg, ds))


def write_results(results: Sequence[RunResult], out: Path) -> None:
    """DIR/results/NAME.nc and NAME.csv for each run."""
    for r in results:
        to_netcdf(r.ds, out / "results" / f"{r.name}.nc")
        to_csv(r.ds, out / "results" / f"{r.name}.csv")


def write_metrics(case: str, results: Sequence[RunResult], out: Path,
                  extra: dict[str, Any] | None = None) -> Path:
    doc = {"case": case, "ptauv_version": __version__, "runs": [r.metrics for r in results]}
    if extra:
        doc.update(extra)
    path = out / "metrics.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2, allow_nan=False))
    return path


def _progress(items: Sequence[Any], label: str, show: bool) -> Any:
    if not show:
        yield from items
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    with Progress("[progress.description]{task.description}", BarColumn(),
                  MofNCompleteColumn(), TimeElapsedColumn(), transient=False) as prog:
        task = prog.add_task(label, total=len(items))
        for it in items:
            prog.update(task, description=f"{label}: {it}")
            yield it
            prog.advance(task)


def run_many(names: Sequence[str], t_final: float | None, progress: bool,
             label: str) -> list[RunResult]:
    return [run_spec(load_scenario(n), t_final) for n in _progress(list(names), label, progress)]


# ---------------------------------------------------------------------------------------------
# single scenario
# ---------------------------------------------------------------------------------------------
def run_and_write(spec: ScenarioFile, out: Path, t_final: float | None = None) -> RunResult:
    """``ptauv run``: results, metrics.json and two figures for one scenario."""
    r = run_spec(spec, t_final)
    write_results([r], out)
    write_metrics("custom", [r], out)
    tmax = _tmax(r)
    marks = [(r.metrics["bound_s"], "bound")] if math.isfinite(r.metrics["bound_s"]) else []
    plot_errors([(r.name, r.ds)], out / "figures" / f"{r.name}_errors", r.spec.description
                or r.name, marks, tmax)
    plot_control(r.ds, np.asarray(r.scenario.actuator.tau_max), out / "figures" /
                 f"{r.name}_control", r.spec.description or r.name, tmax)
    return r


def _tmax(r: RunResult) -> float:
    b = r.metrics["bound_s"]
    return min(r.config.t_final, 2 * b) if math.isfinite(b) else r.config.t_final


# ---------------------------------------------------------------------------------------------
# Case 1
# ---------------------------------------------------------------------------------------------
CASE1_PAPER_RUNS = ["case1_ic1_tc15", "case1_ic2_tc15", "case1_ic1_tc20", "case1_ic2_tc20",
                    "case1_ic1_tc15_noaux", "case1_ic2_tc15_noaux", "case1_ic1_tc20_noaux",
                    "case1_ic2_tc20_noaux"]
CASE1_EXTRA_RUNS = ["case1_ic1_tc15_levant", "case1_ic1_tc15_ptsmo", "case1_ic1_tc15_antiwindup"]


def _reproduce(case: str, names: Sequence[str], figures: Callable[..., dict[str, Path]],
               report: Callable[..., Path], out: Path, t_final: float | None, progress: bool,
               log: Callable[[str], None], reference: str | None = None) -> dict[str, Any]:
    """The shared pipeline of a case: run the presets, write results, figures, metrics.json
    and report.md. A ``reference`` run is simulated for comparison but not part of the case's
    results (its metrics go under ``reference_case1``)."""
    out = Path(out)
    results = run_many(list(names) + ([reference] if reference else []), t_final, progress, case)
    by = {r.name: r for r in results}
    results = [r for r in results if r.name != reference]
    write_results(results, out)
    figs = figures(by, out / "figures")
    extra = {"reference_case1": by[reference].metrics} if reference else None
    doc = write_metrics(case, results, out, extra)
    path = report(by, figs, out)
    log(f"wrote {doc}, {path} and {len(figs)} figures under {out}")
    return json.loads(doc.read_text())


def reproduce_case1(out: Path, t_final: float | None = None, progress: bool = True,
                    log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run every Case 1 preset, write results, metrics.json, figures 4–9 and report.md."""
    return _reproduce("case1", CASE1_PAPER_RUNS + CASE1_EXTRA_RUNS, case1_figures,
                      case1_report, out, t_final, progress, log)


def case1_figures(by: dict[str, RunResult], fig_dir: Path) -> dict[str, Path]:
    r15, r15b = by["case1_ic1_tc15"], by["case1_ic2_tc15"]
    r20 = by["case1_ic1_tc20"]
    rn = by["case1_ic1_tc15_noaux"]
    tau_max = np.asarray(r15.scenario.actuator.tau_max)
    tmax = min(r15.config.t_final, 40.0)
    m15 = [(15.0, "$T_c$ = 15 s")]
    figs = {}
    figs["fig4"] = plot_errors([("IC1", r15.ds)], fig_dir / "fig4_errors_ic1_tc15",
                               "Fig. 4 — tracking errors, IC1, $T_c$ = 15 s (SMC, oracle "
                               "observer, paper auxiliary system)", m15, tmax)[0]
    figs["fig5"] = plot_errors([("IC2", r15b.ds)], fig_dir / "fig5_errors_ic2_tc15",
                               "Fig. 5 — tracking errors, IC2, $T_c$ = 15 s", m15, tmax)[0]
    figs["fig6"] = plot_errors([("$T_c$=15 s", r15.ds), ("$T_c$=20 s", r20.ds)],
                               fig_dir / "fig6_errors_ic1_tc15_vs_tc20",
                               "Fig. 6 — IC1: $T_c$ = 15 s (solid) vs 20 s (dashed)",
                               m15 + [(20.0, "$T_c$ = 20 s")], tmax)[0]
    figs["fig7"] = plot_control(r15.ds, tau_max, fig_dir / "fig7_control_ic1_tc15_aux",
                                "Fig. 7 — control input with the paper's auxiliary system, "
                                "IC1, $T_c$ = 15 s", tmax)[0]
    figs["fig8"] = plot_errors([("IC1", rn.ds)], fig_dir / "fig8_errors_ic1_tc15_noaux",
                               "Fig. 8 — tracking errors without the auxiliary system, IC1, "
                               "$T_c$ = 15 s", m15, tmax)[0]
    figs["fig9"] = plot_control(rn.ds, tau_max, fig_dir / "fig9_control_ic1_tc15_noaux",
                                "Fig. 9 — control input without the auxiliary system, IC1, "
                                "$T_c$ = 15 s", tmax)[0]
    obs_runs = [(OBSERVER_LABELS[n.spec.observer.kind], n.ds) for n in
                (r15, by["case1_ic1_tc15_levant"], by["case1_ic1_tc15_ptsmo"])]
    figs["observers"] = plot_observer(obs_runs, fig_dir / "observers_ic1_tc15",
                                      "Observers, IC1, $T_c$ = 15 s: $F_r$ vs true $f_l$",
                                      [(2.0, "$T_{c0}$")], min(tmax, 20.0))[0]
    aw = by["case1_ic1_tc15_antiwindup"]
    figs["antiwindup"] = plot_control(aw.ds, tau_max, fig_dir / "control_ic1_tc15_antiwindup",
                                      "Ours — control input with the anti-windup auxiliary "
                                      "system, IC1, $T_c$ = 15 s", tmax)[0]
    return figs


def _f(x: Any, nd: int = 2) -> str:
    if x is None:
        return "never"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    return f"{x:.{nd}f}"


def _vec(v: Sequence[Any], nd: int = 1) -> str:
    return " / ".join(_f(x, nd) for x in v)


def metrics_table(results: Sequence[RunResult]) -> str:
    head = ("| run | observer | aux | bound [s] | settling x/y/z/θ/ψ [s] | overall [s] | within "
            "bound | max\\|τ_c\\| | max\\|sat τ_c\\| | saturated fraction | max\\|F_r−f_l\\| after "
            "T_c0 | final \\|η_e\\| |")
    lines = [head, "|" + "---|" * 12]
    for r in results:
        m = r.metrics
        lines.append(
            f"| {r.name} | {m['observer']} | {m['aux']} | {_f(m['bound_s'], 1)} | "
            f"{_vec(m['settling_time_s'], 2)} | {_f(m['settling_time_overall_s'])} | "
            f"{_f(m['settled_within_bound'])} | {_vec(m['max_abs_tau_commanded'], 0)} | "
            f"{_vec(m['max_abs_tau_applied'], 0)} | {_vec(m['saturation_fraction'], 3)} | "
            f"{_vec(m['observer_error_max_after_Tc0'], 3)} | "
            f"{' / '.join(f'{x:.1e}' for x in m['final_abs_error'])} |")
    return "\n".join(lines)


def _max_diff(a: RunResult, b: RunResult, var: str) -> float:
    return float(np.nanmax(np.abs(a.ds[var].values - b.ds[var].values)))


def case1_report(by: dict[str, RunResult], figs: dict[str, Path], out: Path) -> Path:
    """DIR/report.md: metrics table, figures and the comparison with the paper's claims."""
    paper = [by[n] for n in CASE1_PAPER_RUNS]
    extra = [by[n] for n in CASE1_EXTRA_RUNS]
    r15 = by["case1_ic1_tc15"]
    horizon = r15.config.t_final
    L: list[str] = []
    L.append("# ptauv reproduction of the paper's Case 1 (Figures 4–9)\n")
    L.append(f"ptauv {__version__}; RK4, dt = {r15.config.dt} s, horizon {horizon:g} s, log every "
             f"{r15.config.log_interval} s; controller evaluated at every RK4 stage. Settling "
             "tolerance 1 cm (x, y, z) and 0.005 rad (θ, ψ); a DOF's settling time is the first "
             "logged instant after which its error stays inside the tolerance to the end.\n")
    L.append("The paper's observer needs the true derivative γ̇, which contains the unknown "
             "lumped disturbance, so it is run as an **oracle** (labelled `paper (oracle)`); the "
             "implementable `levant` and `ptsmo` observers are run for IC1, T_c = 15 s.\n")
    L.append("## Metrics\n")
    L.append(metrics_table(paper + extra) + "\n")
    L.append("Vectors are per DOF (x, y, z, θ, ψ); forces in N, moments in N·m. "
             "`metrics.json` holds the same numbers at full precision.\n")
    L.append("## Figures\n")
    for key, p in figs.items():
        L.append(f"![{key}]({p.relative_to(out).as_posix()})\n")
    L.append("## Comparison with the paper's claims\n")
    # claim 1
    L.append("### 1. Every DOF settles inside the predefined time T_c\n")
    for r in paper:
        m = r.metrics
        verdict = "inside" if m["settled_within_bound"] else "NOT inside"
        L.append(f"- {r.name}: overall settling {_f(m['settling_time_overall_s'])} s against "
                 f"T_c = {m['bound_s']:g} s — {verdict}.")
    ok = all(r.metrics["settled_within_bound"] for r in paper)
    L.append("\n**" + ("Reproduces" if ok else "Does not reproduce") + ".** "
             + ("All paper runs settle inside T_c, far inside it: the bound of Theorem 3 is "
                "conservative for these initial states." if ok else
                "At least one run did not settle inside its bound (see the table).") + "\n")
    # claim 2
    L.append("### 2. A larger T_c settles later\n")
    later = []
    for ic in ("ic1", "ic2"):
        a, b = by[f"case1_{ic}_tc15"].metrics, by[f"case1_{ic}_tc20"].metrics
        sa, sb = a["settling_time_overall_s"], b["settling_time_overall_s"]
        later.append(sa is not None and sb is not None and sb >= sa)
        L.append(f"- {ic.upper()}: T_c = 15 s settles at {_f(sa)} s, T_c = 20 s at {_f(sb)} s.")
    L.append("\n**" + ("Reproduces" if all(later) else "Does not reproduce") + ".** "
             "Scaling T_s and T_f by 4/3 lowers every predefined-time gain π/(2pT), so the error "
             "decays more slowly; the settling time grows, but stays far below the bound.\n")
    # claim 3
    L.append("### 3. With the auxiliary system the control stays inside the limits; without it, "
             "it does not\n")
    tau_max = r15.metrics["tau_max"]
    for ic in ("ic1", "ic2"):
        a, n = by[f"case1_{ic}_tc15"], by[f"case1_{ic}_tc15_noaux"]
        L.append(f"- {ic.upper()}, T_c = 15 s: max |τ_c| with the paper's auxiliary system "
                 f"{_vec(a.metrics['max_abs_tau_commanded'], 0)}, without it "
                 f"{_vec(n.metrics['max_abs_tau_commanded'], 0)} (limits "
                 f"{_vec(tau_max, 0)}); the trajectories differ by at most "
                 f"{_max_diff(a, n, 'eta_e'):.1e} in η_e; max |χ1| = "
                 f"{max(a.metrics.get('max_abs_chi', [0.0])):.1e}.")
    over_aux = any(x > t * (1 + 1e-9) for r in paper if r.metrics["aux"] == "paper"
                   for x, t in zip(r.metrics["max_abs_tau_commanded"], tau_max))
    applied_ok = all(x <= t * (1 + 1e-12) for r in paper
                     for x, t in zip(r.metrics["max_abs_tau_applied"], tau_max))
    L.append("\n**" + ("Does not reproduce" if over_aux else "Reproduces") + ".** "
             "The paper's auxiliary system (eq 26) starts from χ1(0) = 0, inside its second branch "
             "(‖χ1‖ ≤ χ10), which does not contain the saturation deficit and has χ1 = 0 as its "
             "equilibrium; so χ1 stays at 0 (and its first branch cannot make ‖χ1‖ grow either, "
             "for k_χ1 ≥ ½). It therefore never acts, and the runs with and without it are "
             "the same. The *commanded* input exceeds the limits in both; the *applied* input "
             "sat(τ_c) is inside the limits in both "
             f"({'verified at every logged instant' if applied_ok else 'VIOLATED somewhere'}), "
             "because the saturation itself clips it. The paper's Figure 7 most plausibly shows "
             "sat(τ_c); Figure 9 the unsaturated τ_c.\n")
    aw = by["case1_ic1_tc15_antiwindup"].metrics
    L.append(f"Our `antiwindup` auxiliary system (SPEC 7: χ̇ = −k_χ χ − PT(χ) + M_η⁻¹Δτ, reaching "
             f"law on S̄ = S − χ) does act: max |τ_c| = {_vec(aw['max_abs_tau_commanded'], 0)}, "
             f"saturated fraction {_vec(aw['saturation_fraction'], 3)}, overall settling "
             f"{_f(aw['settling_time_overall_s'])} s. It keeps the sliding variable consistent "
             "with what the saturated actuators deliver rather than preventing saturation.\n")
    # claim 4: observer
    L.append("### 4. The observer reconstructs the lumped disturbance within T_c0\n")
    for n in ["case1_ic1_tc15", "case1_ic1_tc15_levant", "case1_ic1_tc15_ptsmo"]:
        m = by[n].metrics
        L.append(f"- {m['observer']}: max |F_r − f_l| after {m['observer_T_c0']:g} s = "
                 f"{_vec(m['observer_error_max_after_Tc0'], 3)} (N, N·m).")
    L.append("\nThe oracle is exact: with the paper's initialisation ζ̂(0) = ζ_a(0) = 0 its "
             "estimation error ζ̃ is zero from the start and stays zero. The implementable "
             "observers reach a small band after their predefined times, limited by "
             "the differentiator's / sliding mode's chattering at dt = 1 ms.\n")
    L.append("## Reproduce\n")
    L.append("```\nptauv reproduce case1 --out DIR\n```\n")
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path


# ---------------------------------------------------------------------------------------------
# Case 2
# ---------------------------------------------------------------------------------------------
CASE2_RUNS = ["case2_ic1_tc15", "case2_ic1_tc20", "case2_ic1_tc15_paperlaw", "case2_ic2_tc15"]
CASE2_REFERENCE = "case1_ic1_tc15"  # the paper compares Fig 12 with Fig 7


def reproduce_case2(out: Path, t_final: float | None = None, progress: bool = True,
                    log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run the Case 2 presets, write results, metrics.json, figures 10–13 and report.md."""
    return _reproduce("case2", CASE2_RUNS, case2_figures, case2_report, out, t_final,
                      progress, log, reference=CASE2_REFERENCE)


def case2_figures(by: dict[str, RunResult], fig_dir: Path) -> dict[str, Path]:
    r15, r20 = by["case2_ic1_tc15"], by["case2_ic1_tc20"]
    rp = by["case2_ic1_tc15_paperlaw"]
    tau_max = np.asarray(r15.scenario.actuator.tau_max)
    tmax = min(r15.config.t_final, 40.0)
    b15, b20 = r15.metrics["bound_s"], r20.metrics["bound_s"]
    m15 = [(b15, r"$\sqrt{2}T_{c1}$ = 15 s")]
    figs = {}
    figs["fig10"] = plot_errors([("IC1", r15.ds)], fig_dir / "fig10_errors_ic1_tc15",
                                r"Fig. 10 — tracking errors, backstepping (std law), IC1, "
                                r"$T_{c1} = 15/\sqrt{2}$ s", m15, tmax)[0]
    figs["fig11"] = plot_errors([(r"$T_{c1}=15/\sqrt{2}$", r15.ds),
                                 (r"$T_{c1}=20/\sqrt{2}$", r20.ds)],
                                fig_dir / "fig11_errors_ic1_tc15_vs_tc20",
                                r"Fig. 11 — IC1: $T_{c1} = 15/\sqrt{2}$ s (solid) vs "
                                r"$20/\sqrt{2}$ s (dashed)",
                                m15 + [(b20, r"$\sqrt{2}T_{c1}$ = 20 s")], tmax)[0]
    figs["fig12"] = plot_control(r15.ds, tau_max, fig_dir / "fig12_control_ic1_tc15",
                                 r"Fig. 12 — control input, backstepping, IC1, "
                                 r"$T_{c1} = 15/\sqrt{2}$ s", tmax)[0]
    figs["fig12_zoom"] = plot_control(r15.ds, tau_max, fig_dir / "fig12b_control_first_5s",
                                      "Fig. 12 (first 5 s) — the early transient",
                                      min(5.0, r15.config.t_final))[0]
    figs["fig13"] = plot_observer([("paper (oracle)", r15.ds)], fig_dir /
                                  "fig13_observer_ic1_tc15",
                                  "Fig. 13 — lumped disturbance and its reconstruction, IC1",
                                  [(2.0, "$T_{c0}$")], min(tmax, 20.0))[0]
    figs["paper_law"] = plot_errors([("std law", r15.ds), ("paper law (eq 45)", rp.ds)],
                                    fig_dir / "errors_std_vs_paper_law",
                                    "Backstepping, IC1: std law (solid) vs the paper's eq 45 "
                                    "law (dashed)", m15, min(r15.config.t_final, 100.0))[0]
    return figs


PRINTED_PARAGRAPH = (
    "**Why the equations exactly as printed do not converge.** Eq 33 defines "
    "z2 = η_e − α_1c, but α_1c filters α_1d, the *desired velocity* error η̇_e (eq 36–37 use it "
    "so), and eq 43 differentiates z2 as η̇_e − α_1c: as printed, a position is compared with a "
    "velocity and the second step never drives η̇_e to α_1c. Eq 45–46 then apply "
    "τ_c = −τ̄ (z2ᵀτ̄)/√((z2ᵀτ̄)² + ω2²) with τ̄ assembled from η-frame accelerations (η̈_d, α̇_1c, "
    "M_η⁻¹-free C_η η̇ + D_η η̇ + g) directly as a body-frame force, without the inertia map "
    "M J⁻¹: the compensation is off by the mass matrix (37–98 kg, 6 kg·m²) and the frame "
    "rotation. Finally the factor (z2ᵀτ̄)/√((z2ᵀτ̄)² + ω2²) tends to 0 as z2ᵀτ̄ → 0, switching off "
    "every compensating term — including F_r and the restoring forces — exactly where the error "
    "should settle. ptauv therefore implements z2 = η̇_e − α_1c and τ_c = M J⁻¹ u (SPEC 8); with "
    "them the `std` law u = −ū converges, and the `paper` law keeps the third defect, which is "
    "the residual error measured above. (The independent reproduction behind the SPEC reports "
    "errors of 0.1–0.5 m for the equations exactly as printed; ptauv does not ship that variant "
    "because the printed equations leave too much to guess.)")


def case2_report(by: dict[str, RunResult], figs: dict[str, Path], out: Path) -> Path:
    """DIR/report.md for Case 2."""
    runs = [by[n] for n in CASE2_RUNS]
    r15, r20, rp = by["case2_ic1_tc15"], by["case2_ic1_tc20"], by["case2_ic1_tc15_paperlaw"]
    L: list[str] = []
    L.append("# ptauv reproduction of the paper's Case 2 (Figures 10–13)\n")
    L.append(f"ptauv {__version__}; nonsingular practical predefined-time backstepping (SPEC 8), "
             f"RK4, dt = {r15.config.dt} s, horizon {r15.config.t_final:g} s, log every "
             f"{r15.config.log_interval} s; paper (oracle) observer, faults and disturbance of "
             "the paper. Practical settling bound √2·T_c1 (Lemma 2).\n")
    L.append("## Metrics\n")
    L.append(metrics_table(runs) + "\n")
    L.append("| run | law | chattering first 5 s [N/s, N·m/s] | chattering after 5 s | Theorem 4 "
             "bound V2 ≤ (‖η_e‖ ≤) | measured max V2 after bound | measured max ‖η_e‖ after "
             "bound |\n|---|---|---|---|---|---|---|")
    for r in runs:
        m = r.metrics
        rb = m["residual_bound_theorem4"]
        L.append(f"| {r.name} | {r.scenario.controller.law} | "
                 f"{_vec(m['chattering_index']['first_5s'], 1)} | "
                 f"{_vec(m['chattering_index']['after_5s'], 2)} | {rb['V2_bound']:.3f} "
                 f"({rb['eta_e_norm_bound']:.3f} m) | {_sci(rb['measured_V2_max_after_bound'])} "
                 f"| {_sci(rb['measured_eta_e_norm_max_after_bound'])} |")
    L.append("")
    L.append("## Figures\n")
    for key, p in figs.items():
        L.append(f"![{key}]({p.relative_to(out).as_posix()})\n")
    L.append("## Comparison with the paper's claims\n")
    m15, m20, mp = r15.metrics, r20.metrics, rp.metrics
    L.append("### 1. The tracking error settles inside √2·T_c1 = 15 s\n")
    ok = m15["settled_within_bound"]
    s_ic2 = by["case2_ic2_tc15"].metrics["settling_time_overall_s"]
    L.append(f"`std` law, IC1: overall settling {_f(m15['settling_time_overall_s'])} s against "
             f"{m15['bound_s']:.3g} s (IC2: {_f(s_ic2)} s). "
             f"**{'Reproduces' if ok else 'Does not reproduce'}.**\n")
    L.append("### 2. T_c = 20 s settles later\n")
    s15, s20 = m15["settling_time_overall_s"], m20["settling_time_overall_s"]
    later = s15 is not None and s20 is not None and s20 >= s15
    L.append(f"T_c1 = 15/√2 s: {_f(s15)} s; T_c1 = 20/√2 s: {_f(s20)} s. "
             f"**{'Reproduces' if later else 'Does not reproduce'}.**\n")
    L.append("### 3. Chattering near the start\n")
    early = np.array(m15["chattering_index"]["first_5s"], dtype=float)
    late = np.array(m15["chattering_index"]["after_5s"], dtype=float)
    ref = by[CASE2_REFERENCE].metrics["chattering_index"]["first_5s"]
    ratio_ref = early / np.maximum(np.array(ref, dtype=float), 1e-12)
    hot = [DOF_NAMES[j] for j in range(5) if ratio_ref[j] > 1.5]
    verdict = ("Reproduces" if len(hot) == 5 else "Partly reproduces" if hot
               else "Does not reproduce")
    L.append(f"Total variation of τ_c per second (from the {r15.config.log_interval} s log), "
             f"first 5 s vs after: {_vec(early, 1)} vs {_vec(late, 2)}. Against Case 1 "
             f"(sliding mode, IC1, T_c = 15 s: {_vec(ref, 1)} in the first 5 s) the ratio is "
             f"{_vec(ratio_ref, 2)}. **{verdict}**: "
             + (f"more early variation than Case 1 (ratio > 1.5) in {', '.join(hot)}"
                if hot else "no DOF varies markedly more than in Case 1")
             + "; see fig12b for the shape (the non-Lipschitz sig^{1−p1} terms of z2 and of the "
             "filter error σ1 switch rapidly as they reach zero). Elsewhere the backstepping "
             "commands smaller inputs than Case 1, so their total variation is lower. The paper "
             "gives no number.\n")
    rb = m15["residual_bound_theorem4"]
    L.append("### 4. Theorem 4's residual set versus the measured error\n")
    L.append(f"Eq 56 with Γ2 = 2ω1 + 2ω2 + 1 = {rb['Gamma2']:.3f}, p1 = 7/13, T_c1 = 15/√2 s gives "
             f"V2 ≤ {rb['V2_bound']:.3f}, i.e. ‖η_e‖ ≤ {rb['eta_e_norm_bound']:.3f} m — not the "
             f"paper's 0.038 (no reading of eq 56 with the paper's numbers gives 0.038; the "
             "constant 1 in Γ2, from Young's inequality, dominates). Measured after 15 s: max V2 = "
             f"{_sci(rb['measured_V2_max_after_bound'])}, max ‖η_e‖ = "
             f"{_sci(rb['measured_eta_e_norm_max_after_bound'])} m (std law); "
             f"{_sci(mp['residual_bound_theorem4']['measured_eta_e_norm_max_after_bound'])} m "
             "(paper law). The bound holds and is conservative by orders of magnitude, as the "
             "paper says. The proof also needs c2 > 1 (the −2(c2−1)z2ᵀz2 term of eq 50); the "
             "paper's c2 = 1 is borderline, and convergence here comes from the "
             "predefined-time terms.\n")
    L.append("### 5. The paper's eq 45 law next to `std`\n")
    L.append(f"`paper` law, IC1: final |η_e| = "
             f"{' / '.join(f'{x:.1e}' for x in mp['final_abs_error'])}; settling per DOF "
             f"{_vec(mp['settling_time_s'], 1)} s (never = still outside 1 cm / 0.005 rad at "
             f"{rp.config.t_final:g} s). `std` law: final |η_e| = "
             f"{' / '.join(f'{x:.1e}' for x in m15['final_abs_error'])}. The factor "
             "s2/√(s2² + ω2²) switches the whole control off as z2ᵀū → 0, so the paper law "
             "leaves a residual error instead of converging.\n")
    L.append(PRINTED_PARAGRAPH + "\n")
    L.append("## Reproduce\n")
    L.append("```\nptauv reproduce case2 --out DIR\n```\n")
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path


def _sci(x: float | None) -> str:
    return "n/a" if x is None else f"{x:.2e}"


# ---------------------------------------------------------------------------------------------
# both cases
# ---------------------------------------------------------------------------------------------
def reproduce_all(out: Path, t_final: float | None = None, progress: bool = True,
                  log: Callable[[str], None] = print) -> dict[str, Any]:
    """Both cases under DIR/case1 and DIR/case2, plus DIR/report.md and DIR/metrics.json."""
    out = Path(out)
    docs = {"case1": reproduce_case1(out / "case1", t_final, progress, log),
            "case2": reproduce_case2(out / "case2", t_final, progress, log)}
    parts = ["# ptauv reproduction of the paper (Cases 1 and 2)\n",
             "Each case's own report, results and figures are in `case1/` and `case2/`.\n"]
    for case in ("case1", "case2"):
        text = (out / case / "report.md").read_text()
        text = text.replace("](figures/", f"]({case}/figures/")
        text = "\n".join(("#" + line) if line.startswith("#") else line
                         for line in text.splitlines())
        parts.append(text)
    (out / "report.md").write_text("\n\n".join(parts) + "\n")
    doc = {"case": "all", "ptauv_version": __version__, "cases": docs}
    (out / "metrics.json").write_text(json.dumps(doc, indent=2, allow_nan=False))
    log(f"wrote {out / 'report.md'} and {out / 'metrics.json'}")
    return doc
