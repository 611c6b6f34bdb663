"""A Dask ``--preload`` module that applies ptauv's settings in a worker process before JAX
starts, so its results equal the ``ptauv`` command's: ``dask worker SCHEDULER --preload
ptauv.dask_preload`` (what ``ptauv worker SCHEDULER`` runs)."""

from __future__ import annotations

from typing import Any

from .jax_config import use_fast_compile_flags

use_fast_compile_flags(study=True)  # (the study commands'; XLA reads them once, at its start)

import ptauv  # noqa: E402,F401  (float64 on, as in the client)


def dask_setup(worker: Any) -> None:
    """Dask's preload hook (nothing more to do: the settings above apply to the process)."""
