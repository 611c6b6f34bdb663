"""Scenario files: TOML, validated against a schema derived from the blocks, and the presets.

A scenario file has the top-level keys ``schema_version`` (1; absent means 1), ``name``,
``description``, ``base`` (a preset name or a path relative to the file whose values this file
overrides: tables merge key by key, and a table that names a different ``kind`` replaces the
base's table) and ``plugins`` (modules or ``.py`` files that register third-party blocks), and
the tables

=================  ===========================================================================
``[simulation]``   :class:`~ptauv.sim.SimConfig`
``[vehicle]``      :class:`~ptauv.model.VehicleParams`
``[actuator]``     :class:`~ptauv.model.ActuatorParams` with ``[actuator.fault]``
``[disturbance]``  a registered disturbance (``kind``)
``[reference]``    a registered reference (``kind``)
``[initial]``      ``eta0`` and ``nu0`` of :class:`~ptauv.sim.Scenario`
``[controller]``   a registered controller (``kind``)
``[observer]``     a registered observer (``kind``)
``[metrics]``      :class:`~ptauv.sim.metrics.MetricsConfig`
``[controller_model]``  optional: :class:`~ptauv.model.mismatch.ModelMismatch`, the
                   controller's and observer's model errors [%] (absent: the exact vehicle)
``[sensors]``      optional: :class:`~ptauv.model.sensors.SensorSet`, noisy sampled
                   measurements (absent: the true state)
``[current]``      optional: :class:`~ptauv.model.currents.OceanCurrent`, a constant or
                   Gauss–Markov current in NED (absent: still water)
``[thrusters]``    optional: a thruster layout, allocation weights and per-thruster faults
                   (docs/thrusters.md; absent: the paper's per-DOF actuator)
=================  ===========================================================================

Every key is optional; an empty file is ``Scenario()`` with ``SimConfig()``: the paper's Case 1.
The keys, defaults, ranges and error messages of each table come from its block's declarations
(:mod:`ptauv.blocks`), so a new field or range appears here without a second edit. Errors name the
field as written in the file (``controller.T_s``), the value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import re
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, create_model

from . import _toml, registry
from .blocks import Option, Param, ParameterError, fields_of, to_plain
from .model.actuators import ActuatorParams
from .model.mismatch import ModelMismatch
from .model.params import VehicleParams
from .sim.loop import Scenario, SimConfig
from .sim.metrics import MetricsConfig

SCHEMA_VERSION = 1
"""The scenario-file format version this ptauv writes and reads (files without it are 1)."""

TOP_KEYS = ("schema_version", "name", "description", "base", "plugins")
PLAIN_TABLES: dict[str, type] = {"simulation": SimConfig, "vehicle": VehicleParams,
                                 "actuator": ActuatorParams, "metrics": MetricsConfig}
REGISTRY_TABLES: tuple[str, ...] = ("disturbance", "reference", "controller", "observer")
OPTIONAL_TABLE = "controller_model"
"""A table whose absence means the layer is off (:class:`~ptauv.model.mismatch.ModelMismatch`)."""
SENSOR_TABLE = "sensors"
"""Optional: measurements (:class:`~ptauv.model.sensors.SensorSet`); absent: the controller
and observer see the true state."""
CURRENT_TABLE = "current"
"""Optional: the ocean current (:class:`~ptauv.model.currents.OceanCurrent`); absent: still
water."""
THRUSTER_TABLE = "thrusters"


def optional_blocks() -> dict[str, type]:
    """The optional layers that are plain blocks: table (= :class:`Scenario` field) → class.
    A table absent from a file leaves the field ``None``, and the compiled loop is the one
    without that layer. (``[thrusters]`` is optional too, but has its own table format.)"""
    from .model.currents import OceanCurrent
    from .model.sensors import SensorSet

    return {OPTIONAL_TABLE: ModelMismatch, CURRENT_TABLE: OceanCurrent, SENSOR_TABLE: SensorSet}
"""Optional: thruster allocation and per-thruster faults (:mod:`ptauv.layout_file`,
:class:`~ptauv.model.thrusters.ThrusterSystem`); absent: the paper's per-DOF actuator."""
INITIAL_FIELDS = ("eta0", "nu0")
NAME_PATTERN = r"^[A-Za-z0-9_.\-]+$"


class ScenarioError(ValueError):
    """A scenario file is invalid. The message lists each bad field (as written in the file),
    the value and what is allowed."""


def default_kind(table: str) -> str:
    """The kind a ``[table]`` without ``kind`` means: that of the default :class:`Scenario`."""
    return type(getattr(Scenario(), table)).kind


