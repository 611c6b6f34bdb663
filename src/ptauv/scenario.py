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
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from . import registry, toml_io
from .blocks import ParameterError, to_plain
from .layout_file import thruster_system, thrusters_table
from .model.actuators import ActuatorParams
from .model.thrusters import ThrusterError
from .preset_index import preset_names, preset_path
from .schema import REGISTRY_TABLES, Errors, build_block, param_line
from .sim.config import SimConfig
from .sim.metrics import MetricsConfig
from .sim.scenario import (
    LAYERS,
    Scenario,
    adapt_to_vehicle,
    check_length,
    check_run,
    fit_vector,
)

SCHEMA_VERSION = 1
"""The scenario-file format version this ptauv writes and reads (files without it are 1)."""

TOP_KEYS = ("schema_version", "name", "description", "base", "plugins")
PLAIN_TABLES: dict[str, type] = {"simulation": SimConfig, "actuator": ActuatorParams,
                                 "metrics": MetricsConfig}
INITIAL_FIELDS = ("eta0", "nu0")
NAME_PATTERN = r"^[A-Za-z0-9_.\-]+$"
LAYER_CODECS: dict[str, tuple[Any, Any]] = {"thrusters": (thruster_system, thrusters_table)}
"""Optional layers whose file table is not their block's fields: table → (parse the table into
the block, render the block as a table). The other layers of :data:`~ptauv.sim.scenario.LAYERS`
are read and written like every block."""


class ScenarioError(ValueError):
    """A scenario file is invalid. The message lists each bad field (as written in the file),
    the value and what is allowed."""


def default_kind(table: str) -> str:
    """The kind a ``[table]`` without ``kind`` means: that of the default :class:`Scenario`."""
    return type(getattr(Scenario(), table)).kind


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
        for table in LAYERS:
            layer = getattr(scn, table)
            if layer is not None:
                render = LAYER_CODECS.get(table, (None, None))[1]
                out[table] = (render(layer) if render else
                              layer.to_file() if hasattr(layer, "to_file") else to_plain(layer))
        return out

    def to_toml(self) -> str:
        """The fully resolved scenario as TOML (``ptauv show``): loading it gives this spec."""
        return toml_io.dumps(self.to_dict())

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
    errors = Errors()
    for key in data:
        if key not in TOP_KEYS and key not in PLAIN_TABLES and key not in REGISTRY_TABLES \
                and key not in ("initial", *LAYERS):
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
            built[table] = build_block(errors, table, cls, values)
    for table in REGISTRY_TABLES:
        raw = data.get(table, {})
        if not isinstance(raw, Mapping):
            errors.append(f"  {table} = {raw!r}: must be a table ([{table}])")
            continue
        kind = raw.get("kind", default_kind(table))
        try:
            cls = registry.get(table, kind)
        except registry.RegistryError:
            errors.append(f"  {table}.kind = {kind!r}: unknown {table}; registered: "
                          f"{', '.join(registry.names(table))}")
            continue
        values = errors.table(table, cls, raw)
        if values is not None:
            built[table] = build_block(errors, table, cls, values)
    values = errors.table("initial", Scenario, data.get("initial", {}), INITIAL_FIELDS)
    layers: dict[str, Any] = {}  # absent tables: None (the loop without those layers)
    for table, cls in LAYERS.items():
        layers[table] = None
        if table not in data:
            continue
        if table in LAYER_CODECS:
            veh = built.get("vehicle")
            if veh is None:  # the vehicle's own error is the cause: a layer's would mislead
                continue
            try:
                layers[table] = LAYER_CODECS[table][0](data[table], n_dof=type(veh).n_dof())
            except ThrusterError as exc:
                errors.extend(str(exc).splitlines() if str(exc).startswith("  ")
                              else [f"  {table}: {exc}"])
            continue
        v = errors.table(table, cls, data[table])
        if v is not None:
            layers[table] = build_block(errors, table, cls, v)
    if errors:
        raise ScenarioError(f"invalid scenario {source}:\n" + "\n".join(errors))
    if any(v is None for v in built.values()):  # pragma: no cover - errors were recorded
        raise ScenarioError(f"invalid scenario {source}")
    vehicle = built["vehicle"]
    n = type(vehicle).n_dof()
    fit = lambda b: adapt_to_vehicle(b, n) if b is not None else None  # noqa: E731
    metrics = built["metrics"]
    if "tol" not in (data.get("metrics") or {}) and len(metrics.tol) != n:
        metrics = MetricsConfig(tol=type(vehicle).default_tolerance())
    try:
        scn = Scenario(vehicle=vehicle, actuator=fit(built["actuator"]),
                       disturbance=fit(built["disturbance"]), reference=fit(built["reference"]),
                       controller=fit(built["controller"]), observer=fit(built["observer"]),
                       eta0=values["eta0"], nu0=fit_vector(values["nu0"], n),
                       **{k: fit(v) for k, v in layers.items()})
        cfg = built["simulation"]
        check_run(scn, cfg)
        check_length("metrics.tol", metrics.tol, vehicle)
    except ParameterError as exc:
        prefix = "initial." if exc.field.split("[")[0] in ("eta0", "nu0") else ""
        raise ScenarioError(f"invalid scenario {source}:\n" + param_line(exc, prefix)) from None
    if not description:  # say what runs (a base's description describes the base's blocks)
        description = scn.label()
    return ScenarioSpec(name=name, description=description, scenario=scn, config=cfg,
                        metrics=metrics, source=source, plugins=tuple(plugins))


