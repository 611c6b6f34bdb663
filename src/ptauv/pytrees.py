"""Plain data of blocks and batches of them: the nested-dict form files and provenance use,
stacking identically structured pytrees along a run axis, and the pytree registration that
waits for JAX's import (no block machinery here; this module does not import JAX)."""

from __future__ import annotations

import dataclasses
import importlib.abc
import importlib.util
import sys
import threading
from collections.abc import Sequence
from typing import Any, TypeVar

import numpy as np

T = TypeVar("T")

_PENDING: list[type] = []
"""Block classes defined before JAX was imported, registered as pytrees once it is."""
_LOCK = threading.RLock()


def _register_pending() -> None:
    """Register every pending block class (JAX must be importable; idempotent)."""
    if not _PENDING:
        return
    import jax

    with _LOCK:
        while _PENDING:
            jax.tree_util.register_dataclass(_PENDING.pop(0))


def ensure_registered() -> None:
    """Register the block classes still pending, if JAX is imported. Called where ptauv's own
    code meets JAX (the simulation entry, :func:`stack`, :mod:`ptauv.jax_config`), so a block
    reaches JAX registered even if another import hook resolved ``jax`` before ours."""
    if _PENDING and "jax" in sys.modules:
        _register_pending()


class _RegisterOnJaxImport(importlib.abc.MetaPathFinder):
    """One-shot import hook: when ``jax`` is imported (by anyone), the pending block classes are
    registered as pytrees as soon as its module has run, before the import statement returns.
    So a JAX-free command (``ptauv thrusters``) can define blocks without importing JAX (~1–3 s),
    and no block can reach JAX unregistered."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if fullname != "jax":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec("jax")
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec  # pragma: no cover - no JAX installed (it is a dependency)
        run = spec.loader.exec_module

        def exec_module(module: Any) -> None:
            run(module)
            _register_pending()

        spec.loader.exec_module = exec_module  # type: ignore[method-assign]
        return spec


_HOOK = _RegisterOnJaxImport()


def register_dataclass(cls: type) -> None:
    """Register the dataclass ``cls`` as a JAX pytree (``jax.tree_util.register_dataclass``): at
    once when JAX is imported, otherwise the moment it is (:class:`_RegisterOnJaxImport`)."""
    with _LOCK:  # (another thread may be importing JAX)
        if "jax" in sys.modules:
            _register_pending()  # (empty unless JAX arrived through a path the hook missed)
            import jax

            jax.tree_util.register_dataclass(cls)
        else:
            _PENDING.append(cls)
            if _HOOK not in sys.meta_path:
                sys.meta_path.insert(0, _HOOK)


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

    ensure_registered()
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
