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

``--reuse`` compares the outputs already in ``--out`` without running again. Writes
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


def _run(kind: str, path: Path, out: Path, workers: int) -> float:
    cmd = [sys.executable, "-m", "ptauv.cli", kind, str(path), "--out", str(out),
           "--workers", str(workers), "--no-progress", "--overwrite"]
    if kind == "compare":
        cmd += ["--no-figures"]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _table(kind: str, out: Path) -> pd.DataFrame:
    t = pd.read_parquet(out / ("compare.parquet" if kind == "compare" else "runs.parquet"))
    keys = ["scenario", "run_id"] if kind == "compare" else ["run_id"]
    return t.set_index(keys).sort_index()


def compare_tables(a: pd.DataFrame, b: pd.DataFrame, log_interval: float) -> list[str]:
    """Markdown lines: float64 table ``a`` against float32 table ``b`` (same runs)."""
    if not a.index.equals(b.index):
        raise SystemExit("the two studies have different runs")
    L = [f"{len(a)} runs; log interval {log_interval:g} s.", ""]
    tol = log_interval * (1 + 1e-9)
    diff = np.zeros(len(a), bool)
    for col in VERDICTS:
        if col in a:
            diff |= (a[col] != b[col]).to_numpy()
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
        both = ~np.isnan(x) & ~np.isnan(y)
        same_nan = np.isnan(x) == np.isnan(y)
        ok = (both & (np.abs(x - y) <= tol)) | (np.isnan(x) & np.isnan(y))
        worst = np.max(np.abs(x - y)[both]) if both.any() else 0.0
        L.append(f"- `{col}`: within one log interval in **{ok.mean():.4%}** of runs "
                 f"({int((~same_nan).sum())} settled in one precision only); largest "
                 f"difference {worst:.3g} s")
    L += ["", "| metric | largest abs. difference | largest rel. difference | |", "|---|---|---|---|"]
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sweep", default="examples/sweep_case1_1000.toml")
    ap.add_argument("--compare", default="examples/compare_paper.toml")
    ap.add_argument("--out", type=Path, default=Path("out/precision"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reuse", action="store_true", help="compare existing outputs only")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    import tomllib

    report = ["# float32 against float64", ""]
    for kind, src in (("sweep", args.sweep), ("compare", args.compare)):
        if not src:
            continue
        src = Path(src)
        f32 = args.out / f"{src.stem}_float32.toml"
        f32.write_text('precision = "float32"\n' + src.read_text())
        raw = tomllib.loads(src.read_text())
        li = float(raw.get("log_interval", 0.05 if kind == "sweep" else 0.01))
        o64, o32 = args.out / f"{src.stem}_float64", args.out / f"{src.stem}_float32"
        report += [f"## `{kind} {src}`", ""]
        if not args.reuse:
            t64 = _run(kind, src, o64, args.workers)
            t32 = _run(kind, f32, o32, args.workers)
            report.append(f"Wall time ({args.workers} workers, compile included): float64 "
                          f"{t64:.1f} s, float32 {t32:.1f} s ({t64 / t32:.2f}×).")
            report.append("")
        report += compare_tables(_table(kind, o64), _table(kind, o32), li) + [""]
    text = "\n".join(report)
    (args.out / "precision.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
