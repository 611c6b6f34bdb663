"""Plain data of blocks and batches of them: the nested-dict form files and provenance use, and
stacking identically structured pytrees along a run axis (no block machinery here)."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")


def to_plain(obj: Any) -> Any:
    """Convert a (nested) block to plain Python types (for TOML/JSON). A registered block is
    tagged with its ``kind`` (the name it is registered under)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        kind = getattr(type(obj), "kind", None)
        if isinstance(kind, str):
            out["kind"] = kind
        for f in dataclasses.fields(obj):
            v = to_plain(getattr(obj, f.name))
            spec = f.metadata.get("ptauv")
            if getattr(spec, "integer", False) and isinstance(v, float):
                v = int(v)  # an integer parameter stored as float64 (it batches) reads as one
            out[f.name] = v
        return out
    jax = sys.modules.get("jax")  # no JAX array exists before JAX is imported
    if isinstance(obj, np.ndarray) or (jax is not None and isinstance(obj, jax.Array)):
        arr = np.asarray(obj)
        return arr.item() if arr.ndim == 0 else arr.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, tuple):
        return [to_plain(v) for v in obj]
    return obj


def stack(items: Sequence[T]) -> T:
    """Stack identically-structured pytrees along a new leading (batch) axis."""
    import jax

    if not items:
        raise ValueError("cannot stack an empty sequence")
    treedefs = {jax.tree_util.tree_structure(it) for it in items}
    if len(treedefs) != 1:
        raise ValueError(
            "all scenarios in a batch must share one structure (same controller, observer, "
            "reference and disturbance types and static options); got "
            f"{len(treedefs)} different structures")
    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *items)


def unstack(batched: T, n: int) -> list[T]:
    """The ``n`` single pytrees of a batched one (inverse of :func:`stack`)."""
    import jax

    return [jax.tree_util.tree_map(lambda a, i=i: np.asarray(a)[i], batched) for i in range(n)]
