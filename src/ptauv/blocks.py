"""Blocks: frozen, validated parameter containers that are also JAX pytrees — each parameter
defined once, on the block. A block is a frozen dataclass whose fields are declared with
:func:`param` (a number or a 5-vector in DOF order, with its default, units, description and
allowed range) or :func:`option` (a static choice that changes the computation, part of the
pytree structure).
Everything else derives from these declarations:

- validation of concrete values in ``__post_init__`` (a :class:`ParameterError` naming the
  field, the value and the allowed range), skipped when JAX rebuilds a block from tracers;
- the scenario-file schema (:mod:`ptauv.scenario` builds one pydantic model per block class
  from :func:`fields_of`), its validation and its error messages;
- the plain-dict / TOML form (:func:`to_plain`) that ``ptauv show`` prints.

Cross-field rules that a single range cannot express (e.g. an added mass below the rigid-body
mass) live in the block's ``_validate`` method, which runs after the per-field checks.

``pytree_block`` registers the class as a JAX pytree: parameters are leaves (so gains, initial
states and faults batch under :func:`jax.vmap`), options are static. ``config_block`` makes a
plain frozen, hashable dataclass (for static settings such as the integrator's).

**How studies may vary a parameter** is declared on it too, and the study commands derive their
inputs from these declarations (nothing in them lists a block's parameters):

- ``tune=True``: ``ptauv tune`` may tune it, kept inside its declared range by construction
  (:meth:`Param.tuning_map`: an interval gives a logistic map, a lower bound ``lo + exp(θ)``,
  an upper bound ``hi − exp(θ)``); ``tune=(lo, hi)`` narrows the interval tuning may use;
- ``sample=True``: a sweep's ``[sample.TABLE]`` may draw it (``{low, high}``, checked against
  the declared range), TABLE being the block's ``study_table``;
- ``search="smooth"`` or ``"step"``: ``ptauv falsify`` may search it (``"step"``: the run
  depends on it through a switch, e.g. a fault onset, so only derivative-free search moves it).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import numpy as np

from .frames import BODY_NAMES, DOF_NAMES
from .pytrees import register_dataclass, stack, to_plain, unstack

T = TypeVar("T")

__all__ = ["BODY_NAMES", "DOF_NAMES", "Option", "Param", "ParameterError", "check", "config_block",
           "fields_of", "option", "param", "pytree_block", "spec_of", "stack", "sub_block",
           "to_plain", "unstack"]



class ParameterError(ValueError):
    """An invalid parameter value. The message names the field, the value and the allowed range."""

    def __init__(self, field: str, value: Any, allowed: str, why: str = "") -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        self.why = why
        msg = f"{field} = {fmt_value(value)} is invalid: allowed {allowed}"
        if why:
            msg += f" ({why})"
        super().__init__(msg)


def fmt_value(value: Any) -> str:
    """A compact rendering of a scalar or array value for messages."""
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001  (any object: fall back to repr)
        return repr(value)
    if arr.dtype == object or arr.dtype.kind in "US":
        return repr(value)
    if arr.ndim == 0:
        return repr(arr.item())
    return np.array2string(arr, precision=6, separator=", ")


# ---------------------------------------------------------------------------------------------
# field declarations
# ---------------------------------------------------------------------------------------------
_OPS = {"gt": (">", np.greater), "ge": ("≥", np.greater_equal), "lt": ("<", np.less),
        "le": ("≤", np.less_equal)}


@dataclasses.dataclass(frozen=True)
class Param:
    """A numeric parameter: a scalar (``size=None``) or a vector of ``size`` values in DOF order.

    ``gt``/``ge``/``lt``/``le`` bound every element; ``units`` and ``doc`` describe it (units
    of a vector may be given per component as a tuple); ``why`` explains the range in messages.
    ``optional`` allows ``None`` (e.g. a sampling period that may be absent); ``matrix``: rows of
    values (files: a list of lists; a tuple-of-tuples default implies it)."""

    default: Any
    units: str | tuple[str, ...] = ""
    doc: str = ""
    size: int | None = None
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    why: str = ""
    optional: bool = False
    name: str = ""
    tune: bool | tuple[float, float] = False
    sample: bool = False
    search: str | None = None
    integer: bool = False
    dof: bool = False
    scalar_ok: bool = False
    matrix: bool = False

    def bounds(self) -> dict[str, float]:
        return {k: v for k in ("gt", "ge", "lt", "le") if (v := getattr(self, k)) is not None}

    def unit_text(self) -> str:
        if isinstance(self.units, tuple):
            return ", ".join(self.units)
        return self.units

    def allowed(self) -> str:
        """The allowed range in words, e.g. ``T_s > 0 s`` or ``0 ≤ k < 1``."""
        b = self.bounds()
        unit = "" if isinstance(self.units, tuple) or not self.units else f" {self.units}"
        lo = [(k, v) for k, v in b.items() if k in ("gt", "ge")]
        hi = [(k, v) for k, v in b.items() if k in ("lt", "le")]
        what = self.name
        if lo and hi:
            (lk, lv), (hk, hv) = lo[0], hi[0]
            lsym = "<" if lk == "gt" else "≤"
            return f"{_num(lv)} {lsym} {what} {_OPS[hk][0]} {_num(hv)}{unit}"
        if lo:
            k, v = lo[0]
            return f"{what} {_OPS[k][0]} {_num(v)}{unit}"
        if hi:
            k, v = hi[0]
            return f"{_OPS[k][0]} {_num(v)}{unit}"
        return f"a finite number{unit}" if not self.size else f"{self.size} finite numbers"

    def interval(self) -> tuple[float, float]:
        """(lowest, highest) allowed value (±inf where unbounded; open or closed alike)."""
        b = self.bounds()
        lo = b.get("gt", b.get("ge", -math.inf))
        hi = b.get("lt", b.get("le", math.inf))
        return float(lo), float(hi)

    def interval_text(self) -> str:
        """The allowed range in interval notation with units, e.g. ``[0, 1)`` or
        ``[0, ∞) s``."""
        b = self.bounds()
        lo, hi = self.interval()
        left = "[" if "ge" in b else "("
        right = "]" if "le" in b else ")"
        lo_s = _num(lo) if math.isfinite(lo) else "−∞"
        hi_s = _num(hi) if math.isfinite(hi) else "∞"
        unit = "" if isinstance(self.units, tuple) or not self.units else f" {self.units}"
        return f"{left}{lo_s}, {hi_s}{right}{unit}"

    def tuning_text(self) -> str:
        """The open interval a tuned value stays in (where :meth:`tuning_map` can start)."""
        lo, hi = self.tune if isinstance(self.tune, tuple) else self.interval()
        if math.isfinite(lo) and math.isfinite(hi):
            a, b = lo + UNIT_MARGIN * (hi - lo), hi - UNIT_MARGIN * (hi - lo)
            return f"({a:g}, {b:g})"
        return f"({_num(lo) if math.isfinite(lo) else '−∞'}, " \
               f"{_num(hi) if math.isfinite(hi) else '∞'})"

    def tuning_map(self) -> tuple[Callable[[Any], Any], Callable[[float], float]]:
        """(θ → value, value → θ) keeping a tuned value strictly inside the allowed range:
        an interval [a, b] (``tune=(a, b)`` or the declared range) maps through
        a + (b − a)·(10⁻³ + 0.998·σ(θ)); a lower bound only, a + exp(θ); an upper bound only,
        b − exp(θ); no bound, the identity. Works on JAX and NumPy values. The inverse raises
        ``ValueError`` outside the open interval (:meth:`tuning_text`)."""
        import jax

        lo, hi = self.tune if isinstance(self.tune, tuple) else self.interval()
        if math.isfinite(lo) and math.isfinite(hi):
            a, w = lo + UNIT_MARGIN * (hi - lo), (1.0 - 2 * UNIT_MARGIN) * (hi - lo)
            return (lambda th: a + w * jax.nn.sigmoid(th),
                    lambda x: math.log((x - a) / w / (1.0 - (x - a) / w)))
        if math.isfinite(lo):
            return (lambda th: (lo + jax.numpy.exp(th)) if lo else jax.numpy.exp(th),
                    lambda x: math.log(x - lo))
        if math.isfinite(hi):
            return lambda th: hi - jax.numpy.exp(th), lambda x: math.log(hi - x)
        return lambda th: th, float

    def check(self, value: Any) -> np.ndarray | None:
        """Convert a concrete value to float64 and check its shape, finiteness and range."""
        if value is None:
            if self.optional:
                return None
            raise ParameterError(self.name, value, self.allowed())
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ParameterError(self.name, value, "a real number" if self.size is None else
                                 f"{self.size} real numbers") from exc
        if self.dof:  # one value per DOF: the aggregate checks the length against its vehicle
            if arr.ndim == 0 and not self.scalar_ok:
                raise ParameterError(self.name, value, "one value per degree of freedom")
        elif self.size is not None and (arr.ndim == 0 or arr.shape[-1] != self.size):
            raise ParameterError(self.name, value, f"a vector of {self.size} values in DOF order "
                                 f"{list(DOF_NAMES)}" if self.size == 5 else
                                 f"a vector of {self.size} values")
        if not np.all(np.isfinite(arr)):
            raise ParameterError(self.name, value, "finite values (must be a finite number)")
        if self.integer and not np.all(arr == np.round(arr)):
            raise ParameterError(self.name, value, "an integer" + (f" ({self.allowed()})"
                                                                   if self.bounds() else ""))
        for key, bound in self.bounds().items():
            if not np.all(_OPS[key][1](arr, bound)):
                raise ParameterError(self.name, value, self.allowed(), self.why)
        return arr


UNIT_MARGIN = 1e-3
"""Tuned values stay this fraction of their interval away from its ends (:meth:`Param.
tuning_map`): strictly inside an open range even where the logistic rounds to 0 or 1."""


def _num(v: float) -> str:
    if v == math.pi / 2:
        return "π/2"
    return f"{v:g}"


@dataclasses.dataclass(frozen=True)
class Option:
    """A static choice (part of the pytree structure: a change recompiles).

    ``choices`` is a tuple of allowed strings, or a callable returning them (e.g. from a
    registry, so that plugins extend it), or ``None`` for a boolean flag.
    """

    default: Any
    choices: tuple[str, ...] | Callable[[], Sequence[str]] | None = None
    doc: str = ""
    name: str = ""

    def allowed_values(self) -> tuple[Any, ...]:
        if self.choices is None:
            return (True, False)
        c = self.choices() if callable(self.choices) else self.choices
        return tuple(c)

    def check(self, value: Any) -> Any:
        allowed = self.allowed_values()
        if self.choices is None:
            if not isinstance(value, bool):
                raise ParameterError(self.name, value, "true or false")
        elif value not in allowed:
            raise ParameterError(self.name, value, f"one of {list(allowed)}")
        return value


def param(default: Any, *, units: str | tuple[str, ...] = "", doc: str = "",
          size: int | None = None, gt: float | None = None, ge: float | None = None,
          lt: float | None = None, le: float | None = None, why: str = "",
          optional: bool = False, tune: bool | tuple[float, float] = False,
          sample: bool = False, search: str | None = None, integer: bool = False,
          dof: bool = False, scalar_ok: bool = False) -> Any:
    """Declare a numeric block parameter (a pytree leaf); see :class:`Param` and, for ``tune``,
    ``sample`` and ``search``, the module docstring. ``dof``: one value per degree of freedom
    of the scenario's vehicle (its length is checked against the vehicle by the aggregate;
    ``scalar_ok``: a single value for every DOF is accepted too)."""
    if size is None and isinstance(default, (tuple, list)):
        size = len(default)  # a dof parameter's default length: the paper vehicle's
    if search not in (None, "smooth", "step"):
        raise ValueError(f"param(search={search!r}): None, 'smooth' or 'step'")
    spec = Param(default=default, units=units, doc=doc, size=size, gt=gt, ge=ge, lt=lt, le=le,
                 why=why, optional=optional, tune=tune, sample=sample, search=search,
                 integer=integer, dof=dof, scalar_ok=scalar_ok)
    return dataclasses.field(default=default, metadata={"ptauv": spec})


def option(default: Any, *, choices: tuple[str, ...] | Callable[[], Sequence[str]] | None = None,
           doc: str = "") -> Any:
    """Declare a static option of a block (part of the pytree structure); see :class:`Option`."""
    spec = Option(default=default, choices=choices, doc=doc)
    return dataclasses.field(default=default, metadata={"ptauv": spec, "static": True})


def sub_block(default: Any = None, *, registered: tuple[str, str] | None = None) -> Any:
    """Declare a nested block (a table inside the block's table in files): ``default`` (a block,
    or ``None`` for an optional layer that is off), or ``registered=(kind, name)``: the block
    registered under that name with its defaults (:func:`ptauv.registry.default`), so the
    aggregate does not import it."""
    if registered is not None:
        from .registry import default as registered_default

        return dataclasses.field(default_factory=registered_default(*registered),
                                 metadata={"ptauv_block": True})
    return dataclasses.field(default=default, metadata={"ptauv_block": True})


def spec_of(f: dataclasses.Field) -> Param | Option | None:
    """The :class:`Param` or :class:`Option` of a dataclass field (with its name), if any."""
    spec = f.metadata.get("ptauv")
    if spec is None:
        return None
    return dataclasses.replace(spec, name=f.name)


def fields_of(cls: type) -> list[tuple[str, Param | Option | type]]:
    """The declared fields of a block class in order: (name, Param | Option | nested block
    class). Fields without a declaration are skipped."""
    out: list[tuple[str, Any]] = []
    for f in dataclasses.fields(cls):
        spec = spec_of(f)
        if spec is not None:
            out.append((f.name, spec))
        elif f.metadata.get("ptauv_block"):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            out.append((f.name, type(default)))
    return out


# ---------------------------------------------------------------------------------------------
# block decorators
# ---------------------------------------------------------------------------------------------
def is_concrete(value: Any) -> bool:
    """True for Python numbers, sequences of numbers and concrete (non-traced) arrays."""
    if isinstance(value, bool):
        return False
    if isinstance(value, (int, float, np.ndarray, np.number)):
        return True
    if isinstance(value, (list, tuple)):
        return all(is_concrete(v) for v in value)
    jax = sys.modules.get("jax")  # no JAX array exists before JAX is imported
    if jax is not None and isinstance(value, jax.Array):
        return not isinstance(value, jax.core.Tracer)
    return False


def _post_init(self: Any) -> None:
    concrete = True
    for f in dataclasses.fields(self):
        v = getattr(self, f.name)
        spec = spec_of(f)
        if isinstance(spec, Option):
            spec.check(v)
        elif isinstance(spec, Param):
            if v is None and spec.optional:
                continue
            if is_concrete(v):
                arr = spec.check(v)
                vector = spec.size is not None or (spec.dof and arr.ndim > 0)
                if getattr(self, "_ptauv_config", False):  # hashable: floats and tuples
                    if vector:
                        object.__setattr__(self, f.name, tuple(float(x) for x in arr))
                    elif isinstance(v, (int, np.integer)):
                        object.__setattr__(self, f.name, float(v))
                elif vector:  # vectors become float64 arrays
                    if not isinstance(v, np.ndarray) or v.dtype != np.float64:
                        object.__setattr__(self, f.name, arr)
                elif isinstance(v, (int, np.integer)):  # scalars stay Python floats / arrays
                    object.__setattr__(self, f.name, float(v))
            elif not getattr(v, "_ptauv_block", False):
                concrete = False  # traced: validated already on the concrete input
        elif v is None and f.metadata.get("ptauv_block"):
            continue  # an optional nested block that is absent (the layer is off)
        elif f.metadata.get("ptauv_blocks"):
            continue  # a tuple of nested blocks (each validated on its own)
        elif f.metadata.get("static"):
            continue  # static metadata (e.g. names): not a leaf, never traced
        elif not getattr(v, "_ptauv_block", False) and not is_concrete(v):
            concrete = False
    if concrete and hasattr(self, "_validate"):
        self._validate()


def pytree_block(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen, validated dataclass registered as a JAX pytree (parameters and
    nested blocks are children, options are static), when JAX is imported
    (:func:`ptauv.pytrees.register_dataclass`: importing a block module does not import JAX)."""
    cls.__post_init__ = _post_init  # type: ignore[attr-defined]
    cls._ptauv_block = True  # type: ignore[attr-defined]
    cls = dataclasses.dataclass(frozen=True)(cls)
    register_dataclass(cls)
    return cls


def config_block(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen, validated, hashable dataclass (static settings, not a pytree)."""
    cls.__post_init__ = _post_init  # type: ignore[attr-defined]
    cls._ptauv_block = True  # type: ignore[attr-defined]
    cls._ptauv_config = True  # type: ignore[attr-defined]
    return dataclasses.dataclass(frozen=True)(cls)


def check(field: str, value: Any, ok: Callable[[np.ndarray], Any], allowed: str,
          why: str = "") -> None:
    """Raise :class:`ParameterError` unless ``ok(value)`` holds for every element (for the
    cross-field rules of a block's ``_validate``)."""
    if not np.all(ok(np.asarray(value))):
        raise ParameterError(field, value, allowed, why)