# ---------------------------------------------------------------------------------------------
# the schema, derived from the blocks
# ---------------------------------------------------------------------------------------------
class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _param_type(spec: Param) -> tuple[Any, Any]:
    desc = spec.doc + (f" [{spec.unit_text()}]" if spec.unit_text() else "")
    elem = Annotated[float, Field(allow_inf_nan=False, **spec.bounds())]
    if spec.size is None:
        typ: Any = Annotated[float, Field(allow_inf_nan=False, description=desc,
                                          **spec.bounds())]
        default = spec.default
    else:
        typ = Annotated[list[elem], Field(min_length=spec.size, max_length=spec.size,
                                          description=desc)]
        default = list(spec.default)
    if spec.optional:
        typ = typ | None
    return typ, default


def _option_type(spec: Option) -> tuple[Any, Any]:
    if spec.choices is None:  # TOML has booleans: "yes" or 1 is refused
        return Annotated[bool, Field(strict=True, description=spec.doc)], spec.default

    def check(v: str) -> str:
        allowed = spec.allowed_values()
        if v not in allowed:
            raise ValueError(f"allowed one of {list(allowed)}")
        return v

    return Annotated[str, AfterValidator(check), Field(description=spec.doc)], spec.default


@functools.cache
def block_model(cls: type, only: tuple[str, ...] | None = None) -> type[BaseModel]:
    """The pydantic model of a block's file table (cached per class); ``only`` restricts it to
    some fields (the ``[initial]`` table holds two fields of :class:`Scenario`)."""
    fields: dict[str, Any] = {}
    kind = getattr(cls, "kind", None)
    if isinstance(kind, str) and only is None:
        fields["kind"] = (Literal[kind], kind)
    for name, spec in fields_of(cls):
        if only is not None and name not in only:
            continue
        if isinstance(spec, Param):
            fields[name] = _param_type(spec)
        elif isinstance(spec, Option):
            fields[name] = _option_type(spec)
        elif name not in REGISTRY_TABLES:  # a nested block: its own table, its defaults
            sub = block_model(spec)
            fields[name] = (sub, Field(default_factory=sub))
    for name, spec in getattr(cls, "file_inputs", {}).items():
        fields[name] = _param_type(dataclasses.replace(spec, name=name))
    return create_model(f"{cls.__name__}Table", __base__=_Strict, **fields)  # type: ignore


def _specs(cls: type) -> dict[str, Param | Option]:
    out = {n: s for n, s in fields_of(cls) if isinstance(s, (Param, Option))}
    out.update({n: dataclasses.replace(s, name=n)
                for n, s in getattr(cls, "file_inputs", {}).items()})
    return out


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------
def _loc_text(prefix: tuple[str, ...], loc: tuple[Any, ...]) -> str:
    return ".".join(str(x) for x in prefix + tuple(loc))


def _pydantic_lines(exc: ValidationError, prefix: tuple[str, ...], cls: type | None) -> list[str]:
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        path = _loc_text(prefix, loc)
        if err["type"] == "extra_forbidden":
            table = _loc_text(prefix, loc[:-1]) or "the top level"
            lines.append(f"  {path}: unknown key in {table} (check the spelling; "
                         "`ptauv show` prints every key of a resolved scenario)")
            continue
        msg = err["msg"]
        if msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        extra = ""
        spec = None
        spec_cls = cls
        for part in loc:  # descend into nested blocks down to the field
            if spec_cls is None or not isinstance(part, str):
                break
            nested = dict(fields_of(spec_cls)).get(part)
            if isinstance(nested, type):
                spec_cls = nested
            else:
                spec = _specs(spec_cls).get(part)
                break
        if isinstance(spec, Param) and err["type"] in ("greater_than", "greater_than_equal",
                                                       "less_than", "less_than_equal"):
            extra = f" (allowed {spec.allowed()}" + (f"; {spec.why}" if spec.why else "") + ")"
        if err["type"] == "finite_number":
            msg = "must be a finite number"
        lines.append(f"  {path} = {err.get('input')!r}: {msg}{extra}")
    return lines


def _param_line(exc: ParameterError, prefix: str) -> str:
    field = exc.field
    msg = f"  {prefix}{field} = " + str(exc).split(" = ", 1)[1]
    return msg


