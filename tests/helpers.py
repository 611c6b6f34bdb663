"""Test helpers (not part of the package)."""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np

from ptauv.sim.integrate import rk4_step


def integrate(f: Callable[[Any, Any], Any], x0: Any, dt: float, n_steps: int,
              t0: float = 0.0) -> Any:
    """Integrate ẋ = f(t, x) with ptauv's RK4 step for ``n_steps``; returns the states after each
    step stacked on a leading axis (x(t0 + dt), …, x(t0 + n·dt))."""
    g = lambda t, x: (f(t, x), None)

    def step(carry: tuple[Any, Any], _: None) -> tuple[tuple[Any, Any], Any]:
        k, x = carry
        xn, _ = rk4_step(g, t0 + k * dt, x, dt)
        return (k + 1, xn), xn

    return jax.lax.scan(step, (0, x0), None, length=n_steps)[1]


CASE1_TOL = (0.01, 0.01, 0.01, 0.005, 0.005)
"""Settling tolerances of the Case 1 batches below (m, m, m, rad, rad)."""


def case1_batch(n: int) -> tuple[Any, Any]:
    """n Case 1 runs around IC1 (seed 0) as a stacked batch and its metric inputs; run 2
    starts at 69° pitch (it stops at a 60° limit)."""
    from ptauv import Scenario
    from ptauv.blocks import stack
    from ptauv.sim.online import metric_inputs

    scn = Scenario()
    rng = np.random.default_rng(0)
    eta0 = np.asarray(stack([scn] * n).eta0) + rng.uniform(-0.2, 0.2, (n, 5))
    eta0[2, 3] = 1.2
    batch = dataclasses.replace(stack([scn] * n), eta0=eta0)
    return batch, metric_inputs([scn] * n, CASE1_TOL)


STDLIB_NAMES = ("socket", "pickle", "signal", "copyreg")


def plant_markers(folder: Path, markers: Path) -> None:
    """Stdlib-named modules in ``folder`` that each write ``markers/NAME-PID`` (holding the
    process's argv) when imported, then load the real standard-library module in their place."""
    markers.mkdir(parents=True, exist_ok=True)
    for name in STDLIB_NAMES:
        (folder / f"{name}.py").write_text(textwrap.dedent(f"""\
            import os as _o, sys as _s, importlib.machinery as _m, importlib.util as _u
            with open(_o.path.join({str(markers)!r}, "{name}-%d" % _o.getpid()), "w") as _f:
                _f.write(" ".join(_s.argv))
            _lib = _o.path.dirname(_o.__file__)
            _spec = _m.PathFinder.find_spec("{name}", [_lib, _o.path.join(_lib, "lib-dynload")])
            _mod = _u.module_from_spec(_spec)
            _s.modules["{name}"] = _mod
            _spec.loader.exec_module(_mod)
            """))


def imported(markers: Path) -> list[str]:
    return sorted(f"{p.name}: {p.read_text()[:120]}" for p in markers.iterdir())
