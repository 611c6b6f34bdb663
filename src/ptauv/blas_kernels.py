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
FMA. The ``ptauv`` command calls it first thing (its Dask workers inherit it), and so does the
test suite, whose recorded trajectories then hold on every such machine. It changes nothing when
``OPENBLAS_CORETYPE`` is already set (the user's choice), on other CPUs, when NumPy or SciPy are
already imported (too late: the kernels are chosen), or with ``PTAUV_BLAS_DEFAULTS=1``. Importing
ptauv as a library never calls it. The value in effect is recorded in ``provenance.json``.
"""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

CORETYPE = "Haswell"
"""The OpenBLAS kernel set :func:`pin_blas_kernels` selects (AVX2 + FMA)."""


def cpu_flags(cpuinfo: str | Path = "/proc/cpuinfo") -> frozenset[str]:
    """The CPU's feature flags from Linux's ``/proc/cpuinfo`` (empty where it is not readable)."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:
        return frozenset()
    for line in text.splitlines():
        if line.startswith("flags"):
            return frozenset(line.partition(":")[2].split())
    return frozenset()


def pin_blas_kernels(flags: frozenset[str] | None = None) -> str | None:
    """Select OpenBLAS's AVX2 kernels for this process and those it starts (see the module
    docstring); ``flags``: the CPU's (default :func:`cpu_flags`). Returns the
    ``OPENBLAS_CORETYPE`` now in effect (the user's own when set), or ``None`` where nothing is
    pinned: ``PTAUV_BLAS_DEFAULTS=1``, not x86-64, no AVX2 or FMA, or NumPy / SciPy loaded."""
    if os.environ.get("PTAUV_BLAS_DEFAULTS", "").strip() == "1":
        return None
    if os.environ.get("OPENBLAS_CORETYPE"):
        return os.environ["OPENBLAS_CORETYPE"]
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    if not {"avx2", "fma"} <= (cpu_flags() if flags is None else flags):
        return None  # the Haswell kernels would not run here
    if "numpy" in sys.modules or "scipy" in sys.modules:
        return None  # OpenBLAS has chosen its kernels already
    os.environ["OPENBLAS_CORETYPE"] = CORETYPE
    return CORETYPE
