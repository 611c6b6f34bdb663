"""What the study files (sweep, compare, falsify, tune) share: one header schema, the reading of
the file and its plugins, the base scenario, error messages naming the field, and the tables of
ranges a study may give the blocks' parameters — derived from the parameters' declarations
(``sample=True``, ``search=…`` on :func:`ptauv.blocks.param`; :func:`ptauv.sim.scenario.
study_tables`), not listed here.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, Field, ValidationError, create_model, model_validator

from . import registry
from .blocks import Param
from .scenario import (
    NAME_PATTERN,
    SCHEMA_VERSION,
    ScenarioError,
    ScenarioSpec,
    parse_scenario,
    preset_names,
    preset_text,
    read_toml,
)
from .schema import Strict
from .sim.scenario import Scenario, study_tables

Fin = Annotated[float, Field(allow_inf_nan=False)]
Precision = Literal["float64", "float32"]
"""The loop's floating-point types (:mod:`ptauv.sim.precision`)."""


def precision_field() -> Any:
    """The ``precision`` key of the study files that may run the float32 loop (sweep,
    compare): absent = the base scenario's ``[simulation] precision``."""
    return Field(None, description="the loop's floating-point type, overriding the base "
                 "scenario's [simulation] precision (float32: docs/precision.md)")


def gradient_precision_error(cfg: Any, tool: str) -> str | None:
    """The error line of a gradient tool (``tool``: "tuner", "falsifier") whose base asks for
    the float32 loop, which it does not run (it differentiates the float64 loop)."""
    if cfg.precision != "float32":
        return None
    return (f"  base: [simulation] precision = 'float32': the {tool} differentiates through the "
            "loop, which it runs in float64 only (sweep and compare run float32)")


class StudyHeader(Strict):
    """The keys every study file has (``log_interval``'s default differs by command)."""

    schema_version: int = Field(1, ge=1, le=SCHEMA_VERSION)
    name: str = Field("study", min_length=1, pattern=NAME_PATTERN)
    description: str = ""
    plugins: list[str] = []
    seed: int = Field(0, ge=0)
    t_final: float | None = Field(None, gt=0, le=1e6, allow_inf_nan=False,
                                  description="override the base horizon [s]")
    log_interval: float = Field(0.05, gt=0, allow_inf_nan=False,
                                description="metrics/trajectory sampling [s]")


class BasedStudy(StudyHeader):
    """A study around one base scenario (sweep, falsify, tune)."""

    base: str = Field(description="the base scenario: a preset name or a scenario file")


def missing_base(what: str) -> dict[str, str]:
    """The message for a study file without its required ``base``."""
    return {"base": f"required: a {what} works around a base scenario; name a preset "
                    "(`ptauv scenarios`) or a scenario file"}


def format_errors(exc: ValidationError, source: str, what: str = "sweep", prefix: str = "",
                  missing: dict[str, str] | None = None) -> str:
    """One line per error: the field's dotted path (under ``prefix``), the value given and what
    is allowed; ``missing`` explains required keys."""
    missing = missing_base(what) if missing is None else missing
    lines = [f"invalid {what} {source}:"]
    for err in exc.errors():
        parts = ([prefix] if prefix else []) + [str(x) for x in err["loc"]]
        loc = ".".join(parts)
        if err["type"] == "extra_forbidden":
            table = ".".join(parts[:-1]) or "the top level"
            lines.append(f"  {loc}: unknown key in {table} (check the spelling)")
            continue
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "missing" and loc in missing:
            msg = missing[loc]
        lines.append(f"  {loc} = {err.get('input')!r}: {msg}")
    return "\n".join(lines)


def read_spec_file(path: str | Path, what: str, error: type[Exception]) -> dict[str, Any]:
    """The TOML of a study file ``path``: ``error`` (naming the file) when it is missing or not
    valid TOML."""
    path = Path(path)
    if not path.is_file():
        raise error(f"no {what} file '{path}'")
    try:
        return read_toml(path, what)
    except ScenarioError as exc:
        raise error(str(exc)) from None


def load_file_plugins(raw: dict[str, Any], where: Path | None, error: type[Exception]) -> Any:
    """Load a study file's ``plugins`` before its schema is checked (a malformed list is left
    for the schema to report); a plugin that fails raises ``error``."""
    plugins = raw.get("plugins", [])
    if isinstance(plugins, list) and all(isinstance(p, str) for p in plugins):
        try:
            plugins = registry.load_plugins(plugins, where)
        except registry.RegistryError as exc:
            raise error(str(exc)) from None
    return plugins


def load_base(ref: str, where: Path | None, error: type[Exception]) -> ScenarioSpec:
    """The study's base scenario (a preset, or a file relative to the study file)."""
    import tomllib

    try:
        if ref in preset_names():
            return parse_scenario(tomllib.loads(preset_text(ref)), f"base '{ref}'",
                                  inputs=(f"preset:{ref}",))
        path = (where / ref) if where is not None else Path(ref)
        if not path.is_file():
            raise error(f"base = '{ref}' is neither a preset ({', '.join(preset_names())}) "
                        "nor a file")
        return parse_scenario(read_toml(path), f"base '{ref}'", path.parent,
                              inputs=(str(path),))
    except ScenarioError as exc:
        raise error(str(exc)) from None


