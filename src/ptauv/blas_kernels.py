"""One set of OpenBLAS kernels on every x86-64 CPU with AVX2, so results do not depend on the CPU.

JAX's CPU backend hands its LAPACK work (``jnp.linalg.eigh`` behind the thrust allocator's
pseudo-inverse, :func:`ptauv.model.allocation.allocate`) to the OpenBLAS that SciPy and NumPy
ship, and OpenBLAS picks its kernels for the CPU when it loads: on an AVX-512 CPU they round
differently, in the last bits, from the AVX2 kernels. The closed loop's sign-driven terms (the
predefined-time sliding-mode observer's) amplify that: the BlueROV2 Heavy presets' trajectories
moved by up to 4.9e-5 m in η and 0.49 N in τ_c within 10 s between an AVX-512 and an AVX2 AMD
EPYC (measured 2026-12-21; with the AVX2 kernels pinned on the AVX-512 machine every recorded
trajectory of the suite matched again, Case 1's η to 1e-10 m). The 5-DOF paper cases call no
LAPACK and are unaffected.

:func:`pin_blas_kernels` sets ``OPENBLAS_CORETYPE=Haswell`` — OpenBLAS's AVX2 + FMA kernels,
which it also uses on AMD Zen — before NumPy or SciPy load OpenBLAS, where the CPU has AVX2 and
FMA (read from Linux's ``/proc/cpuinfo``: elsewhere nothing is pinned). The ``ptauv`` command
calls it first thing (its Dask workers inherit it), and so does the test suite, whose recorded
trajectories then hold on every such machine. It changes nothing when ``OPENBLAS_CORETYPE`` is
already set (the user's choice), on other CPUs, when NumPy or SciPy are already imported (too
late: the kernels are chosen), or with ``PTAUV_BLAS_DEFAULTS=1``. Importing ptauv as a library
never calls it. The variable is recorded in ``provenance.json`` and is part of the environment a
sweep's workers must share (:func:`ptauv.jax_config.environment`); it names the kernels asked
for, which an OpenBLAS built for one CPU, or another BLAS, ignores, so ``provenance.json`` also
lists what each loaded OpenBLAS reports (:func:`loaded_cores`).
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

CORETYPE = "Haswell"
"""The OpenBLAS kernel set :func:`pin_blas_kernels` selects (AVX2 + FMA)."""


def cpu_flags(cpuinfo: str | Path = "/proc/cpuinfo") -> frozenset[str]:
    """The CPU's feature flags from Linux's ``/proc/cpuinfo`` (its first ``flags`` line; empty
    where the file is not readable, as off Linux)."""
    try:
        with open(cpuinfo) as f:
            for line in f:
                if line.startswith("flags"):
                    return frozenset(line.partition(":")[2].split())
    except OSError:
        pass
    return frozenset()


def _opted_out() -> bool:
    return os.environ.get("PTAUV_BLAS_DEFAULTS", "").strip() == "1"


def applies(flags: frozenset[str] | None = None) -> bool:
    """Whether :func:`pin_blas_kernels` pins here: not opted out (``PTAUV_BLAS_DEFAULTS=1``), no
    ``OPENBLAS_CORETYPE`` of the user's, an x86-64 CPU whose ``flags`` (default
    :func:`cpu_flags`: Linux only) include AVX2 and FMA."""
    if _opted_out() or os.environ.get("OPENBLAS_CORETYPE"):
        return False
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    return {"avx2", "fma"} <= (cpu_flags() if flags is None else flags)


def pin_blas_kernels(flags: frozenset[str] | None = None) -> str | None:
    """Select OpenBLAS's AVX2 kernels for this process and those it starts (see the module
    docstring) where :func:`applies`. Returns the ``OPENBLAS_CORETYPE`` now in effect (the
    user's own when set), or ``None`` where nothing is pinned: opted out, not x86-64 with AVX2
    and FMA (or not Linux), or NumPy / SciPy loaded already."""
    if _opted_out():
        return None
    if os.environ.get("OPENBLAS_CORETYPE"):
        return os.environ["OPENBLAS_CORETYPE"]  # the user's
    if not applies(flags):
        return None  # the Haswell kernels would not run here (or cannot be known to)
    if "numpy" in sys.modules or "scipy" in sys.modules:
        return None  # OpenBLAS has chosen its kernels already
    os.environ["OPENBLAS_CORETYPE"] = CORETYPE
    return CORETYPE


_CORENAME = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
             "openblas_get_corename64_", "openblas_get_corename")


def loaded_cores(maps: str | Path = "/proc/self/maps") -> dict[str, str]:
    """The kernel set each OpenBLAS loaded in this process reports (``openblas_get_corename``),
    by library file name — what ran, where ``OPENBLAS_CORETYPE`` only says what was asked for.
    Empty where none is loaded yet or it cannot be known (off Linux, another BLAS)."""
    import ctypes

    paths: set[str] = set()
    try:
        with open(maps) as f:
            for line in f:
                parts = line.split()
                if len(parts) >= 6 and "openblas" in parts[5].rsplit("/", 1)[-1].lower():
                    paths.add(parts[5])
    except OSError:
        return {}
    out: dict[str, str] = {}
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for sym in _CORENAME:
            fn = getattr(lib, sym, None)
            if fn is not None:
                fn.restype = ctypes.c_char_p
                name = fn()
                out[Path(path).name] = name.decode() if name else ""
                break
    return out
