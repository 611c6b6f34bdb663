"""The tuner's gradient in forward against reverse mode (``ptauv.sim.derivatives``): compile
time and seconds per gradient of one tuning problem, each mode in its own process (the
compiler's caches and the persistent cache kept out).

    python benchmarks/bench_gradient.py                       # backstepping, 4 gains
    python benchmarks/bench_gradient.py --base case1_ic1_tc15 --observer ndo   # 8 gains

Pin it to one core for figures comparable with the others (``taskset -c 1``)."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys, time
import ptauv
from ptauv.jax_config import use_fast_compile_flags
use_fast_compile_flags()
import jax, jax.numpy as jnp, numpy as np
from ptauv.sim import derivatives
from ptauv.tune.cost import Objective
from ptauv.tune.spec import theta0, tune_from_dict
a = json.loads(sys.argv[1])
if a["mode"] == "reverse":
    derivatives.FORWARD_MAX = 0
doc = {"base": a["base"], "t_final": a["t_final"], "log_interval": 0.05, "train": a["runs"],
       "held_out": 1, "steps": 1, "learning_rate": 0.1,
       "sample": {"initial": {"kind": "box", "half_width": [0.2, 0.2, 0.05, 0.05, 0.05]}}}
if a["tune"]:
    doc["tune"] = a["tune"]
if a["observer"]:  # a base file: the base with that observer
    import pathlib, tempfile
    f = pathlib.Path(tempfile.mkdtemp()) / "base.toml"
    f.write_text(f'name = "b"\nbase = "{a["base"]}"\n[observer]\nkind = "{a["observer"]}"\n')
    doc["base"] = str(f)
    tn = tune_from_dict(doc, str(f.parent / "bench.toml"))
else:
    tn = tune_from_dict(doc, "bench.toml")
obj = Objective(tn, tn.sweep.batch(0, range(a["runs"])))
th = jnp.asarray(theta0(obj.ctrl0, tn.names, obj.obs0))
t = time.perf_counter()
jax.block_until_ready(obj.value_and_grad(th))
first = time.perf_counter() - t
times = []
for _ in range(a["repeat"]):
    t = time.perf_counter()
    (j, _), g = obj.value_and_grad(th)
    jax.block_until_ready(g)
    times.append(time.perf_counter() - t)
print(json.dumps({"n": int(th.size), "first_s": first, "grad_s": float(np.median(times)),
                  "cost": float(j), "grad": np.asarray(g).tolist()}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="case2_ic1_tc15", help="preset or scenario file")
    ap.add_argument("--observer", default="", help="observer kind to tune with (e.g. ndo)")
    ap.add_argument("--tune", nargs="*", default=None, help="the gains to tune (default: all)")
    ap.add_argument("--t-final", type=float, default=3.0, help="horizon [s]")
    ap.add_argument("--runs", type=int, default=2, help="runs in the training set")
    ap.add_argument("--repeat", type=int, default=5, help="timed gradients after the first")
    args = ap.parse_args()
    if args.runs < 1 or args.repeat < 1 or not 0 < args.t_final <= 100:
        ap.error("--runs and --repeat must be >= 1, --t-final in (0, 100]")
    env = {**os.environ, "PTAUV_CACHE_DIR": ""}  # no persistent cache: compile every time
    out = {}
    for mode in ("forward", "reverse"):
        a = {"mode": mode, "base": args.base, "observer": args.observer,
             "t_final": args.t_final, "runs": args.runs, "tune": args.tune, "repeat": args.repeat}
        p = subprocess.run([sys.executable, "-c", CHILD, json.dumps(a)], env=env,
                           capture_output=True, text=True)
        if p.returncode != 0:
            sys.exit(f"{mode}: {p.stderr.strip().splitlines()[-1] if p.stderr else p.returncode}")
        out[mode] = json.loads(p.stdout.strip().splitlines()[-1])
    f, r = out["forward"], out["reverse"]
    import numpy as np

    gf, gr = np.asarray(f["grad"]), np.asarray(r["grad"])
    rel = float(np.max(np.abs(gf - gr)) / max(np.max(np.abs(gr)), 1e-300))
    print(f"{args.base} observer={args.observer or 'base'} {f['n']} inputs, {args.runs} runs "
          f"x {args.t_final:g} s")
    for mode, x in out.items():
        print(f"  {mode:8s} first call (compile) {x['first_s']:6.2f} s   gradient "
              f"{x['grad_s']:.3f} s   cost {x['cost']:.10g}")
    print(f"  forward/reverse: compile {f['first_s'] / r['first_s']:.2f}, gradient "
          f"{f['grad_s'] / r['grad_s']:.2f}; largest gradient difference {rel:.1e} of its size")


if __name__ == "__main__":
    main()