# ---------------------------------------------------------------------------------------------
# loading: presets, files, base inheritance, plugins
# ---------------------------------------------------------------------------------------------
def preset_text(name: str) -> str:
    """The TOML text of a shipped preset."""
    path = preset_path(name)
    if not path.is_file():
        raise ScenarioError(f"unknown preset '{name}'; available: {', '.join(preset_names())}")
    return path.read_text()


def read_toml(path: Path, what: str = "scenario") -> dict[str, Any]:
    """Read a TOML file; unreadable, non-UTF-8 or invalid TOML is a :class:`ScenarioError`
    naming the file."""
    return toml_io.read_toml(path, what, ScenarioError)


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


def resolve(data: dict[str, Any], where: Path | None, seen: tuple[str, ...] = (),
            source: str = "<dict>") -> tuple[dict[str, Any], list[str], list[str]]:
    """Merge ``base`` chains; returns the merged mapping, the plugins of the whole chain
    (resolved to absolute paths for files) and the input files read (``preset:NAME`` for
    presets), for provenance. ``source`` names ``data``'s file in a refusal (each file of the
    chain is named for its own ``base`` and ``plugins``)."""
    def refuse(line: str) -> ScenarioError:
        return ScenarioError(f"invalid scenario {source}:\n  {line}")

    data = copy.deepcopy(data)
    thr = data.get("thrusters")
    if isinstance(thr, dict) and isinstance(thr.get("layout"), str) and where is not None:
        cand = where / thr["layout"]  # a layout file relative to the file that names it
        if not Path(thr["layout"]).is_absolute() and cand.is_file():
            data["thrusters"] = {**thr, "layout": str(cand)}
    plugins = data.pop("plugins", [])
    if not (isinstance(plugins, list) and all(isinstance(p, str) for p in plugins)):
        raise refuse(f"plugins = {plugins!r}: a list of module names or .py paths")
    try:
        plugins = registry.load_plugins(plugins, where)
    except registry.RegistryError as exc:
        raise ScenarioError(str(exc)) from None
    base = data.pop("base", None)
    own_description = "description" in data
    files = [p for p in plugins if p.endswith(".py")]
    if base is None:
        return data, plugins, files
    if not isinstance(base, str):
        raise refuse(f"base = {base!r}: allowed a preset name or a file path")
    if base in seen:
        raise refuse(f"base = '{base}' forms a cycle: {' -> '.join(seen + (base,))}")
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
        raise refuse(f"base = '{base}' is neither a preset ({', '.join(preset_names())}) "
                     "nor a file")
    parent, parent_plugins, parent_files = resolve(
        parent, parent_dir, seen + (base,), f"preset '{base}'" if parent_dir is None
        else str(cand))
    merged = merge(parent, data)
    changes = set(data) - {"name", "schema_version", "simulation", "metrics"}
    if not own_description and changes:  # it describes the base, not this file's changes
        merged.pop("description", None)
    return (merged, parent_plugins + [p for p in plugins if p not in parent_plugins],
            files + [f for f in parent_files if f not in files])


def parse_scenario(data: Mapping[str, Any], source: str = "<dict>",
                   where: Path | None = None, inputs: tuple[str, ...] = (),
                   allow_plugins: bool | Sequence[str] = False) -> ScenarioSpec:
    """Validate a scenario mapping (resolving ``base`` and loading ``plugins`` first);
    ``inputs`` are the files it was read from (for provenance). ``allow_plugins``: consent to
    importing the plugins the mapping (or its base chain) names — ``True``, or the paths of the
    allowed files (:func:`ptauv.registry.allow_plugins`); without it they are refused."""
    with registry.allow_plugins(allow_plugins):
        merged, plugins, files = resolve(dict(data), where, source=source)
    spec = validate(merged, source, tuple(plugins))
    return dataclasses.replace(spec, inputs=tuple(dict.fromkeys(list(inputs) + files)))


def load_scenario(spec: str | Path, allow_plugins: bool | Sequence[str] = False
                  ) -> ScenarioSpec:
    """Load a scenario from a preset name or a TOML file path; ``allow_plugins`` as in
    :func:`parse_scenario` (a file's ``plugins`` run code: they need consent)."""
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
    return parse_scenario(read_toml(path), str(path), path.parent, inputs=(str(path),),
                          allow_plugins=allow_plugins)
