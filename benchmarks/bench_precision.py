"""The float32 loop against float64 on whole studies (issue 23): wall time and what changes in
the results.

    python benchmarks/bench_precision.py [--sweep examples/sweep_case1_1000.toml]
        [--compare examples/compare_paper.toml] [--out out/precision] [--workers 2]
        [--reuse]

Each study runs twice through the CLI (``ptauv sweep`` / ``ptauv compare``), as given (float64)
and with ``precision = "float32"`` added at the top of a copy of the file; the per-run tables
are then compared run by run:

- the verdicts (``status``, ``settled``, ``within_bound``): every run whose verdict differs is
  listed with its float64 settling time and bound; the issue excuses those whose float64
  settling time lies within one log interval of the bound;
- the settling times (overall and per DOF): the fraction of runs within one log interval;
- every other metric: the largest absolute and relative difference, the metrics dominated by
  rounding after settling (error floor, chattering, observer error) listed as
  precision-dependent rather than compared.

``--presets`` also runs every shipped preset without thrusters once in each precision at its
own horizon (the paper's 100 s) and reports the largest |Δη| and the settling times.
The shipped comparison (the Levant differentiator under sampled control) is a combination the
float32 loop refuses, because of what this script measured: its float32 run switches the
refusal off in its own process. ``--reuse`` compares the outputs already in ``--out`` without
running again. Writes
``OUT/precision.md`` and prints it.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

VERDICTS = ("status", "settled", "within_bound")
DEPENDENT = ("final_err", "rms_after", "max_after", "obs_err", "tv_", "total_variation")
"""Metric name prefixes dominated by rounding after settling (reported, not compared)."""


_UNCHECKED = ("import sys, ptauv.sim.precision as p; p.refusal = lambda scn, cfg: None; "
              "from ptauv.cli import console; sys.argv[0] = 'ptauv'; console()")
"""The CLI with the float32 loop's refusals switched off (in this process only: workers 0), to
measure the combinations it refuses (the shipped comparison's Levant differentiator under
sampled control)."""


def _run(kind: str, path: Path, out: Path, workers: int, unchecked: bool = False) -> float:
    head = [sys.executable, "-c", _UNCHECKED] if unchecked else [sys.executable, "-m",
                                                                    "ptauv.cli"]
    cmd = head + [kind, str(path), "--out", str(out), "--workers",
                  str(0 if unchecked else workers), "--no-progress", "--overwrite"]
    if kind == "compare":
        cmd += ["--no-figures"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _table(kind: str, out: Path) -> pd.DataFrame:
    t = pd.read_parquet(out / ("compare.parquet" if kind == "compare" else "runs.parquet"))
    keys = ["scenario", "run_id"] if kind == "compare" else ["run_id"]
    return t.set_index(keys).sort_index()


def _verdicts_differ(a: pd.DataFrame, b: pd.DataFrame) -> np.ndarray:
    """Per run: whether any verdict column differs (within_bound is <NA> for a controller
    without a bound, and <NA> equals <NA>)."""
    diff = np.zeros(len(a), bool)
    for col in VERDICTS:
        if col in a:
            diff |= (a[col].astype("string").fillna("<NA>")
                     != b[col].astype("string").fillna("<NA>")).to_numpy(bool)
    return diff


def _settling_agree(x: np.ndarray, y: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(within ``tol`` or both unsettled, both settled) per run."""
    both = ~np.isnan(x) & ~np.isnan(y)
    return (both & (np.abs(x - y) <= tol)) | (np.isnan(x) & np.isnan(y)), both


