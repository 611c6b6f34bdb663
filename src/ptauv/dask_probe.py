"""A lazy answer to xarray's "is this a Dask array?".

xarray asks ``isinstance(data, array_type("dask"))`` of every array it wraps, and the first time
it asks it imports ``dask.array`` to get the class: 0.7–1.5 s of every ``ptauv run`` on the
project's machine (``benchmarks/RESULTS.md``), for results that are NumPy arrays. ptauv never
builds Dask arrays. :func:`install` answers the question without the import: the class it gives
xarray is an instance check that is true exactly when ``dask.array`` is imported and the object
is one of its arrays. No object can be a Dask array before ``dask.array`` is imported, so every
answer is the one xarray would give. The ``ptauv`` command installs it (``setup_jax``);
importing ptauv as a library does not.
"""

from __future__ import annotations

import sys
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


def install() -> bool:
    """Give xarray :class:`LazyDaskArray` as Dask's array type, unless it has already looked the
    type up (or its private cache moved: then nothing changes). Returns whether it did."""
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
