"""How far a one-ulp change of the initial state moves a run: the BlueROV2 Heavy preset (PT
sliding mode + ``ptsmo``, eight thrusters) by default, over 30 s, for one ulp of each initial
pose component (``docs/decisions.md``, "Switching terms"; ``benchmarks/RESULTS.md``).

    python benchmarks/ulp_sensitivity.py [PRESET] [T_FINAL]

Prints, per perturbed component, max |Δη| over the run, after 2 s, and max |ΔF_r|.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

import ptauv
from ptauv.blocks import stack
from ptauv.scenario import load_scenario


def main() -> None:
    name = sys.argv[1] if len(sys.argv) > 1 else "bluerov2_heavy"
    t_final = float(sys.argv[2]) if len(sys.argv) > 2 else 30.0
    spec = load_scenario(name)
    cfg = dataclasses.replace(spec.config, t_final=t_final, log_interval=0.1)
    scn = spec.scenario
    eta0 = np.asarray(scn.eta0, dtype=float)
    variants = [scn]
    for i in range(eta0.shape[0]):
        e = eta0.copy()
        e[i] = np.nextafter(e[i], np.inf) if e[i] != 0 else 1e-300  # (XLA flushes subnormals)
        variants.append(dataclasses.replace(scn, eta0=e))
    res = ptauv.run_batch(stack(variants), cfg)
    eta, F = np.asarray(res.logs["eta"]), np.asarray(res.logs["F_r"])
    after = np.arange(eta.shape[1]) * cfg.log_interval >= 2.0
    names = type(scn.vehicle).dof_names
    print(f"{name}, {t_final:g} s, one ulp of the initial pose component:")
    for j in range(1, len(variants)):
        d = np.abs(eta[j] - eta[0]).max(axis=1)
        print(f"  {names[j - 1]:>6}: max|Δη| {d.max():.2e} m, after 2 s {d[after].max():.2e} m, "
              f"max|ΔF_r| {np.abs(F[j] - F[0]).max():.2e} N")


if __name__ == "__main__":
    main()
