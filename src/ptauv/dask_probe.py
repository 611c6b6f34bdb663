"""Lazy answers to xarray's Dask questions: "is this a Dask array?", "which Dask scheduler?".

xarray asks ``isinstance(data, array_type("dask"))`` of every array it wraps, and the first time
it asks it imports ``dask.array`` to get the class: 0.7–1.5 s of every ``ptauv run`` on the
project's machine (``benchmarks/RESULTS.md``), for results that are NumPy arrays. ptauv never
builds Dask arrays. :func:`install` answers the question without the import: the class it gives
xarray is an instance check that is true exactly when ``dask.array`` is imported and the object
is one of its arrays. No object can be a Dask array before ``dask.array`` is imported, so every
answer is the one xarray would give.

Writing a NetCDF file, xarray asks which Dask scheduler is active (``get_dask_scheduler``), and
Dask's own answer imports ``distributed`` to look for a client: another 0.2–0.3 s. With
``distributed`` not imported no client can exist, and with no scheduler set in Dask's
configuration xarray's answer is ``"threaded"``; :func:`install` gives that answer without the
import and asks xarray's own function in every other case. The ``ptauv`` command installs both
(``setup_jax``); importing ptauv as a library does not.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any


class _LazyDaskArrayType(type):
    def __instancecheck__(cls, obj: Any) -> bool:
        mod = sys.modules.get("dask.array")
        return mod is not None and isinstance(obj, mod.Array)

    def __subclasscheck__(cls, sub: type) -> bool:
        mod = sys.modules.get("dask.array")
        return mod is not None and issubclass(sub, mod.Array)


class LazyDaskArray(metaclass=_LazyDaskArrayType):
    """``isinstance(x, LazyDaskArray)`` ≡ ``isinstance(x, dask.array.Array)``, without importing
    ``dask.array``."""


def _lazy_scheduler(original: Callable[..., str | None]) -> Callable[..., str | None]:
    def get_dask_scheduler(get: Any = None, collection: Any = None) -> str | None:
        if get is None and collection is None and "distributed" not in sys.modules:
            try:
                import dask
            except ImportError:  # no Dask: xarray's own answer (None)
                return original(get, collection)
            if not dask.config.get("scheduler", None) and not dask.config.get("get", None):
                return "threaded"  # xarray's answer when Dask names no scheduler (no client)
        return original(get, collection)

    get_dask_scheduler._ptauv_lazy = True  # type: ignore[attr-defined]
    return get_dask_scheduler


def _install_scheduler_probe() -> bool:
    try:
        from xarray.backends import locks, writers

        original = locks.get_dask_scheduler
        if getattr(original, "_ptauv_lazy", False) or writers.get_dask_scheduler is not original:
            return False  # installed already, or xarray's names moved: leave them
    except (ImportError, AttributeError):  # pragma: no cover - xarray changed
        return False
    lazy = _lazy_scheduler(original)
    locks.get_dask_scheduler = writers.get_dask_scheduler = lazy
    return True


def install() -> bool:
    """Give xarray :class:`LazyDaskArray` as Dask's array type, unless it has already looked the
    type up (or its private cache moved: then nothing changes), and the lazy scheduler probe
    (unless installed already or xarray's private names moved). Returns whether it installed
    the array type."""
    _install_scheduler_probe()
    try:
        import dask
        from packaging.version import Version
        from xarray.namedarray import pycompat

        cache = pycompat._cached_duck_array_modules
        if "dask" in cache:
            return False
        entry = object.__new__(pycompat.DuckArrayModule)
        entry.module, entry.version = dask, Version(dask.__version__)
        entry.type, entry.available = (LazyDaskArray,), True
    except (ImportError, AttributeError, TypeError):  # pragma: no cover - xarray changed
        return False
    cache["dask"] = entry
    return True
