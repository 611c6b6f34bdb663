"""Wall time of the ``ptauv`` commands a user waits for, each in a fresh process (issue 23).

Prints, best and median of ``--repeat`` processes each, the commands that compute nothing
(``ptauv --help``, ``ptauv run --help``, ``ptauv scenarios``, ``ptauv show``, ``ptauv
thrusters``), a warm ``ptauv run`` of a 2 s Case 1 scenario with ``--figures none`` and with
``--figures png`` (one untimed run first fills the compilation cache), the imports behind them
(``import jax``, ``import ml_dtypes``, ``import xarray``) and the C yardstick of
``../shared/bench/`` when it is there, as the VM's speed of the moment (its figure moves by 2-3x
between hours on the project's VM: compare versions by alternating, in one call of this script)::

    python benchmarks/bench_startup.py [--repeat 5]

Each ``ptauv …`` row runs ``python -m ptauv.cli …`` with this interpreter (the console script
runs the same code). Targets (issue 23): the light commands ≤ 0.5 s
(``show`` and ``thrusters`` ≤ 2 s), ``ptauv run`` of a 2 s scenario ≤ 2.5 s with ``--figures
none`` and ≤ 3.5 s with PNG.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIO = "case1_ic1_tc15"


def _wall(cmd: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return dt


def _series(label: str, make: object, repeat: int, target: float | None, cwd: Path) -> None:
    times = [_wall(make(i), cwd) for i in range(repeat)]  # type: ignore[operator]
    goal = "" if target is None else f"  (target ≤ {target:g} s)"
    print(f"{label:<58} best {min(times):5.2f} s, median {statistics.median(times):5.2f} s"
          f"{goal}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5, help="processes per command")
    args = ap.parse_args()
    ptauv = [sys.executable, "-m", "ptauv.cli"]
    py = sys.executable
    import importlib.metadata as md

    print(f"# python {sys.version.split()[0]}, jax {md.version('jax')}, ml_dtypes "
          f"{md.version('ml_dtypes')}, xarray {md.version('xarray')}")
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    from bench_core import c_reference

    c_us = c_reference()
    print("C yardstick: " + ("not found (../shared/bench/limit.c)" if c_us is None
                             else f"{c_us:.2f} us per RK4 step (the VM's speed now)"))
    with tempfile.TemporaryDirectory() as tmp:
        cwd = Path(tmp)
        for mod in ("ml_dtypes", "jax", "xarray"):
            _series(f"python -c 'import {mod}'", lambda i, m=mod: [py, "-c", f"import {m}"],
                    args.repeat, None, cwd)
        light = [("ptauv --help", ["--help"], 0.5), ("ptauv run --help", ["run", "--help"], 0.5),
                 ("ptauv scenarios", ["scenarios"], 0.5),
                 (f"ptauv show {SCENARIO}", ["show", SCENARIO], 2.0),
                 ("ptauv thrusters auv8", ["thrusters", "auv8"], 2.0)]
        for label, argv, target in light:
            _series(label, lambda i, a=argv: ptauv + a, args.repeat, target, cwd)
        run = ptauv + ["run", SCENARIO, "--t-final", "2"]
        _wall(run + ["--figures", "none", "-o", "warm"], cwd)  # fills the compilation cache
        for fig, target in (("none", 2.5), ("png", 3.5)):
            def make(i: int, f: str = fig) -> list[str]:
                out = cwd / f"{f}{i}"
                shutil.rmtree(out, ignore_errors=True)
                return run + ["--figures", f, "-o", str(out)]
            _series(f"ptauv run {SCENARIO} --t-final 2 --figures {fig}", make, args.repeat,
                    target, cwd)


if __name__ == "__main__":
    main()
