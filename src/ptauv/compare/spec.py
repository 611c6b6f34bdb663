"""The compare file: controllers × scenarios, each scenario optionally a Monte Carlo sample.

A compare file (TOML) has ``schema_version`` (1), ``name``, ``description``, ``plugins``,
``seed``, ``chunk_size``, optional ``t_final`` and ``log_interval`` (the metrics grid, default
0.01 s) applied to every scenario, a ``[common]`` table of scenario tables applied to every
scenario before its own, and two tables of named entries:

``[controllers.LABEL]``
    ``from = "PRESET or FILE"`` takes the ``[controller]`` table of that scenario (other keys
    override its values; a different ``kind`` replaces it), or an inline ``[controller]`` table
    with its ``kind``. Observers belong to the scenario, not to the controller.
``[scenarios.LABEL]``
    a scenario mapping like a scenario file: ``base`` (a preset or a file relative to the
    compare file) and any scenario tables overriding it; plus ``runs`` (default 1: the scenario
    itself) and ``[scenarios.LABEL.sample.*]``, the sweep file's distributions (same draws from
    ``[seed, sample]``, same run ids ``cNN-sNNNNNN``, NN = the controller's position).

Every (controller, scenario) pair is validated as a scenario before anything runs; errors name
the entry and the field.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from pathlib import Path
from typing import Any

from pydantic import Field, ValidationError

from .. import registry
from ..scenario import (
    NAME_PATTERN,
    ScenarioError,
    ScenarioSpec,
    load_scenario,
    merge,
    parse_scenario,
    validate,
)
from ..schema import Strict, rekey
from ..study import (
    Precision,
    StudyHeader,
    format_errors,
    load_file_plugins,
    precision_field,
    read_spec_file,
)
from ..sweep.sampling import Cell, Sweep, check_sweep
from ..sweep.spec import SweepError, SweepFile, any_draws, sample_section


class CompareError(SweepError):
    """An invalid compare file, or an output directory that does not match it."""


Label = str


class CompareFile(StudyHeader):
    """The top level of a compare file (the entries are checked separately)."""

    name: str = Field("compare", min_length=1, pattern=NAME_PATTERN)
    chunk_size: int = Field(100, ge=1, le=100_000)
    precision: Precision | None = precision_field()
    log_interval: float = Field(0.01, gt=0, allow_inf_nan=False,
                                description="metrics/trajectory sampling [s]")
    common: dict[str, Any] = Field({}, description="scenario tables applied to every scenario")
    trajectories: bool = Field(True, description="save the trajectories of the single-run "
                               "scenarios (NetCDF, for the figures); false: the table only")
    controllers: dict[str, dict[str, Any]] = Field(min_length=1)
    scenarios: dict[str, dict[str, Any]] = Field(min_length=1)


class ScenarioMeta(Strict):
    """The Monte Carlo part of a scenario entry (``sample``: checked against the scenario's
    blocks)."""

    runs: int = Field(1, ge=1, le=10_000_000, description="runs per controller")
    sample: dict[str, Any] = {}


@dataclasses.dataclass(frozen=True)
class CompareScenario:
    """One scenario of a comparison: its label, runs, and the sweep whose cells are the
    controllers (cell i = controller i)."""

    label: str
    runs: int
    sweep: Sweep

    @property
    def nominal(self) -> bool:
        """One run per controller: the scenario itself, no draws."""
        return self.runs == 1 and not any_draws(self.sweep.sample)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """A loaded compare file: controller labels, scenarios (each a sweep over the
    controllers)."""

    spec: CompareFile
    controllers: tuple[str, ...]
    scenarios: tuple[CompareScenario, ...]
    source: str
    plugins: tuple[str, ...] = ()

    @property
    def n_runs(self) -> int:
        return sum(len(self.controllers) * s.runs for s in self.scenarios)

    def scenario(self, label: str) -> CompareScenario:
        for s in self.scenarios:
            if s.label == label:
                return s
        raise CompareError(f"no scenario '{label}' in {self.source}; scenarios: "
                           f"{', '.join(s.label for s in self.scenarios)}")

    def pair(self, scenario: str, controller: str, sample: int = 0) -> ScenarioSpec:
        """The fully expanded scenario of one run (valid input for ``ptauv run``)."""
        s = self.scenario(scenario)
        if controller not in self.controllers:
            raise CompareError(f"no controller '{controller}' in {self.source}; controllers: "
                               f"{', '.join(self.controllers)}")
        cell = self.controllers.index(controller)
        spec = s.sweep.scenario(cell, sample)
        name = f"{scenario}-{controller}" + ("" if s.nominal else f"-s{sample:06d}")
        return dataclasses.replace(spec, name=name, description=(
            f"compare '{self.spec.name}': controller {controller} in scenario {scenario}"
            + ("" if s.nominal else f", sample {sample} (seed {self.spec.seed})")))

    @functools.cached_property
    def fingerprint(self) -> str:
        blob = json.dumps([s.sweep.fingerprint() for s in self.scenarios] + list(self.controllers)
                          + [s.label for s in self.scenarios])
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


_MISSING = {k: f"required: at least one [{k}.LABEL] table" for k in ("controllers",
                                                                       "scenarios")}


def _errors(exc: ValidationError, prefix: str, source: str) -> str:
    return format_errors(exc, source, "compare file", prefix, _MISSING)


def _label(kind: str, label: str, source: str) -> None:
    import re

    if not re.match(NAME_PATTERN, label):
        raise CompareError(f"invalid compare file {source}:\n  {kind}.{label}: a label is "
                           "letters, digits and _ . - only")


def _controller_table(label: str, entry: dict[str, Any], where: Path | None,
                      source: str) -> dict[str, Any]:
    entry = dict(entry)
    ref = entry.pop("from", None)
    if ref is None:
        if "kind" not in entry:
            raise CompareError(f"invalid compare file {source}:\n  controllers.{label}: needs "
                               "`from = \"PRESET or FILE\"` (that scenario's [controller]) or an "
                               "inline table with `kind` (`ptauv blocks controller` lists them)")
        return entry
    if not isinstance(ref, str):
        raise CompareError(f"invalid compare file {source}:\n  controllers.{label}.from = "
                           f"{ref!r}: a preset name or a scenario file")
    path = (where / ref) if where is not None else Path(ref)
    try:
        base = load_scenario(path if path.is_file() else ref)
    except ScenarioError as exc:
        raise CompareError(f"invalid compare file {source}:\n  controllers.{label}.from: "
                           f"{exc}") from None
    return merge({"controller": base.to_dict()["controller"]}, {"controller": entry})[
        "controller"]


@registry.with_consent
def compare_from_dict(raw: dict[str, Any], source: str = "<dict>",
                      where: Path | None = None) -> Comparison:
    """Validate a compare mapping: every controller in every scenario, and the samples."""
    plugins = load_file_plugins(raw, where, CompareError)
    try:
        spec = CompareFile.model_validate(raw)
    except ValidationError as exc:
        raise CompareError(_errors(exc, "", source)) from None
    ctrl = {}
    for label, entry in spec.controllers.items():
        _label("controllers", label, source)
        if not isinstance(entry, dict):
            raise CompareError(f"invalid compare file {source}:\n  controllers.{label} = "
                               f"{entry!r}: must be a table")
        ctrl[label] = _controller_table(label, entry, where, source)
    labels = tuple(ctrl)
    scenarios = []
    for s_label, entry in spec.scenarios.items():
        _label("scenarios", s_label, source)
        if not isinstance(entry, dict):
            raise CompareError(f"invalid compare file {source}:\n  scenarios.{s_label} = "
                               f"{entry!r}: must be a table")
        entry = dict(entry)
        meta_raw = {k: entry.pop(k) for k in ("runs", "sample") if k in entry}
        try:
            meta = ScenarioMeta.model_validate(meta_raw)
        except ValidationError as exc:
            raise CompareError(_errors(exc, f"scenarios.{s_label}", source)) from None
        data = merge(dict(spec.common), entry)
        data.setdefault("name", s_label)
        if "description" not in data:  # the base's would describe the base, not this
            changed = sorted(k for k in data if k not in ("base", "name", "plugins",
                                                           "schema_version"))
            data["description"] = (f"{data.get('base', 'the default scenario')}"
                                   + (f" with [{'], ['.join(changed)}] from the compare file"
                                      if changed else ""))
        simulation = dict(data.get("simulation", {}))
        simulation["log_interval"] = spec.log_interval
        if spec.t_final is not None:
            simulation["t_final"] = spec.t_final
        if spec.precision is not None:
            simulation["precision"] = spec.precision
        try:
            scn_spec = parse_scenario({**data, "simulation": simulation},
                                      f"{source}: scenarios.{s_label}", where,
                                      inputs=(source,))
        except ScenarioError as exc:  # the keys as this file writes them
            raise CompareError(rekey(str(exc), lambda k, e=entry, s=s_label: f"scenarios.{s}.{k}"
                                     if k in e else f"common.{k}" if k in spec.common
                                     else None)) from None
        scn_dict = scn_spec.to_dict()
        cells = []
        for c_label, table in ctrl.items():
            d = {**scn_dict, "controller": table, "name": f"{s_label}-{c_label}"}
            try:
                cell = validate(d, f"{source}: controllers.{c_label} in scenarios.{s_label}",
                                scn_spec.plugins)
            except ScenarioError as exc:
                raise CompareError(rekey(str(exc), lambda k, c=c_label: f"controllers.{c}"
                                         if k == "controller" else None)) from None
            cells.append(Cell({"controller": c_label},
                              dataclasses.replace(cell, inputs=scn_spec.inputs)))
        sample = sample_section(meta.sample, scn_spec.scenario, source, "compare file",
                                f"scenarios.{s_label}.sample")
        nominal = meta.runs == 1 and not any_draws(sample)
        try:
            sw_spec = SweepFile(
                name=f"{spec.name}-{s_label}", description=spec.description, base=s_label,
                runs=meta.runs, seed=spec.seed, chunk_size=spec.chunk_size,
                log_interval=spec.log_interval, t_final=spec.t_final, sample=meta.sample,
                precision=spec.precision,
                trajectories=[f"c{i:02d}-s000000" for i in range(len(cells))]
                if nominal and spec.trajectories else [])
        except ValidationError as exc:
            raise CompareError(_errors(exc, f"scenarios.{s_label}", source)) from None
        sweep = Sweep(sw_spec, cells[0].spec, tuple(cells), source,
                      tuple(dict.fromkeys(list(scn_spec.plugins) + list(plugins))), sample)
        try:
            check_sweep(sweep, f"scenarios.{s_label}.")
        except SweepError as exc:
            raise CompareError(str(exc)) from None
        scenarios.append(CompareScenario(s_label, meta.runs, sweep))
    dofs = {s.label: type(s.sweep.base.scenario.vehicle).dof_names for s in scenarios}
    if len(set(dofs.values())) > 1:  # one table: one set of per-DOF columns
        first = scenarios[0].label
        other = next(k for k, v in dofs.items() if v != dofs[first])
        raise CompareError(f"invalid compare file {source}:\n  scenarios.{other}.vehicle: "
                           f"its DOFs {list(dofs[other])} differ from scenarios.{first}'s "
                           f"{list(dofs[first])}; compare scenarios of vehicles with the same "
                           "DOFs (one compare file per vehicle)")
    return Comparison(spec, labels, tuple(scenarios), source, tuple(plugins))


@registry.with_consent
def load_compare(path: str | Path) -> Comparison:
    """Load and validate a compare file (its presets and files relative to it)."""
    path = Path(path)
    return compare_from_dict(read_spec_file(path, "compare", CompareError), str(path),
                             path.parent)
