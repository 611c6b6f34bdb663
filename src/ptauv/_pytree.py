"""Frozen, validated parameter containers that are also JAX pytrees.

Every numeric field is a pytree leaf (so it can be batched with :func:`jax.vmap`); fields declared
with ``static_field()`` are part of the tree structure (a change recompiles). Validation runs in
``__post_init__`` on concrete values only: when JAX rebuilds a container from tracers during
tracing, checks are skipped (they already ran on the concrete input).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import jax
import numpy as np

T = TypeVar("T")

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "theta", "psi")
"""Degrees of freedom in ptauv's fixed order: surge/x, sway/y, heave/z, pitch/θ, yaw/ψ."""


class ParameterError(ValueError):
    """An invalid parameter value. The message names the field, the value and the allowed range."""

    def __init__(self, field: str, value: Any, allowed: str, why: str = "") -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        msg = f"{field} = {_fmt(value)} is invalid: allowed {allowed}"
        if why:
            msg += f" ({why})"
        super().__init__(msg)


def _fmt(value: Any) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(arr.item())
    return np.array2string(arr, precision=6, separator=", ")


def static_field(default: Any = dataclasses.MISSING, **kw: Any) -> Any:
    """A dataclass field that is static (part of the pytree structure, not a leaf)."""
    md = {"static": True}
    if default is dataclasses.MISSING:
        return dataclasses.field(metadata=md, **kw)
    return dataclasses.field(default=default, metadata=md, **kw)


def is_concrete(value: Any) -> bool:
    """True for Python numbers, sequences of numbers and concrete (non-traced) arrays."""
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float, np.ndarray, np.number)):
        return True
    if isinstance(value, (list, tuple)):
        return all(is_concrete(v) for v in value)
    if isinstance(value, jax.Array):
        return not isinstance(value, jax.core.Tracer)
    return False


def as_f64(value: Any, field: str, size: int | None = None) -> np.ndarray:
    """Convert a concrete value to float64, checking the trailing dimension and finiteness."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(field, value, "a real number" if size is None else
                             f"{size} real numbers") from exc
    if size is not None and (arr.ndim == 0 or arr.shape[-1] != size):
        raise ParameterError(field, value, f"a vector of {size} values in DOF order "
                             f"{list(DOF_NAMES[:size]) if size <= 5 else ''}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(field, value, "finite values")
    return arr


def check(field: str, value: np.ndarray, ok: Callable[[np.ndarray], Any], allowed: str,
          why: str = "") -> None:
    """Raise :class:`ParameterError` unless ``ok(value)`` holds for every element."""
    if not np.all(ok(value)):
        raise ParameterError(field, value, allowed, why)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass registered as a JAX pytree.

    Subclasses may define ``_validate(self)`` (called on concrete values) and ``_vector_fields``
    (a mapping of field name to expected trailing size, ``None`` for scalars) used to convert
    concrete inputs to float64 arrays.
    """

    def __post_init__(self: Any) -> None:
        spec = getattr(self, "_vector_fields", {})
        concrete = True
        for f in dataclasses.fields(self):
            if f.metadata.get("static"):
                continue
            v = getattr(self, f.name)
            if f.name in spec and is_concrete(v):
                object.__setattr__(self, f.name, as_f64(v, f.name, spec[f.name]))
            elif not is_concrete(v) and not getattr(v, "_ptauv_pytree", False):
                concrete = False  # traced: validated already on the concrete input
        if concrete and hasattr(self, "_validate"):
            self._validate()

    cls.__post_init__ = __post_init__  # type: ignore[attr-defined]
    cls._ptauv_pytree = True  # type: ignore[attr-defined]
    cls = dataclasses.dataclass(frozen=True)(cls)
    jax.tree_util.register_dataclass(cls)
    return cls


def replace(obj: T, **changes: Any) -> T:
    """Return a copy of a parameter container with fields replaced (re-validated)."""
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]


def to_plain(obj: Any) -> Any:
    """Convert a (nested) parameter container to plain Python types (for TOML/JSON)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        kind = getattr(type(obj), "kind", None) or getattr(type(obj), "name", None)
        if isinstance(kind, str) and not any(f.name == "kind" for f in dataclasses.fields(obj)):
            out["kind"] = kind
        for f in dataclasses.fields(obj):
            out[f.name] = to_plain(getattr(obj, f.name))
        return out
    if isinstance(obj, (np.ndarray, jax.Array)):
        arr = np.asarray(obj)
        return arr.item() if arr.ndim == 0 else arr.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, tuple):
        return [to_plain(v) for v in obj]
    return obj


def stack(items: Sequence[T]) -> T:
    """Stack identically-structured pytrees along a new leading (batch) axis."""
    if not items:
        raise ValueError("cannot stack an empty sequence")
    treedefs = {jax.tree_util.tree_structure(it) for it in items}
    if len(treedefs) != 1:
        raise ValueError(
            "all scenarios in a batch must share one structure (same controller, observer, "
            "reference and disturbance types and static options); got "
            f"{len(treedefs)} different structures")
    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *items)