def compare_tables(a: pd.DataFrame, b: pd.DataFrame, log_interval: float,
                   by: str | None = None) -> list[str]:
    """Markdown lines: float64 table ``a`` against float32 table ``b`` (same runs); ``by``: a
    column (the controller) to break the verdicts and settling times down by first."""
    if not a.index.equals(b.index):
        raise SystemExit("the two studies have different runs")
    L = [f"{len(a)} runs; log interval {log_interval:g} s.", ""]
    tol = log_interval * (1 + 1e-9)
    if by is not None and by in a:
        L += [f"| {by} | runs | verdicts differing | within bound (a / b) | settling time within "
              "one log interval | median abs. settling-time difference [s] |",
              "|---|---|---|---|---|---|"]
        for key in dict.fromkeys(a[by]):
            m = (a[by] == key).to_numpy()
            wa = a["within_bound"][m].astype("string").fillna("<NA>")
            wb = b["within_bound"][m].astype("string").fillna("<NA>")
            flips = int(_verdicts_differ(a[m], b[m]).sum())
            x = a["settling_overall_s"][m].to_numpy(float)
            y = b["settling_overall_s"][m].to_numpy(float)
            ok, both = _settling_agree(x, y, tol)
            share = lambda w: "–" if (w == "<NA>").all() else f"{(w == 'True').mean():.3f}"
            med = np.median(np.abs(x - y)[both]) if both.any() else float("nan")
            L.append(f"| {key} | {int(m.sum())} | {flips} | {share(wa)} / {share(wb)} | "
                     f"{ok.mean():.1%} | {med:.3g} |")
        L.append("")
    diff = _verdicts_differ(a, b)
    near = (np.abs(a["settling_overall_s"] - a["bound_s"]) <= tol).to_numpy()
    L.append(f"- verdicts ({', '.join(VERDICTS)}) that differ: **{int(diff.sum())}** "
             f"({int((diff & ~near).sum())} not excused by a float64 settling time within one "
             "log interval of the bound)")
    for idx in np.flatnonzero(diff):
        r64, r32 = a.iloc[idx], b.iloc[idx]
        L.append(f"  - {a.index[idx]}: float64 {r64['status']}/{r64['within_bound']} settling "
                 f"{r64['settling_overall_s']:.3f} s (bound {r64['bound_s']:g} s), float32 "
                 f"{r32['status']}/{r32['within_bound']} settling "
                 f"{r32['settling_overall_s']:.3f} s")
    for col in [c for c in a.columns if c.startswith("settling_")]:
        x, y = a[col].to_numpy(float), b[col].to_numpy(float)
        ok, both = _settling_agree(x, y, tol)
        same_nan = np.isnan(x) == np.isnan(y)
        worst = np.max(np.abs(x - y)[both]) if both.any() else 0.0
        L.append(f"- `{col}`: within one log interval in **{ok.mean():.4%}** of runs "
                 f"({int((~same_nan).sum())} settled in one precision only); largest "
                 f"difference {worst:.3g} s")
    L += ["", "| metric | largest abs. difference | largest rel. difference | |",
          "|---|---|---|---|"]
    for col in a.columns:
        if col.startswith("settling_") or col in VERDICTS or a[col].dtype.kind != "f":
            continue
        x, y = a[col].to_numpy(float), b[col].to_numpy(float)
        both = np.isfinite(x) & np.isfinite(y)
        if not both.any():
            continue
        d = np.abs(x - y)[both]
        rel = d / np.maximum(np.abs(x[both]), 1e-300)
        if d.max() == 0:
            continue
        dep = "precision-dependent" if col.startswith(DEPENDENT) else ""
        L.append(f"| `{col}` | {d.max():.3g} | {rel.max():.3g} | {dep} |")
    return L


class _Perturbed:
    """A sweep whose batches start ``delta`` [m] off in x (everything else delegated)."""

    def __init__(self, sweep, delta):
        self._sweep, self._delta = sweep, delta

    def __getattr__(self, name):
        return getattr(self._sweep, name)

    def batch(self, *args, **kw):
        import dataclasses

        b = self._sweep.batch(*args, **kw)
        eta0 = np.array(b.eta0, dtype=float)
        eta0[:, 0] += self._delta
        return dataclasses.replace(b, eta0=eta0)


def float64_control(path: Path, table: pd.DataFrame, log_interval: float,
                    delta: float = 1e-9) -> list[str]:
    """The float64 verdicts' own sensitivity: every Monte Carlo scenario of comparison ``path``
    re-run in float64 with each initial x moved by ``delta`` [m], compared run by run with the
    unperturbed float64 ``table`` as float32 is."""
    from ptauv.compare.spec import load_compare
    from ptauv.sweep.worker import run_chunk

    cmp = load_compare(path)
    parts = []
    for s in cmp.scenarios:
        if s.runs == 1:
            continue
        sw = _Perturbed(s.sweep, delta)
        for cell, start, stop in s.sweep.chunks():
            df, _ = run_chunk(sw, cell, start, stop)
            df.insert(0, "scenario", s.label)
            parts.append(df)
    pert = pd.concat(parts, ignore_index=True).set_index(["scenario", "run_id"]).sort_index()
    base = table.loc[pert.index]
    L = [f"Control: the Monte Carlo scenarios again in **float64**, each initial x moved by "
         f"{delta:g} m (against the unperturbed float64 runs, as float32 is above):", ""]
    return L + compare_tables(base, pert, log_interval, by="controller_label")


