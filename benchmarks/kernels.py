"""Kernels per RK4 step: the number of compiled XLA kernels (fusions and other non-trivial
instructions) a run's optimised HLO executes per RK4 step (the step body's own, plus four times
the stage loop's body).

Noise cannot hide it, so it is the regression metric for the loop's cost. Run:
``python benchmarks/kernels.py [PRESET ...]``.
"""

from __future__ import annotations

import re
import sys
from typing import Any

_TRIVIAL = {"parameter", "get-tuple-element", "tuple", "constant", "bitcast"}


def _computations(hlo: str) -> dict[str, list[str]]:
    comps: dict[str, list[str]] = {}
    cur = None
    for line in hlo.splitlines():
        m = re.match(r"^(?:ENTRY )?%?([\w.\-]+) .*\{$", line)
        if m and not line.startswith(" "):
            cur = m.group(1)
            comps[cur] = []
        elif line.startswith("}"):
            cur = None
        elif cur:
            comps[cur].append(line)
    return comps


def _own(comps: dict[str, list[str]], body: str) -> dict[str, int]:
    """Non-trivial instructions of one computation (a taken conditional counts its larger
    branch's fusions; a nested while counts as one instruction)."""
    ops: dict[str, int] = {}
    for line in comps.get(body, []):
        m = re.search(r"= (?:\(.*?\)|\S+) ([\w\-]+)\(", line)
        if m and m.group(1) not in _TRIVIAL:
            ops[m.group(1)] = ops.get(m.group(1), 0) + 1
        br = re.search(r"branch_computations=\{([^}]*)\}", line)
        if br:  # kernels of the taken branch (the larger one) run too
            inner = [sum(1 for x in comps.get(c, []) if " fusion(" in x)
                     for c in re.findall(r"%([\w.\-]+)", br.group(1))]
            ops["fusion"] = ops.get("fusion", 0) + max(inner, default=0)
    return ops


def count_hlo(hlo: str) -> dict[str, Any]:
    """Counts per RK4 step. The four stages are a while loop of trip count 4 over one copy of
    the closed loop (``ptauv.integrate.rk4_step``): a step runs the step body's own kernels
    once and the stage body's four times. Without such a loop: the body with the most fusions
    (the stages written out)."""
    comps = _computations(hlo)
    loops = []  # (parent, body, trip count or None)
    for parent, lines in comps.items():
        for line in lines:
            m = re.search(r"while\(%[\w.]+\), condition=%[\w.\-]+, body=%([\w.\-]+)", line)
            if m:
                n = re.search(r'known_trip_count":\{"n":"(\d+)"', line)
                loops.append((parent, m.group(1), int(n.group(1)) if n else None))
    stages = [(p, b) for p, b, n in loops if n == 4]
    if stages:
        parent, body = max(stages, key=lambda pb: _own(comps, pb[1]).get("fusion", 0))
        step, stage = _own(comps, parent), _own(comps, body)
        ops = {k: step.get(k, 0) + 4 * stage.get(k, 0) for k in set(step) | set(stage)}
        return {"body": body, "fusions": ops.get("fusion", 0), "kernels": sum(ops.values()),
                "ops": ops, "stage_fusions": stage.get("fusion", 0)}
    best = None
    for _, body, _ in loops:
        ops = _own(comps, body)
        entry = {"body": body, "fusions": ops.get("fusion", 0),
                 "kernels": sum(ops.values()), "ops": ops}
        if best is None or entry["fusions"] > best["fusions"]:
            best = entry
    return best or {"body": None, "fusions": 0, "kernels": 0, "ops": {}}


def loops_in_one_kernel(hlo: str) -> tuple[int, int]:
    """(while loops XLA runs kernel by kernel, while loops compiled into one kernel inside an
    ``xla_cpu_small_call``: ``ptauv.jax_config.SMALL_LOOP_BYTES``) of an optimised HLO text.
    :func:`count_hlo` counts the fusions of either kind of loop."""
    comps = _computations(hlo)
    inside = {c for lines in comps.values() for line in lines if "xla_cpu_small_call" in line
              for c in re.findall(r"to_apply=%([\w.\-]+)", line)}
    todo = list(inside)
    while todo:  # every computation a small call reaches
        for line in comps.get(todo.pop(), []):
            for c in re.findall(r"%([\w.\-]+)", line):
                if c in comps and c not in inside:
                    inside.add(c)
                    todo.append(c)
    n_out = sum(" while(" in ln for c, lines in comps.items() if c not in inside for ln in lines)
    n_in = sum(" while(" in ln for c in inside for ln in comps[c])
    return n_out, n_in


def count_kernels(scn: Any, cfg: Any) -> dict[str, Any]:
    """Kernel counts of the compiled single run of ``scn`` under ``cfg`` (:func:`count_hlo`),
    with ``"loops"``: :func:`loops_in_one_kernel`'s (kernel by kernel, in one kernel)."""
    from ptauv.sim.engine import run_compiled as _run_single

    hlo = _run_single.lower(scn, cfg).compile().as_text()
    return {**count_hlo(hlo), "loops": loops_in_one_kernel(hlo)}


def describe(c: dict[str, Any]) -> str:
    """One line of :func:`count_kernels`' result: the fusions per RK4 step are dispatched one by
    one only where the loops run kernel by kernel; inside a one-kernel loop they are its parts."""
    by_kernel, whole = c["loops"]
    how = ("each dispatched" if not whole else "inside one-kernel loops" if not by_kernel
           else f"{whole} of {whole + by_kernel} loops in one kernel")
    return f"{c['fusions']} fusions ({c['kernels']} kernels) per RK4 step, {how}"


def main() -> None:
    import ptauv  # noqa: F401
    from ptauv.scenario import load_scenario

    for name in sys.argv[1:] or ["case1_ic1_tc15", "case2_ic1_tc15"]:
        spec = load_scenario(name).with_config(t_final=30.0)
        c = count_kernels(spec.scenario, spec.config)
        print(f"{name}: {describe(c)} "
              f"({', '.join(f'{k} {v}' for k, v in sorted(c['ops'].items()))})")


if __name__ == "__main__":
    main()
