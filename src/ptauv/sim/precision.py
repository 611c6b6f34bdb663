"""The reduced-precision mode of :func:`~ptauv.sim.engine.run` and
:func:`~ptauv.sim.engine.run_batch` (``SimConfig(precision="float32")``, ``[simulation]
precision`` in files): the whole closed loop traced and compiled with JAX's 64-bit types off, so
every floating-point operation of the program is float32 (XLA's CPU backend vectorises float32
``exp``/``log``, and a SIMD register holds twice as many lanes).

What stays exact: the step counter is an integer (time is k·dt rounded to float32 once, so its
error does not accumulate; :class:`~ptauv.sim.config.SimConfig` caps a float32 run at 2¹⁷ steps,
where float32's spacing near t is still ≤ dt/64), and the integer parameters (the noise seeds,
up to 2³²) enter as ``uint32`` instead of being rounded to float32. The results come back
widened to float64 (every float32 value is a float64), so the tables, files and metrics code
are the same; ``docs/precision.md`` says what float32 changes in the results (measured).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import jax
import numpy as np

from ..blocks import Param, ParameterError, spec_of

NO_THRUSTERS = ("the thrust allocator's active-set tolerances (1e-9 relative, a pseudo-inverse "
                "cut at 1e-13) are below float32's resolution; the float32 loop is not "
                "measured with thrusters")
SAMPLED_OBSERVER = ("measured under sampled control: float32 changed 55 of 100 PT backstepping "
                    "verdicts with the Levant differentiator, 14 of 100 with the PT "
                    "sliding-mode observer; docs/precision.md")


def _float32_observers() -> str:
    from .. import registry

    ok = [n for n in registry.names("observer")
          if getattr(registry.get("observer", n), "float32_sampled", False)]
    return " or ".join(ok) if ok else "none registered"


def refusal(scn: Any, cfg: Any) -> tuple[str, str] | None:
    """Why ``scn`` may not run in ``cfg``'s float32 loop, as (allowed, reason), or ``None``."""
    if not reduced(cfg):
        return None
    if scn.thrusters is not None:
        return "float64 with [thrusters]", NO_THRUSTERS
    obs = scn.observer
    if cfg.control_period is not None and not type(obs).float32_sampled:
        return (f"float64 for observer.kind = {obs.kind!r} under sampled control "
                "(simulation.control_period); float32 takes observer "
                f"{_float32_observers()} there", SAMPLED_OBSERVER)
    return None


def check(scn: Any, cfg: Any, field: str = "precision") -> None:
    """Raise :class:`~ptauv.blocks.ParameterError` naming ``field`` when ``scn`` may not run in
    ``cfg``'s float32 loop (:func:`refusal`)."""
    why = refusal(scn, cfg)
    if why is not None:
        raise ParameterError(field, "float32", why[0], why[1])


def reduced(cfg: Any) -> bool:
    """Whether ``cfg`` asks for the float32 loop."""
    return getattr(cfg, "precision", "float64") == "float32"


@contextmanager
def loop_precision(cfg: Any) -> Iterator[None]:
    """Trace, compile and call the loop in ``cfg``'s precision (a no-op for float64)."""
    if not reduced(cfg):
        yield
        return
    with jax.enable_x64(False):
        yield


def _integers_exact(block: Any) -> Any:
    """``block`` with its integer parameters as ``uint32`` arrays (recursively through nested
    blocks), so the float32 program does not round a seed above 2²⁴."""
    if not dataclasses.is_dataclass(block) or not getattr(block, "_ptauv_block", False):
        return block
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(block):
        v = getattr(block, f.name)
        spec = spec_of(f)
        if isinstance(spec, Param) and spec.integer and v is not None:
            a = np.asarray(v)
            if a.size and (np.min(a) < 0 or np.max(a) >= 2 ** 32):
                raise ValueError(f"{f.name} = {v!r}: the float32 loop takes integer parameters "
                                 "in [0, 2³²)")
            changes[f.name] = a.astype(np.uint32)
        elif isinstance(v, tuple) and v and all(getattr(x, "_ptauv_block", False) for x in v):
            new = tuple(_integers_exact(x) for x in v)
            if any(n is not o for n, o in zip(new, v)):
                changes[f.name] = new
        elif getattr(v, "_ptauv_block", False):
            new = _integers_exact(v)
            if new is not v:
                changes[f.name] = new
    return dataclasses.replace(block, **changes) if changes else block


def _narrow(a: Any) -> Any:
    if hasattr(a, "dtype") and a.dtype == np.float64:
        return a.astype(np.float32)  # (a float64 JAX array would keep its type under jit)
    return a


def prepare(tree: Any, cfg: Any) -> Any:
    """A scenario (or the metric inputs) as the loop of ``cfg``'s precision takes it: integer
    parameters as ``uint32``, float64 arrays as float32 (unchanged for float64)."""
    if not reduced(cfg) or tree is None:
        return tree
    if hasattr(tree, "observer"):  # a scenario (not the metric inputs)
        check(tree, cfg)
    return jax.tree_util.tree_map(_narrow, _integers_exact(tree))


def widen(res: Any, cfg: Any) -> Any:
    """A float32 run's result with its floating-point arrays as float64 (exact); unchanged for
    float64."""
    if not reduced(cfg):
        return res

    def up(a: Any) -> Any:
        if hasattr(a, "dtype") and a.dtype == np.float32:
            return jax.numpy.asarray(a, dtype=np.float64)
        if hasattr(a, "dtype") and a.dtype == np.int32:
            return jax.numpy.asarray(a, dtype=np.int64)
        return a

    return jax.tree_util.tree_map(up, res)


def check_untraced(traced: bool, cfg: Any) -> None:
    """The float32 loop switches JAX's 64-bit mode for its own program, which cannot happen
    inside a caller's ``jit``/``grad``/``vmap``: refuse clearly."""
    if traced and reduced(cfg):
        raise ValueError("precision = 'float32' runs through run()/run_batch() called outside "
                         "jax.jit/grad/vmap (the gradient tools, tune and falsify, run float64)")