class _Errors(list):
    def table(self, name: str, cls: type, data: Any,
              only: tuple[str, ...] | None = None) -> dict[str, Any] | None:
        """Validate one table against its block's model; returns the values or None."""
        if not isinstance(data, Mapping):
            self.append(f"  {name} = {data!r}: must be a table ([{name}])")
            return None
        try:
            return block_model(cls, only).model_validate(dict(data)).model_dump()
        except ValidationError as exc:
            self.extend(_pydantic_lines(exc, tuple(name.split(".")), cls))
            return None


def _build_block(errors: _Errors, where: str, cls: type, values: dict[str, Any]) -> Any:
    values = {k: v for k, v in values.items() if k != "kind"}
    nested = {n: s for n, s in fields_of(cls) if isinstance(s, type)}
    for n, sub in nested.items():
        if n in values and isinstance(values[n], dict):
            values[n] = _build_block(errors, f"{where}.{n}", sub, values[n])
            if values[n] is None:
                return None
    try:
        values = cls.apply_inputs(values) if hasattr(cls, "apply_inputs") else values
        return cls(**values)
    except ParameterError as exc:
        errors.append(_param_line(exc, where + "."))
        return None


@dataclasses.dataclass(frozen=True)
class ScenarioSpec:
    """A validated scenario file: its identification and the runtime objects it defines."""

    name: str
    description: str
    scenario: Scenario
    config: SimConfig
    metrics: MetricsConfig
    source: str = "<dict>"
    plugins: tuple[str, ...] = ()
    inputs: tuple[str, ...] = ()
    """The files this scenario was read from (the file, its ``base`` chain, plugin files;
    presets as ``preset:NAME``), for provenance."""

    def build(self) -> tuple[Scenario, SimConfig]:
        """(Scenario, SimConfig)."""
        return self.scenario, self.config

    @property
    def controller(self) -> Any:
        return self.scenario.controller

    @property
    def observer(self) -> Any:
        return self.scenario.observer

    def bound_s(self) -> float | None:
        """The controller's guaranteed settling bound [s], or None (no bound)."""
        return self.scenario.controller.bound()

    def to_dict(self) -> dict[str, Any]:
        """The fully resolved scenario as a file mapping (every key; the values that run)."""
        scn = self.scenario
        sim = {k: v for k, v in to_plain(self.config).items() if v is not None}
        out: dict[str, Any] = {"schema_version": SCHEMA_VERSION, "name": self.name,
                               "description": self.description}
        if self.plugins:
            out["plugins"] = list(self.plugins)
        out.update({
            "simulation": sim,
            "vehicle": to_plain(scn.vehicle),
            "actuator": to_plain(scn.actuator),
            "disturbance": to_plain(scn.disturbance),
            "reference": to_plain(scn.reference),
            "initial": {k: to_plain(getattr(scn, k)) for k in INITIAL_FIELDS},
            "controller": to_plain(scn.controller),
            "observer": to_plain(scn.observer),
            "metrics": to_plain(self.metrics),
        })
        for table in optional_blocks():
            if getattr(scn, table) is not None:
                out[table] = to_plain(getattr(scn, table))
        if scn.thrusters is not None:
            from .layout_file import thrusters_table

            out[THRUSTER_TABLE] = thrusters_table(scn.thrusters)
        return out

    def to_toml(self) -> str:
        """The fully resolved scenario as TOML (``ptauv show``): loading it gives this spec."""
        return _toml.dumps(self.to_dict())

    def with_config(self, **changes: Any) -> ScenarioSpec:
        """A copy with :class:`SimConfig` fields replaced (checked by SimConfig)."""
        return dataclasses.replace(self, config=dataclasses.replace(self.config, **changes))

    def with_overrides(self, what: str, **simulation: Any) -> ScenarioSpec:
        """A copy with ``[simulation]`` values overridden (e.g. ``--t-final``), validated exactly
        as the same values in the file, with the same messages (``what`` names the override in
        the message)."""
        data = merge(self.to_dict(), {"simulation": simulation})
        spec = validate(data, f"{self.source} with {what}", self.plugins)
        return dataclasses.replace(spec, inputs=self.inputs)


