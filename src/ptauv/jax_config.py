"""JAX configuration: the float64 policy and the persistent compilation cache.

**float64 policy.** ptauv's numerics are float64 throughout: importing :mod:`ptauv` enables JAX's
x64 mode (``jax_enable_x64``), as documented in the README and ``docs/api.md``; every result is
checked to be float64 (a ``TypeError`` otherwise), and Dask workers assert it before they run.
This is the one global JAX setting ptauv changes on import.

**Compilation cache.** Importing ptauv does not touch JAX's cache settings. The ``ptauv`` command
calls :func:`enable_compilation_cache` (so a second invocation does not compile again); library
users may call it too.

Environment variables
---------------------
``PTAUV_CACHE_DIR``
    Directory of the persistent compilation cache used by :func:`enable_compilation_cache`
    (default ``~/.cache/ptauv/jax``). Set to an empty string to disable the cache.
``PTAUV_XLA_DEFAULTS``
    Set to ``1`` to keep XLA's default compiler flags in the ``ptauv`` command (see
    :func:`use_fast_compile_flags`).

**Compiler flags.** The ``ptauv`` command (and the test suite) call
:func:`use_fast_compile_flags` before anything is compiled: it adds to ``XLA_FLAGS`` (each
unless that flag is already there) ``--xla_cpu_use_fusion_emitters=false`` — XLA's older CPU
loop emitter compiles the closed loop about twice as fast (Case 1 cold compile 2.7 s instead of
5.2 s on the project's machine) at the same run speed and with the same results to the last
bits we measured — and ``--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=``
:data:`SMALL_LOOP_BYTES`: XLA's CPU runtime then compiles each such ``while`` loop (the RK4
stages, the steps between logs, the logging loop) into one kernel instead of running it as one
dispatched kernel per fusion (~200 per RK4 step), which made a single Case 1 run 2.5× faster
(11.0 → 4.4 µs per step) with η equal to 5.6e-17 m (``benchmarks/RESULTS.md``). Loops holding a
custom call (LAPACK's ``eigh`` behind the thruster allocator) are left as they are by XLA.
Importing ptauv as a library changes no XLA flag; call :func:`use_fast_compile_flags` before
JAX computes anything to get the command's speed.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax

from .pytrees import ensure_registered

ensure_registered()  # blocks defined before JAX, if another import hook resolved it

jax.config.update("jax_enable_x64", True)


def default_cache_dir() -> Path | None:
    """Return the persistent compilation cache directory, or ``None`` if disabled."""
    env = os.environ.get("PTAUV_CACHE_DIR")
    if env is not None:
        return Path(env) if env.strip() else None
    return Path.home() / ".cache" / "ptauv" / "jax"


def enable_compilation_cache(path: str | Path | None = None) -> Path | None:
    """Point JAX's persistent compilation cache at ``path`` (default: :func:`default_cache_dir`)
    and cache every compiled program (a closed loop compiles in about a second, under JAX's
    default minimum). Returns the directory in use, or ``None`` when caching is disabled."""
    target = Path(path) if path is not None else default_cache_dir()
    if target is None:
        return None
    try:
        target.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(target))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return target


SMALL_LOOP_BYTES = 100_000
"""``xla_cpu_small_while_loop_byte_threshold``: a loop whose body moves fewer bytes (XLA's cost
estimate, once per iteration) is compiled into one kernel (see the module docstring): a single
run's loops (the innermost of a batch of a few runs); batches of 32 runs and more, and most
gradient programs, keep one kernel per fusion (one kernel for them compiled in up to twice the
time, ``benchmarks/RESULTS.md``)."""

STUDY_LOOP_BYTES = 1_000_000_000
"""The threshold of the study commands (``ptauv sweep``, ``ptauv compare``) and of ``ptauv
worker``: every loop without a custom call becomes one kernel, a sweep chunk's too. The
example sweep (1,000 runs × 30 s, two workers, warm cache) took 29.6–31.3 s instead of
37.6–42.6 s, its first run (compiling) 52.2 instead of 53.7 s (``benchmarks/RESULTS.md``);
the tuner's and falsifier's gradient programs, which compile up to twice as long as one
kernel, keep :data:`SMALL_LOOP_BYTES`."""


def fast_compile_flags(study: bool = False) -> tuple[str, ...]:
    """The XLA flags :func:`use_fast_compile_flags` adds (``study``: the study commands')."""
    loop = STUDY_LOOP_BYTES if study else SMALL_LOOP_BYTES
    return ("--xla_cpu_use_fusion_emitters=false",
            f"--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold={loop}")


FAST_COMPILE_FLAGS = fast_compile_flags()
"""XLA flags :func:`use_fast_compile_flags` adds by default (see the module docstring)."""


def use_fast_compile_flags(study: bool = False) -> bool:
    """Add :func:`fast_compile_flags` to ``XLA_FLAGS`` for this process and the processes it
    starts (sweep workers); ``study=True``: the study commands' (:data:`STUDY_LOOP_BYTES`).
    A flag already in ``XLA_FLAGS`` is kept (so workers started from a process inherit its
    choice and compute as it does). Returns whether the flags apply: not when
    ``PTAUV_XLA_DEFAULTS=1``, and not when XLA has already started in this process (its flags
    are read once, at start)."""
    if os.environ.get("PTAUV_XLA_DEFAULTS", "").strip() == "1":
        return False
    try:
        from jax._src import xla_bridge

        if getattr(xla_bridge, "_backends", None):
            return False
    except ImportError:  # pragma: no cover - private module moved: be conservative
        return False
    current = os.environ.get("XLA_FLAGS", "")
    extra = [f for f in fast_compile_flags(study) if f.split("=")[0] not in current]
    if extra:
        os.environ["XLA_FLAGS"] = " ".join([current, *extra]).strip()
    return True


def pin_to_one_core(core: int | None = None) -> int | None:
    """Restrict this process (the calling thread and every thread started after it, such as
    XLA's CPU thread pool) to one CPU core; returns the core, or None where affinity is not
    supported or ``PTAUV_PIN=0``.

    Why: a single closed-loop run is ~150 tiny XLA kernels per RK4 step, which XLA's CPU runtime
    spreads over its thread pool; the cross-core hand-offs cost more than they gain (measured:
    ~10.4 µs per step on two cores, ~7.0 µs pinned to one; ``benchmarks/RESULTS.md``). The
    ``ptauv`` command pins ``run`` and ``reproduce`` and one LocalCluster sweep worker per core;
    the library never does it on its own. Call it before the first JAX computation.
    """
    if os.environ.get("PTAUV_PIN", "1").strip() == "0" or not hasattr(os, "sched_setaffinity"):
        return None
    try:
        cores = sorted(os.sched_getaffinity(0))
        target = cores[0] if core is None else cores[core % len(cores)]
        os.sched_setaffinity(0, {target})
    except OSError:
        return None
    return target


def assert_x64() -> None:
    """Raise if JAX is not in float64 mode (it must be enabled before any array is created)."""
    if not jax.config.read("jax_enable_x64"):
        raise RuntimeError(
            "ptauv requires jax_enable_x64=True; import ptauv before creating arrays")


# ---------------------------------------------------------------------------------------------
# the computing environment (distributed runs must match the client's)
# ---------------------------------------------------------------------------------------------
class EnvironmentMismatch(RuntimeError):
    """A worker whose environment would compute different results (the message says what
    differs and how to start a matching worker)."""


RESULT_KEYS = ("ptauv", "jax", "jaxlib", "XLA_FLAGS", "OPENBLAS_CORETYPE", "x64", "cpu_features",
               "run_axis_last")
"""The parts of :func:`environment` that change results (compared between client and workers)."""


def environment() -> dict[str, object]:
    """The environment this process computes in: ptauv, JAX and jaxlib versions, ``XLA_FLAGS``
    as this process set it (XLA reads it once, when its backend starts), ``OPENBLAS_CORETYPE``
    (the LAPACK kernels, :mod:`ptauv.blas_kernels`), float64 mode, whether batches are traced
    with the run axis last (``PTAUV_RUN_AXIS_LAST``, :mod:`ptauv.sim.run_axis`), the CPU
    features XLA's CPU compiler may target (as NumPy detects them) and the machine."""
    import platform

    import jaxlib

    from . import __version__

    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # pragma: no cover - NumPy < 2
        from numpy.core._multiarray_umath import __cpu_features__ as feats
    return {"ptauv": __version__, "jax": jax.__version__, "jaxlib": jaxlib.__version__,
            "XLA_FLAGS": " ".join(sorted(os.environ.get("XLA_FLAGS", "").split())),
            "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", ""),
            "x64": bool(jax.config.read("jax_enable_x64")),
            "run_axis_last": os.environ.get("PTAUV_RUN_AXIS_LAST", "1").strip() != "0",
            "cpu_features": sorted(k for k, v in feats.items() if v),
            "machine": platform.machine(), "host": platform.node()}


def check_environment(mine: dict[str, object], theirs: dict[str, object], who: str) -> None:
    """Raise :class:`EnvironmentMismatch` when ``theirs`` (computed by ``who``) differs from
    ``mine`` in anything that changes results (:data:`RESULT_KEYS`)."""
    diff = [k for k in RESULT_KEYS if mine.get(k) != theirs.get(k)]
    if not diff:
        return
    shown = "; ".join(f"{k}: {theirs.get(k)!r} there, {mine.get(k)!r} here" for k in diff)
    raise EnvironmentMismatch(
        f"{who} computes in another environment ({shown}); its results would not equal this "
        "process's in the last bits. Start workers with `ptauv worker SCHEDULER` (or `dask "
        "worker SCHEDULER --preload ptauv.dask_preload` with the same OPENBLAS_CORETYPE in its "
        "environment) with the same ptauv, JAX and jaxlib, on machines with the same CPU "
        "features (docs/sweeps.md)")