def with_horizon(base: ScenarioSpec, spec: StudyHeader, source: str, what: str,
                 error: type[Exception]) -> ScenarioSpec:
    """The base with the study's ``log_interval`` (and ``t_final``), checked as the scenario
    checks them."""
    changes: dict[str, Any] = {"log_interval": spec.log_interval}
    if spec.t_final is not None:
        changes["t_final"] = spec.t_final
    if getattr(spec, "precision", None) is not None:
        changes["precision"] = spec.precision
    try:
        return base.with_config(**changes)
    except ValueError as exc:
        hint = (" (the log interval must be a whole number of steps dividing the horizon)"
                if "log_interval" in str(exc) or "whole multiple" in str(exc) else "")
        raise error(f"invalid {what} {source}:\n  {exc}{hint}") from None


# ---------------------------------------------------------------------------------------------
# ranges a study gives the blocks' parameters
# ---------------------------------------------------------------------------------------------
def _in_range(spec: Param, verb: str) -> Any:
    """A validator: a ``{low, high}`` range lies within the parameter's declared range."""
    lo, hi = spec.interval()

    def check(u: Any) -> Any:
        if u is None:
            return u
        low = np.min(np.atleast_1d(u.low))
        high = np.max(np.atleast_1d(u.high))
        ok_lo = low > lo if "gt" in spec.bounds() else low >= lo
        ok_hi = high < hi if "lt" in spec.bounds() else high <= hi
        if not (ok_lo and ok_hi):
            why = f" ({spec.why})" if spec.why else ""
            raise ValueError(f"{spec.name} must be {verb} within {spec.interval_text()}{why}")
        return u
    return check


class UniformVec(Strict):
    """Independent ranges per component: low[i] ≤ x[i] ≤ high[i] (uniform draws in sweeps)."""

    low: list[Fin]
    high: list[Fin]

    @model_validator(mode="after")
    def _ordered(self) -> UniformVec:
        if len(self.low) != len(self.high):
            raise ValueError(f"low has {len(self.low)} values and high {len(self.high)}")
        for i, (lo, hi) in enumerate(zip(self.low, self.high)):
            if hi < lo:
                raise ValueError(f"high[{i}] = {hi} is below low[{i}] = {lo}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(np.asarray(self.low), np.asarray(self.high))


class UniformScalar(Strict):
    """A range low ≤ x ≤ high (a uniform draw in sweeps)."""

    low: Fin = 1.0
    high: Fin = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> UniformScalar:
        if self.high < self.low:
            raise ValueError(f"high = {self.high} is below low = {self.low}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


def _vec(n: int) -> Any:
    return Annotated[list[Fin], Field(min_length=n, max_length=n)]


def _range_model(name: str, size: int | None) -> type:
    """``{low, high}`` for a parameter of ``size`` components (None: a scalar)."""
    if size is None:
        return UniformScalar
    return _sized(name, size)


@functools.cache
def _sized(name: str, size: int) -> type:
    return create_model(f"Range{size}", __base__=UniformVec,
                        low=(_vec(size), [0.0] * size), high=(_vec(size), [0.0] * size))


@functools.cache
def _ranges_model(key: tuple[tuple[str, tuple[tuple[str, Param], ...]], ...], what: str,
                  extra: tuple[tuple[str, type], ...] = (), n_dof: int = 5) -> type:
    tables: dict[str, Any] = {n: (cls, Field(default_factory=cls)) for n, cls in extra}
    for table, params in key:
        fields = {n: (Annotated[_range_model(n, n_dof if s.dof else s.size) | None,
                                AfterValidator(_in_range(s, verb=what))], None)
                  for n, s in params}
        sub = create_model(f"{table.title()}Ranges", __base__=Strict, **fields)
        tables[table] = (sub, Field(default_factory=sub))
    return create_model(f"{what.title()}Section", __base__=Strict, **tables)


def ranges_model(scn: Scenario, what: str, extra: tuple[tuple[str, type], ...] = ()) -> type:
    """The pydantic model of a study's range tables for the scenario ``scn``: one table per
    block with parameters declared for the study (``what`` = ``"sample"`` or ``"search"``),
    each an optional ``{low, high}`` per parameter, checked against the declared range (a
    per-DOF parameter has one bound per DOF of the scenario's vehicle); ``extra``: tables the
    study adds (name, model class; its defaults when absent)."""
    key = tuple((t.table, t.params) for t in study_tables(scn, what) if t.table not in
                dict(extra))
    verb = "drawn" if what == "sample" else "searched"
    return _ranges_model(key, verb, extra, type(scn.vehicle).n_dof())