def validate(data: Mapping[str, Any], source: str = "<dict>",
             plugins: tuple[str, ...] = ()) -> ScenarioSpec:
    """Validate a resolved scenario mapping (``base`` already merged, plugins loaded)."""
    errors = _Errors()
    for key in data:
        if key not in TOP_KEYS and key not in PLAIN_TABLES and key not in REGISTRY_TABLES \
                and key not in ("initial", THRUSTER_TABLE, *optional_blocks()):
            errors.append(f"  {key}: unknown key in the top level (check the spelling; "
                          "`ptauv show` prints every key of a resolved scenario)")
    version = data.get("schema_version", 1)
    if not (isinstance(version, int) and not isinstance(version, bool)
            and 1 <= version <= SCHEMA_VERSION):
        errors.append(f"  schema_version = {version!r}: this ptauv reads scenario files of "
                      f"version 1 to {SCHEMA_VERSION}")
    name = data.get("name", "scenario")
    if not isinstance(name, str) or not re.match(NAME_PATTERN, name):
        errors.append(f"  name = {name!r}: letters, digits and _ . - only, at least one")
    description = data.get("description", "")
    if not isinstance(description, str):
        errors.append(f"  description = {description!r}: must be a string")
    built: dict[str, Any] = {}
    for table, cls in PLAIN_TABLES.items():
        values = errors.table(table, cls, data.get(table, {}))
        if values is not None:
            built[table] = _build_block(errors, table, cls, values)
    for table in REGISTRY_TABLES:
        raw = data.get(table, {})
        if not isinstance(raw, Mapping):
            errors.append(f"  {table} = {raw!r}: must be a table ([{table}])")
            continue
        kind = raw.get("kind", default_kind(table))
        try:
            cls = registry.get(table, kind)
        except (registry.RegistryError, TypeError):
            errors.append(f"  {table}.kind = {kind!r}: unknown {table}; registered: "
                          f"{', '.join(registry.names(table))}")
            continue
        values = errors.table(table, cls, raw)
        if values is not None:
            built[table] = _build_block(errors, table, cls, values)
    values = errors.table("initial", Scenario, data.get("initial", {}), INITIAL_FIELDS)
    layers: dict[str, Any] = {}  # absent tables: None (the loop without those layers)
    for table, cls in optional_blocks().items():
        layers[table] = None
        if table in data:
            v = errors.table(table, cls, data[table])
            if v is not None:
                layers[table] = _build_block(errors, table, cls, v)
    thrusters = None
    if THRUSTER_TABLE in data:  # absent: the per-DOF actuator (the loop without this layer)
        from .layout_file import thruster_system
        from .model.thrusters import ThrusterError

        try:
            thrusters = thruster_system(data[THRUSTER_TABLE])
        except ThrusterError as exc:
            errors.extend(str(exc).splitlines() if str(exc).startswith("  ")
                          else [f"  thrusters: {exc}"])
    if errors:
        raise ScenarioError(f"invalid scenario {source}:\n" + "\n".join(errors))
    if any(v is None for v in built.values()):  # pragma: no cover - errors were recorded
        raise ScenarioError(f"invalid scenario {source}")
    try:
        scn = Scenario(vehicle=built["vehicle"], actuator=built["actuator"],
                       disturbance=built["disturbance"], reference=built["reference"],
                       controller=built["controller"], observer=built["observer"],
                       eta0=values["eta0"], nu0=values["nu0"], thrusters=thrusters, **layers)
    except ParameterError as exc:
        prefix = "" if exc.field in (THRUSTER_TABLE, "actuator.fault", *optional_blocks()) \
            else "initial."
        raise ScenarioError(f"invalid scenario {source}:\n"
                            + _param_line(exc, prefix)) from None
    cfg = built["simulation"]
    if cfg.control_period is not None and scn.observer.oracle:
        raise ScenarioError(
            f"invalid scenario {source}:\n  simulation.control_period = {cfg.control_period!r}: "
            f"sampled control needs an implementable observer; observer.kind = "
            f"{scn.observer.kind!r} is an oracle (it needs the true lumped disturbance, which a "
            "vehicle does not have, so it has no discrete step()). Use observer kind = "
            "\"levant\", \"ptsmo\", \"ndo\" or \"none\", or remove control_period")
    theta0 = float(np.asarray(scn.eta0)[3])
    if abs(theta0) >= np.radians(cfg.pitch_limit_deg):
        raise ScenarioError(
            f"invalid scenario {source}:\n  initial.eta0[3] = {theta0!r} "
            f"({np.degrees(theta0):.1f}°): the initial pitch must be inside the pitch limit "
            f"|θ| < simulation.pitch_limit_deg = {cfg.pitch_limit_deg:g}° (the run would stop "
            "at once)")
    return ScenarioSpec(name=name, description=description, scenario=scn, config=cfg,
                        metrics=built["metrics"], source=source, plugins=tuple(plugins))


