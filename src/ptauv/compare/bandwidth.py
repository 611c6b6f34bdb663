"""Fair tuning of the baseline controllers: one bandwidth factor per controller (docs/compare.md).

Each baseline declares ``scaled(c)``: its gains with time compressed by ``c`` (for a linear law
K_p·c², K_d·c, K_i·c³; each sliding-mode law's map is in its docstring). :func:`match_bandwidth`
picks the ``c`` in [0.1, 10] whose fault-free IC1 run (the paper's disturbance, saturation limits
and oracle observer; faults off) settles closest to a target — the predefined-time sliding-mode
controller's settling time in the same run — and reports whether it is within ±10 %. Settling
is the overall settling time on the 0.01 s log grid with the SPEC tolerances.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import numpy as np

from .. import registry
from ..model.actuators import ActuatorParams, FaultSchedule
from ..paper import PAPER_ETA0_IC1
from ..sim.config import SimConfig
from ..sim.metrics import DEFAULT_TOL
from ..sim.scenario import Scenario

C_RANGE = (0.1, 10.0)
"""The bandwidth factors searched (the issue's range)."""
MATCH = 0.10
"""Relative settling-time tolerance of a match (±10 %)."""
TUNING_CONFIG = SimConfig(dt=1e-3, t_final=30.0, log_interval=0.01)
"""The tuning runs' integration settings."""


class Match(NamedTuple):
    """Result of :func:`match_bandwidth`: the factor, the tuned controller, its settling time
    [s] (NaN: did not settle), the target [s] and whether |T − target| ≤ 10 % of the target."""

    c: float
    controller: Any
    settling_s: float
    target_s: float
    matched: bool


def tuning_scenario(controller: Any, base: Any = None) -> Scenario:
    """The fault-free run used for tuning, with ``controller``: by default the paper's Case 1
    from IC1 with the faults switched off (disturbance, saturation and the oracle observer
    kept); with ``base`` (a :class:`~ptauv.scenario.ScenarioSpec`, e.g. the ``bluerov2_heavy``
    preset, healthy) that scenario, its per-DOF defaults fitted to its vehicle."""
    if base is None:
        return Scenario(controller=controller, observer=registry.create("observer", "paper"),
                        actuator=ActuatorParams(fault=FaultSchedule.healthy()),
                        eta0=PAPER_ETA0_IC1)
    from ..sim.scenario import adapt_to_vehicle

    scn = base.scenario
    return dataclasses.replace(scn, controller=adapt_to_vehicle(controller,
                                                                type(scn.vehicle).n_dof()))


def settling_times(controllers: list[Any], cfg: SimConfig = TUNING_CONFIG,
                   tol: Any = DEFAULT_TOL, base: Any = None) -> np.ndarray:
    """Overall settling time [s] of each controller's tuning run (NaN: never settled or the run
    stopped), all of one type, simulated as one batch (``base``: see :func:`tuning_scenario`;
    its metrics tolerance is used)."""
    from ..blocks import stack
    from ..sim.engine import run_batch
    from ..sim.online import finish_batch, metric_inputs

    if base is not None:
        tol = base.metrics.tol
    scns = [tuning_scenario(c, base) for c in controllers]
    res = run_batch(stack(scns), cfg, metric_inputs(scns, tol), logs=False)
    codes = np.asarray(res.fail_code)
    out = [m["settling_time_overall_s"] for m in finish_batch(res, cfg.times, scns, tol)]
    return np.asarray([np.nan if t is None or c != 0 else t for t, c in zip(out, codes)],
                      dtype=float)


def reference_settling(cfg: SimConfig = TUNING_CONFIG, base: Any = None) -> float:
    """The target: the paper's sliding-mode controller (T_c = 15 s; the base's own controller
    with ``base``) in the tuning run [s]."""
    ctrl = registry.create("controller", "smc") if base is None else base.scenario.controller
    return float(settling_times([ctrl], cfg, base=base)[0])


def match_bandwidth(controller: Any, target_s: float, cfg: SimConfig = TUNING_CONFIG,
                    points: int = 25, base: Any = None) -> Match:
    """The ``c`` in :data:`C_RANGE` whose ``controller.scaled(c)`` settles closest to
    ``target_s``: a log-spaced grid, then a finer grid between the two best neighbours."""
    lo, hi = np.log(C_RANGE[0]), np.log(C_RANGE[1])
    best_c, best_t = None, np.nan
    for _ in range(2):
        cs = np.exp(np.linspace(lo, hi, points))
        ts = settling_times([controller.scaled(float(c)) for c in cs], cfg, base=base)
        err = np.where(np.isfinite(ts), np.abs(ts - target_s), np.inf)
        k = int(np.argmin(err))
        if best_c is None or err[k] < abs(best_t - target_s) or not np.isfinite(best_t):
            best_c, best_t = float(cs[k]), float(ts[k])
        step = (hi - lo) / (points - 1)
        lo, hi = np.log(best_c) - step, np.log(best_c) + step
    tuned = controller.scaled(best_c)
    ok = bool(np.isfinite(best_t) and abs(best_t - target_s) <= MATCH * target_s)
    return Match(best_c, tuned, best_t, float(target_s), ok)


BASELINES = ("pd", "pid", "bl_smc", "nftsmc", "stsmc")
"""The baseline controllers the comparison tunes (registry names)."""
BASELINE_PRESET = "case1_ic1_{kind}"
"""Preset name of each tuned baseline under the paper's Case 1 conditions."""


def baseline_controllers(n_dof: int = 5) -> list[Any]:
    """The baselines tuned by :func:`main`, at their default (untuned) gains, for a vehicle of
    ``n_dof`` DOFs."""
    from ..sim.scenario import adapt_to_vehicle

    return [adapt_to_vehicle(registry.create("controller", k), n_dof) for k in BASELINES]


def preset_toml(match: Match, base_name: str | None = None) -> str:
    """The tuned baseline under the paper's Case 1 conditions (faults on, IC1, 100 s) as a
    preset file; with ``base_name`` (a preset, e.g. ``bluerov2_heavy``) under that preset's
    conditions, named ``{base_name}_{kind}``."""
    from ..scenario import load_scenario

    kind = match.controller.kind
    if base_name is None:
        base = load_scenario("case1_ic1_tc15")
        name = BASELINE_PRESET.format(kind=kind)
        what = ("Paper Case 1 conditions (faults, disturbance, saturation, oracle observer, "
                "initial state 1)")
    else:
        base = load_scenario(base_name)
        name = f"{base_name}_{kind}"
        what = f"The {base_name} preset's conditions"
    spec = dataclasses.replace(
        base, name=name,
        description=(f"{what} with the {kind} baseline, bandwidth-matched "
                     f"(c = {match.c:.4g}) to settle like the PT sliding-mode controller in the "
                     f"fault-free run ({match.settling_s:.2f} s vs {match.target_s:.2f} s); "
                     "see docs/compare.md"),
        scenario=dataclasses.replace(base.scenario, controller=match.controller))
    return spec.to_toml()


def main(argv: list[str] | None = None) -> None:
    """``python -m ptauv.compare.bandwidth [--write DIR]``: tune every baseline, print the table and
    (with ``--write``) write the presets."""
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--write", type=Path, help="directory to write the preset files to")
    ap.add_argument("--base", help="tune on this preset's healthy run (e.g. bluerov2_heavy) "
                    "instead of the paper's Case 1")
    args = ap.parse_args(argv)
    base = None
    if args.base is not None:
        from ..scenario import load_scenario

        base = load_scenario(args.base)
    target = reference_settling(base=base)
    print(f"target: PT sliding mode ({args.base or 'paper Case 1, T_c = 15 s'}), fault-free "
          f"run: {target:.2f} s")
    print("| controller | c | settling [s] | within ±10 % |\n|---|---|---|---|")
    n = 5 if base is None else type(base.scenario.vehicle).n_dof()
    for ctrl in baseline_controllers(n):
        m = match_bandwidth(ctrl, target, base=base)
        print(f"| {ctrl.kind} | {m.c:.4g} | {m.settling_s:.2f} | {'yes' if m.matched else 'no'} |")
        if args.write is not None:
            name = (BASELINE_PRESET.format(kind=ctrl.kind) if base is None
                    else f"{args.base}_{ctrl.kind}")
            (args.write / f"{name}.toml").write_text(preset_toml(m, args.base),
                                                     encoding="utf-8")


if __name__ == "__main__":
    main()
