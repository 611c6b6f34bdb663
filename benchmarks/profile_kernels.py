"""Where a Case 1 batch's time goes, kernel by kernel: ``perf`` samples mapped onto XLA's kernels.

XLA's CPU backend compiles each fusion into its own machine-code function in anonymous memory, so
``perf report`` shows only raw addresses for them (``[JIT] tid …``, about 80 % of a batch's
samples). LLVM registers every object it loads with the GDB JIT interface
(``__jit_debug_descriptor``, a symbol of ``libjax_common.so``); this script reads that list in
the profiled process after its runs, writes the objects (their symbols carry the load addresses)
and maps each sample onto its kernel. Linux with ``perf`` and ``nm`` (binutils) only::

    taskset -c 1 python benchmarks/profile_kernels.py [--n 128] [--horizon 10] [--share]

The batch is ``bench_batch.py``'s (Case 1 around IC1, metrics only, the command's XLA flags);
``perf`` records only the timed calls (``--control`` FIFO), not the import and compile. Prints
the share of samples by library and the top kernels, each with the operation it comes from and
whether it reads a transposed operand (``copy(transpose(…))`` inside the fusion: a strided
read of a component-major ``[5, runs]`` vector into a run-major ``[runs, 5]`` one).
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path


def _descriptor_offset(lib: str) -> int:
    """Offset of ``__jit_debug_descriptor`` in ``lib`` (its static symbol table)."""
    out = subprocess.run(["nm", lib], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] == "__jit_debug_descriptor":
            return int(parts[0], 16)
    raise SystemExit(f"{lib} has no __jit_debug_descriptor symbol: cannot map JIT code")


def _dump_jit_objects(where: Path) -> int:
    """Write every object registered with the GDB JIT interface to ``where``; their count."""
    import ctypes

    maps = [line.split() for line in open("/proc/self/maps") if "libjax_common.so" in line]
    if not maps:
        raise SystemExit("libjax_common.so is not loaded: is this jaxlib ≥ 0.4.36?")
    lib = maps[0][-1]
    base = min(int(m[0].split("-")[0], 16) for m in maps if int(m[2], 16) == 0)

    class Entry(ctypes.Structure):
        pass

    Entry._fields_ = [("next", ctypes.POINTER(Entry)), ("prev", ctypes.POINTER(Entry)),
                      ("addr", ctypes.c_void_p), ("size", ctypes.c_uint64)]

    class Descriptor(ctypes.Structure):
        _fields_ = [("version", ctypes.c_uint32), ("flag", ctypes.c_uint32),
                    ("relevant", ctypes.POINTER(Entry)), ("first", ctypes.POINTER(Entry))]

    desc = Descriptor.from_address(base + _descriptor_offset(lib))
    entry, n = desc.first, 0
    while entry:
        e = entry.contents
        (where / f"jit{n:05d}.o").write_bytes(ctypes.string_at(e.addr, e.size))
        n += 1
        entry = e.next
    return n


def child(args: argparse.Namespace, work: Path) -> None:
    """The profiled process: compile, signal perf on, time the calls, perf off, dump objects."""
    import time

    sys.path.insert(0, str(Path(__file__).parent))
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + f" --xla_dump_to={work / 'hlo'}"
                               " --xla_dump_hlo_as_text --xla_dump_hlo_module_re=.*simulate.*")
    from ptauv.jax_config import use_fast_compile_flags

    use_fast_compile_flags()
    import dataclasses

    import jax
    import numpy as np

    import ptauv
    from ptauv import stack
    from ptauv.sim.online import metric_inputs

    scn, n = ptauv.Scenario(), args.n
    batch = stack([scn] * n)
    batch = dataclasses.replace(batch, eta0=np.asarray(batch.eta0)
                                + np.random.default_rng(0).uniform(-0.2, 0.2, (n, 5)))
    mi = metric_inputs([scn] * n, (0.01, 0.01, 0.01, 0.005, 0.005))
    cfg = ptauv.SimConfig(t_final=args.horizon, log_interval=args.horizon / 10,
                          precision=args.precision)

    def call() -> None:
        jax.block_until_ready(ptauv.run_batch(batch, cfg, metrics=mi, logs=False,
                                              share=args.share))

    call()
    ctl = os.environ.get("PTAUV_PERF_CTL")
    if ctl:
        with open(ctl, "w") as f:
            f.write("enable\n")
    best = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    if ctl:
        with open(ctl, "w") as f:
            f.write("disable\n")
    print(f"{best / (n * cfg.n_steps) * 1e6:.3f} us per run-step (best of {args.repeat})")
    print(f"{_dump_jit_objects(work)} JIT objects")


def _symbols(work: Path) -> list[tuple[int, int, str]]:
    syms = []
    for obj in sorted(work.glob("jit*.o")):
        out = subprocess.run(["nm", "-S", "--defined-only", str(obj)], capture_output=True,
                             text=True).stdout
        for line in out.splitlines():
            p = line.split()
            if len(p) == 4 and p[2] in "Tt":
                syms.append((int(p[0], 16), int(p[1], 16), p[3]))
    return sorted(syms)


def _fusions(work: Path) -> dict[str, tuple[str, bool]]:
    """Kernel name → (the op_name it comes from, whether its fusion reads a transpose)."""
    texts = sorted((work / "hlo").glob("*simulate_pure.cpu_after_optimizations.txt"))
    if not texts:
        return {}
    hlo = texts[-1].read_text()
    bodies = {m.group(1): m.group(2) for m in re.finditer(
        r"^%([\w.\-]+) \(.*?\{\n(.*?)^\}", hlo, re.S | re.M)}
    info = {}
    for m in re.finditer(r"^\s+%([\w.\-]+) = .*? fusion\(.*?calls=%([\w.\-]+)(.*)$", hlo, re.M):
        op = re.search(r'op_name="([^"]*)"', m.group(3))
        where = op.group(1).split("/")[-2:] if op else ["?"]
        info[m.group(1)] = ("/".join(where), "transpose(" in bodies.get(m.group(2), ""))
    return info


def report(data: Path, work: Path, top: int) -> None:
    syms = _symbols(work)
    starts = [s[0] for s in syms]
    out = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,dso"],
                         capture_output=True, text=True).stdout
    kernels: collections.Counter[str] = collections.Counter()
    libs: collections.Counter[str] = collections.Counter()
    total = 0
    for line in out.splitlines():
        p = line.split(None, 1)
        if not p:
            continue
        total += 1
        try:
            ip = int(p[0], 16)
        except ValueError:
            continue
        i = bisect.bisect_right(starts, ip) - 1
        if i >= 0 and ip < syms[i][0] + max(syms[i][1], 1):
            kernels[syms[i][2]] += 1
            libs["XLA kernels (JIT)"] += 1
        else:
            m = re.search(r"\(([^)]*)\)", p[1] if len(p) > 1 else "")
            libs[Path(m.group(1)).name if m else "?"] += 1
    if not total:
        raise SystemExit("perf recorded no samples")
    print(f"{total} samples")
    for name, v in libs.most_common(6):
        print(f"  {100 * v / total:6.2f} %  {name}")
    info = _fusions(work)
    trans = sum(v for k, v in kernels.items() if info.get(k, ("", False))[1])
    print(f"  {100 * trans / total:6.2f} %  in kernels that read a transposed operand")
    print(f"top {top} kernels:")
    for name, v in kernels.most_common(top):
        op, tr = info.get(name, ("?", False))
        print(f"  {100 * v / total:6.2f} %  {name:34s} {op}{'  [transpose]' if tr else ''}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=128, help="runs in the batch")
    ap.add_argument("--horizon", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--precision", default="float64", choices=("float64", "float32"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--share", action="store_true", help="pass shared leaves once")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--keep", default=None,
                    help="keep perf.data, the JIT objects and the optimised HLO in this folder")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args, Path(args.child))
        return
    with tempfile.TemporaryDirectory(prefix="ptauv-prof-") as tmp:
        work = Path(args.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        ctl = work / "ctl"
        if ctl.exists():
            ctl.unlink()
        os.mkfifo(ctl)
        data = work / "perf.data"
        cmd = ["perf", "record", "-q", "-F", "4000", "-D", "-1", f"--control=fifo:{ctl}",
               "-o", str(data), sys.executable, __file__, "--child", str(work),
               "--n", str(args.n), "--horizon", str(args.horizon), "--precision",
               args.precision, "--repeat", str(args.repeat), *(["--share"] if args.share else [])]
        try:
            subprocess.run(cmd, check=True, env={**os.environ, "PTAUV_PERF_CTL": str(ctl)})
        except FileNotFoundError:
            raise SystemExit("needs perf (linux-perf) on PATH") from None
        report(data, work, args.top)


if __name__ == "__main__":
    main()
