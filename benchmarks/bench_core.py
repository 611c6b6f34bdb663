"""Core simulator benchmark: compile time, kernels per RK4 step and throughput at dt = 1 ms.

Prints compile time (cold, and with the persistent compilation cache warm, each in a fresh
process), single-run throughput of the PD baseline loop and of the Case 1 loop, the Case 1
loop's kernels per RK4 step, and batched throughput for several batch sizes (the Case 1
batches each in a fresh process, ``bench_batch.py``). For a per-core figure run it under
``taskset -c 0``.
Run: ``python benchmarks/bench_core.py [--batches 1,64,1024,8192] [--batch-horizon 2.0]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import subprocess
import sys
import tempfile
import time


def _pd_scenario():
    import ptauv

    return ptauv.Scenario(controller=ptauv.ComputedTorquePD(), observer=ptauv.NoObserver())


def _compile_phase() -> None:
    import jax

    import ptauv
    from ptauv.jax_config import use_fast_compile_flags
    from ptauv.sim.engine import run_compiled as _run_single

    if os.environ.get("BENCH_CLI_FLAGS") == "1":
        use_fast_compile_flags()
    ptauv.enable_compilation_cache()
    scn = _pd_scenario() if os.environ.get("BENCH_LOOP") == "pd" else ptauv.Scenario()
    cfg = ptauv.SimConfig(t_final=30.0)
    t0 = time.perf_counter()
    lowered = _run_single.lower(scn, cfg)
    t1 = time.perf_counter()
    lowered.compile()
    print(json.dumps({"trace_s": t1 - t0, "compile_s": time.perf_counter() - t1,
                      "jax": jax.__version__}))


def compile_times(loop: str = "case1", cli_flags: bool = True) -> tuple[float, float, float]:
    """(trace, cold compile, warm-cache compile) [s] of one loop, each in a fresh process;
    ``cli_flags``: with the ``ptauv`` command's compiler flags."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PTAUV_CACHE_DIR=cache, BENCH_LOOP=loop,
                   BENCH_CLI_FLAGS="1" if cli_flags else "0")
        env.pop("XLA_FLAGS", None)
        out = []
        for _ in range(2):
            r = subprocess.run([sys.executable, __file__, "--compile-phase"], env=env,
                               capture_output=True, text=True, check=True)
            out.append(json.loads(r.stdout.strip().splitlines()[-1]))
    return out[0]["trace_s"], out[0]["compile_s"], out[1]["compile_s"]


def c_reference(horizon: float = 30.0) -> float | None:
    """Build and run the hand-written C loop of ``../shared/bench/`` (the yardstick; see its
    README): µs per RK4 step on this machine, or None when it is not there or cannot be built."""
    import re
    import shutil
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "shared" / "bench" / "limit.c"
    cc = shutil.which("cc") or shutil.which("gcc")
    if not src.is_file() or cc is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        exe = Path(d) / "limit"
        r = subprocess.run([cc, "-O2", "-march=native", "-o", str(exe), str(src), "-lm"],
                           capture_output=True, text=True)
        if r.returncode != 0:
            return None
        best = None
        for _ in range(3):
            out = subprocess.run([str(exe), str(horizon), "1e-3", "1", "1"], capture_output=True,
                                 text=True, check=True).stdout
            us = float(re.search(r"us/step ([0-9.]+)", out).group(1))
            best = us if best is None else min(best, us)
        return best