# ---------------------------------------------------------------------------------------------
# loading: presets, files, base inheritance, plugins
# ---------------------------------------------------------------------------------------------
def preset_names() -> list[str]:
    """Names of the presets shipped with ptauv."""
    files = resources.files("ptauv") / "presets"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def preset_text(name: str) -> str:
    """The TOML text of a shipped preset."""
    path = resources.files("ptauv") / "presets" / f"{name}.toml"
    if not path.is_file():
        raise ScenarioError(f"unknown preset '{name}'; available: {', '.join(preset_names())}")
    return path.read_text()


def read_toml(path: Path, what: str = "scenario") -> dict[str, Any]:
    """Read a TOML file; unreadable, non-UTF-8 or invalid TOML is a :class:`ScenarioError`
    naming the file."""
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte {exc.start}); {what} files "
                            "are TOML, which is UTF-8") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read ({exc.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` on top of ``base``: tables merge key by key unless ``over`` names another
    ``kind``, in which case its table replaces the base's."""
    out = copy.deepcopy(base)
    for key, val in over.items():
        if (isinstance(val, dict) and isinstance(out.get(key), dict)
                and val.get("kind", out[key].get("kind")) == out[key].get("kind")):
            out[key] = merge(out[key], val)
        else:
            out[key] = copy.deepcopy(val)
    return out


def resolve(data: dict[str, Any], where: Path | None, seen: tuple[str, ...] = ()
            ) -> tuple[dict[str, Any], list[str], list[str]]:
    """Merge ``base`` chains; returns the merged mapping, the plugins of the whole chain
    (resolved to absolute paths for files) and the input files read (``preset:NAME`` for
    presets), for provenance."""
    data = copy.deepcopy(data)
    thr = data.get(THRUSTER_TABLE)
    if isinstance(thr, dict) and isinstance(thr.get("layout"), str) and where is not None:
        cand = where / thr["layout"]  # a layout file relative to the file that names it
        if not Path(thr["layout"]).is_absolute() and cand.is_file():
            data[THRUSTER_TABLE] = {**thr, "layout": str(cand)}
    plugins = data.pop("plugins", [])
    if not (isinstance(plugins, list) and all(isinstance(p, str) for p in plugins)):
        raise ScenarioError(f"plugins = {plugins!r}: a list of module names or .py paths")
    try:
        plugins = registry.load_plugins(plugins, where)
    except registry.RegistryError as exc:
        raise ScenarioError(str(exc)) from None
    base = data.pop("base", None)
    files = [p for p in plugins if p.endswith(".py")]
    if base is None:
        return data, plugins, files
    if not isinstance(base, str):
        raise ScenarioError(f"base = {base!r} is invalid: allowed a preset name or a file path")
    if base in seen:
        raise ScenarioError(f"base = '{base}' forms a cycle: {' -> '.join(seen + (base,))}")
    cand = (where / base) if where is not None else Path(base)
    if base in preset_names():
        parent = tomllib.loads(preset_text(base))
        parent_dir = None
        files.append(f"preset:{base}")
    elif cand.is_file():
        parent = read_toml(cand)
        parent_dir = cand.parent
        files.append(str(cand))
    else:
        raise ScenarioError(f"base = '{base}' is neither a preset ({', '.join(preset_names())}) "
                            f"nor a file")
    parent, parent_plugins, parent_files = resolve(parent, parent_dir, seen + (base,))
    return (merge(parent, data), parent_plugins + [p for p in plugins if p not in parent_plugins],
            files + [f for f in parent_files if f not in files])


def parse_scenario(data: Mapping[str, Any], source: str = "<dict>",
                   where: Path | None = None, inputs: tuple[str, ...] = ()) -> ScenarioSpec:
    """Validate a scenario mapping (resolving ``base`` and loading ``plugins`` first);
    ``inputs`` are the files it was read from (for provenance)."""
    merged, plugins, files = resolve(dict(data), where)
    spec = validate(merged, source, tuple(plugins))
    return dataclasses.replace(spec, inputs=tuple(dict.fromkeys(list(inputs) + files)))


def load_scenario(spec: str | Path) -> ScenarioSpec:
    """Load a scenario from a preset name or a TOML file path."""
    spec_s = str(spec)
    if spec_s in preset_names():
        return parse_scenario(tomllib.loads(preset_text(spec_s)), f"preset '{spec_s}'",
                              inputs=(f"preset:{spec_s}",))
    path = Path(spec)
    if path.is_dir():
        raise ScenarioError(f"'{spec_s}' is a directory, not a scenario file")
    if not path.is_file():
        raise ScenarioError(f"no scenario file or preset named '{spec_s}'; presets: "
                            f"{', '.join(preset_names())}")
    return parse_scenario(read_toml(path), str(path), path.parent, inputs=(str(path),))