def _b(v: bool | None) -> str:
    return "–" if v is None else ("yes" if v else "no")


def _s(v: float | None) -> str:
    return "–" if v is None else f"{v:.4g}"


def presets() -> list[str]:
    """One line per preset without thrusters: float32 against float64 at its own horizon."""
    import dataclasses

    from ptauv.runner import metrics_entry
    from ptauv.scenario import load_scenario, preset_names
    from ptauv.sim.results import simulate

    L = ["| preset | horizon [s] | max abs. Δη (x, y, z / θ, ψ) | settling float64 [s] | "
         "settling float32 [s] | within bound (64/32) |", "|---|---|---|---|---|---|"]
    for name in preset_names():
        spec = load_scenario(name)
        if spec.scenario.thrusters is not None:
            continue
        runs = {}
        for prec in ("float64", "float32"):
            cfg = dataclasses.replace(spec.config, precision=prec)
            ds = simulate(spec.scenario, cfg)
            runs[prec] = (ds, metrics_entry(spec, spec.scenario, cfg, ds))
        (a, ma), (b, mb) = runs["float64"], runs["float32"]
        d = np.max(np.abs(a["eta"].values - b["eta"].values), axis=0)
        L.append(f"| {name} | {spec.config.t_final:g} | {max(d[:3]):.2g} / {max(d[3:]):.2g} | "
                 f"{_s(ma['settling_time_overall_s'])} | {_s(mb['settling_time_overall_s'])} | "
                 f"{_b(ma['settled_within_bound'])} / {_b(mb['settled_within_bound'])} |")
        print(L[-1], flush=True)
    return L


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweep", default="examples/sweep_case1_1000.toml")
    ap.add_argument("--compare", default="examples/compare_paper.toml")
    ap.add_argument("--out", type=Path, default=Path("out/precision"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reuse", action="store_true", help="compare existing outputs only")
    ap.add_argument("--presets", action="store_true", help="also every preset, single runs")
    ap.add_argument("--control", action="store_true",
                    help="also the comparison's Monte Carlo runs in float64, perturbed by 1e-9 m")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    import tomllib

    report = ["# float32 against float64", ""]
    for kind, src in (("sweep", args.sweep), ("compare", args.compare)):
        if not src:
            continue
        src = Path(src)
        raw = tomllib.loads(src.read_text())
        if "precision" in raw:
            raise SystemExit(f"{src} sets precision itself: give a float64 study file")
        f32 = args.out / f"{src.stem}_float32.toml"
        f32.write_text('precision = "float32"\n' + src.read_text())
        li = float(raw.get("log_interval", 0.05 if kind == "sweep" else 0.01))
        o64, o32 = args.out / f"{src.stem}_float64", args.out / f"{src.stem}_float32"
        report += [f"## `{kind} {src}`", ""]
        if not args.reuse:
            t64 = _run(kind, src, o64, args.workers)
            refused = kind == "compare"  # (the shipped comparison: Levant, sampled control)
            t32 = _run(kind, f32, o32, args.workers, unchecked=refused)
            report.append(f"Wall time ({args.workers} workers, compile included): float64 "
                          f"{t64:.1f} s, float32 {t32:.1f} s ({t64 / t32:.2f}×)."
                          if not refused else "float32 run with its refusals switched off, "
                          "in one process (times not comparable).")
            print(report[-1], flush=True)
            report.append("")
        t64 = _table(kind, o64)
        report += compare_tables(t64, _table(kind, o32), li, by="controller_label") + [""]
        if kind == "compare" and args.control:
            report += float64_control(src, t64, li) + [""]
    if args.presets:
        report += ["## Every preset without thrusters, one run each", ""] + presets() + [""]
    text = "\n".join(report)
    (args.out / "precision.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