def _timeit(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--compile-phase", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--batches", default="1,64,1024,8192")
    ap.add_argument("--batch-horizon", type=float, default=2.0, help="simulated seconds per run")
    ap.add_argument("--single-horizon", type=float, default=100.0)
    ap.add_argument("--skip-compile", action="store_true")
    ap.add_argument("--precisions", default="float64,float32",
                    help="the Case 1 batches' loop precisions (SimConfig.precision)")
    ap.add_argument("--case1", action=argparse.BooleanOptionalAction, default=True,
                    help="also time the Case 1 closed loop (sliding mode + oracle observer)")
    ap.add_argument("--startup", action=argparse.BooleanOptionalAction, default=True,
                    help="also time the ptauv commands in fresh processes (bench_startup.py)")
    ap.add_argument("--xla-defaults", action="store_true",
                    help="XLA's default flags, not the ptauv command's (use_fast_compile_flags)")
    args = ap.parse_args()
    if args.compile_phase:
        _compile_phase()
        return
    if not args.xla_defaults:  # what the ptauv command runs with (its subprocesses inherit it)
        from ptauv.jax_config import use_fast_compile_flags

        use_fast_compile_flags()

    import jax
    import numpy as np

    import ptauv
    from ptauv import stack

    def run_raw(scn, cfg, batched=False):
        return ptauv.run_batch(scn, cfg) if batched else ptauv.run(scn, cfg)

    print(f"# ptauv {ptauv.__version__}, jax {jax.__version__}, backend {jax.default_backend()}, "
          f"{jax.devices()[0].device_kind}, python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs, XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}")
    if not args.skip_compile:
        for loop in ("pd", "case1"):
            for flags in (True, False):
                tr, cold, warm = compile_times(loop, flags)
                print(f"{loop} loop, single run: trace {tr:.2f} s, compile cold {cold:.2f} s, "
                      f"warm cache {warm:.2f} s ({'CLI flags' if flags else 'XLA defaults'})")

    scn = _pd_scenario()
    cfg = ptauv.SimConfig(t_final=args.single_horizon, log_interval=0.1)
    jax.block_until_ready(run_raw(scn, cfg))
    dt_s = _timeit(lambda: jax.block_until_ready(run_raw(scn, cfg)))
    print(f"PD loop, single run: {cfg.n_steps} steps in {dt_s:.3f} s -> "
          f"{cfg.n_steps / dt_s:,.0f} steps/s")

    cfg_b = ptauv.SimConfig(t_final=args.batch_horizon, log_interval=args.batch_horizon / 10)
    rng = np.random.default_rng(0)
    for n in [int(b) for b in args.batches.split(",")]:
        base = _pd_scenario()
        batch = stack([base] * n)
        eta0 = np.asarray(batch.eta0) + rng.uniform(-0.2, 0.2, (n, 5))
        batch = dataclasses.replace(batch, eta0=eta0)
        t0 = time.perf_counter()
        jax.block_until_ready(run_raw(batch, cfg_b, batched=True))
        first = time.perf_counter() - t0
        el = _timeit(lambda b=batch: jax.block_until_ready(run_raw(b, cfg_b, batched=True)),
                     repeat=2)
        steps = n * cfg_b.n_steps
        print(f"PD loop, batch {n:5d}: {steps:,} run-steps in {el:.3f} s -> "
              f"{steps / el:,.0f} steps/s (first call incl. compile {first:.2f} s)")

    if args.case1:
        from kernels import count_kernels, describe

        scn1 = ptauv.Scenario()  # the paper's Case 1 (SMC + oracle observer + paper aux)
        cfg1 = ptauv.SimConfig(t_final=30.0, log_interval=0.01)
        k = count_kernels(scn1, cfg1)
        print(f"Case 1 loop: {describe(k)}")
        jax.block_until_ready(run_raw(scn1, cfg1))
        el = _timeit(lambda: jax.block_until_ready(run_raw(scn1, cfg1)), repeat=5)
        us = el / cfg1.n_steps * 1e6
        print(f"Case 1 closed loop, single 30 s run logged every 10 ms (best of 5): {el:.3f} s "
              f"-> {us:.2f} us/step, {cfg1.n_steps / el:,.0f} steps/s")
        c_us = c_reference()
        if c_us is None:
            print("C reference: ../shared/bench/limit.c not found or not buildable (skipped)")
        else:
            print(f"C reference (../shared/bench/limit.c, -O2 -march=native, best of 3): "
                  f"{c_us:.2f} us/step -> ptauv / C = {us / c_us:.2f}x")
        here = os.path.dirname(os.path.abspath(__file__))
        for n in (128, 1024):  # each in its own process (bench_batch.py): in one process a
            # program's figure moved by ±10 % with what had run before it (RESULTS.md)
            for label, flags in (("logged", ["--logged"]), ("metrics only", []),
                                 ("metrics only, shared leaves", ["--share"]),
                                 ("metrics only, a sweep worker's flags", ["--study"])):
                # (--study: its own flags, not this process's, which the child would inherit)
                env = ({k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
                       if "--study" in flags else None)
                for prec in args.precisions.split(","):  # float64 and float32 side by side
                    r = subprocess.run([sys.executable, os.path.join(here, "bench_batch.py"),
                                        "--n", str(n), "--horizon", str(args.batch_horizon),
                                        "--precision", prec, "--repeat", "2", *flags],
                                       capture_output=True, text=True, check=True, env=env)
                    us = float(r.stdout.split(" us per run-step")[0].rsplit(" ", 1)[-1])
                    rate = 1e6 / us
                    ratio = "" if c_us is None else f" = {rate * c_us * 1e-6:.2f}x the C's steps/s"
                    print(f"Case 1 closed loop, batch {n:5d} ({label}, {prec}): {rate:,.0f} "
                          f"run-steps/s ({us:.2f} us per run-step){ratio}")
    if args.startup:  # the commands' wall time, each in a fresh process
        here = os.path.dirname(os.path.abspath(__file__))
        subprocess.run([sys.executable, os.path.join(here, "bench_startup.py"), "--repeat", "3"],
                       check=True)  # its lines (and any error) straight to this terminal


if __name__ == "__main__":
    main()
