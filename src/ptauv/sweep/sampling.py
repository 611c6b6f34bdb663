"""A loaded sweep: grid cells, run ids, chunks and the random draws, written straight onto
stacked :class:`~ptauv.sim.Scenario` pytrees.

Every run has a stable id ``c{cell}-s{sample}``; its draws depend only on ``[seed, sample]`` (a
NumPy generator seeded by that pair), so the same samples are reused in every grid cell and do
not depend on how the runs are chunked.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from .. import __version__, registry
from ..blocks import stack, unstack
from ..scenario import ScenarioSpec
from ..sim.scenario import LAYERS, Scenario, StudyTable, replace_at, study_tables
from ..study import (
    format_errors,
    load_base,
    load_file_plugins,
    read_spec_file,
    with_horizon,
)
from .spec import (
    SweepError,
    SweepFile,
    check_initial_lengths,
    check_pitch_range,
    grid_cells,
    initial_spread,
    sample_section,
)


@dataclasses.dataclass(frozen=True)
class Cell:
    """One grid cell: its grid values and its validated scenario (the base with them)."""

    values: dict[str, Any]
    spec: ScenarioSpec


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A loaded sweep: the file, its validated base scenario and the grid cells."""

    spec: SweepFile
    base: ScenarioSpec
    cells: tuple[Cell, ...]
    source: str
    plugins: tuple[str, ...] = ()
    sample: BaseModel | None = None
    """The validated ``[sample.*]`` tables (:func:`~ptauv.sweep.spec.sample_section`); ``None``:
    validated from ``spec.sample`` against the base on first use."""

    def __post_init__(self) -> None:
        if self.sample is None:
            object.__setattr__(self, "sample", sample_section(
                self.spec.sample, self.base.scenario, self.source))

    @property
    def n_runs(self) -> int:
        return len(self.cells) * self.spec.runs

    @property
    def inputs(self) -> list[str]:
        """The files the sweep was read from (the sweep file, then its base's), for
        provenance."""
        return ([self.source] if Path(self.source).is_file() else []) + list(self.base.inputs)

    def run_id(self, cell: int, sample: int) -> str:
        return f"c{cell:02d}-s{sample:06d}"

    def parse_id(self, run_id: str) -> tuple[int, int]:
        try:
            c, s = run_id.split("-")
            if c[0] != "c" or s[0] != "s":
                raise ValueError
            cell, sample = int(c[1:]), int(s[1:])
        except (ValueError, IndexError):
            raise SweepError(f"run id '{run_id}' is not of the form cNN-sNNNNNN") from None
        if not (0 <= cell < len(self.cells) and 0 <= sample < self.spec.runs):
            raise SweepError(f"run id '{run_id}' is outside this sweep ({len(self.cells)} cells "
                             f"× {self.spec.runs} runs)")
        return cell, sample

    def chunks(self) -> list[tuple[int, int, int]]:
        """(cell, start, stop) of every chunk, in order."""
        cs = self.spec.chunk_size
        return [(c, s, min(s + cs, self.spec.runs)) for c in range(len(self.cells))
                for s in range(0, self.spec.runs, cs)]

    @property
    def n_chunks(self) -> int:
        """``len(self.chunks())`` without building the list (a refusal of 10⁷ chunks is
        instant)."""
        return len(self.cells) * -(-self.spec.runs // self.spec.chunk_size)

    @property
    def batch_size(self) -> int:
        """Runs per compiled batch: chunks are padded to this (≤ runs, so a small sweep does
        not pay for a large chunk)."""
        return min(self.spec.chunk_size, self.spec.runs)

    def fingerprint(self) -> str:
        """Identifies the sweep's results: the validated file, every cell's resolved scenario
        and the ptauv version (computed once per Sweep)."""
        return self._fingerprint

    @functools.cached_property
    def _fingerprint(self) -> str:
        blob = json.dumps({"spec": self.spec.model_dump(), "version": __version__,
                           "cells": [c.spec.to_dict() for c in self.cells]}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    # -- sampling ----------------------------------------------------------------------------
    @functools.cached_property
    def sample_tables(self) -> tuple[StudyTable, ...]:
        """The blocks whose parameters the sweep draws, in the fixed draw order (the
        scenario's field order: faults, disturbance, model error)."""
        return study_tables(self.base.scenario, "sample")

    def drawn(self) -> set[tuple[str, str]]:
        """(table, parameter) of every range the sample tables give (``initial`` aside)."""
        return {(table.table, name) for table in self.sample_tables for name, _ in table.params
                if getattr(getattr(self.sample, table.table), name) is not None}

    def draw(self, sample: int) -> dict[Any, Any]:
        """The random draws of sample index ``sample`` (the same in every cell), from one
        generator seeded by [seed, sample], in a fixed order: initial state, then each sampled
        block's parameters in declaration order, then the sensor noise key. Any reordering
        would change every row of every existing sweep."""
        rng = np.random.default_rng([self.spec.seed, sample])
        smp = self.sample
        out: dict[Any, Any] = {}
        ini = smp.initial
        if ini.kind != "fixed":
            if isinstance(ini.around, list):
                centre = np.asarray(ini.around[int(rng.integers(len(ini.around)))], dtype=float)
            else:
                centre = None  # resolved per cell (base η0 or η_d(0))
            n = type(self.base.scenario.vehicle).n_dof()
            spread = initial_spread(ini, n)
            if ini.kind == "box":
                offset = rng.uniform(-1.0, 1.0, n) * spread
            else:  # uniform in the n-dimensional ellipsoid
                d = rng.normal(size=n)
                d /= np.linalg.norm(d) or 1.0
                offset = d * rng.uniform() ** (1 / n) * spread
            out["eta0_offset"] = offset
            out["eta0_centre"] = centre
        for table in self.sample_tables:
            section = getattr(smp, table.table)
            for name, _ in table.params:
                u = getattr(section, name)
                if u is not None:
                    out[(table.table, name)] = u.draw(rng)
        if self._has_sensors:  # the noise key of the run, from [seed, sample] (drawn last)
            out["sensor_seed"] = float(rng.integers(0, 2**32))
        return out

    @functools.cached_property
    def _has_sensors(self) -> bool:
        return any(c.spec.scenario.sensors is not None for c in self.cells)

    @functools.cached_property
    def reference_centres(self) -> tuple[np.ndarray, ...]:
        """η_d(0) of each cell's reference (the centre for ``around = "reference"``)."""
        return tuple(np.asarray(c.spec.scenario.reference(0.0)[0]) for c in self.cells)

    def batch(self, cell: int, samples: range | list[int], pad_to: int | None = None
              ) -> Scenario:
        """The stacked scenarios of ``samples`` in ``cell`` (padded by repeating the last to
        ``pad_to`` runs): the cell's scenario with the draws written onto its leaves."""
        samples = list(samples)
        base = self.cells[cell].spec.scenario
        draws = [self.draw(s) for s in samples]
        if pad_to is not None and pad_to > len(samples):
            draws += [draws[-1]] * (pad_to - len(samples))
        batch = stack([base] * len(draws))
        if "eta0_offset" in draws[0]:
            eta0 = []
            for dr in draws:
                centre = dr["eta0_centre"]
                if centre is None:
                    centre = (self.reference_centres[cell]
                              if self.sample.initial.around == "reference"
                              else np.asarray(base.eta0, dtype=float))
                eta0.append(np.asarray(centre) + dr["eta0_offset"])
            batch = dataclasses.replace(batch, eta0=np.stack(eta0))
        for table in self.sample_tables:
            changes = {name: np.stack([np.asarray(dr[(table.table, name)], dtype=float)
                                       for dr in draws])
                       for name, _ in table.params if (table.table, name) in draws[0]}
            if not changes:
                continue
            if len(table.path) == 1 and table.path[0] in LAYERS and \
                    getattr(batch, table.path[0]) is None:  # a layer the base has off
                batch = dataclasses.replace(batch, **{table.path[0]: stack(
                    [LAYERS[table.path[0]]()] * len(draws))})
            batch = replace_at(batch, table.path, **changes)
        if "sensor_seed" in draws[0] and base.sensors is not None:
            seeds = np.array([dr["sensor_seed"] for dr in draws])
            batch = dataclasses.replace(batch, sensors=dataclasses.replace(batch.sensors,
                                                                           seed=seeds))
        return batch

    def scenario(self, cell: int, sample: int) -> ScenarioSpec:
        """The fully expanded scenario of one run (what ``--only`` runs and writes as TOML)."""
        c = self.cells[cell].spec
        rid = self.run_id(cell, sample)
        return dataclasses.replace(
            c, name=f"{self.spec.name}-{rid}", scenario=unstack(self.batch(cell, [sample]), 1)[0],
            description=f"run {rid} of sweep '{self.spec.name}' (seed {self.spec.seed})")

    def scenario_dict(self, cell: int, sample: int) -> dict[str, Any]:
        """:meth:`scenario` as a scenario-file mapping (valid input for ``ptauv run``)."""
        return self.scenario(cell, sample).to_dict()


def check_sweep(sweep: Sweep, where: str = "") -> None:
    """The checks that need the cells: trajectory ids inside the sweep, no initial pitch at or
    beyond the pitch limit, no per-DOF fault draws with thrusters, no sampled model errors with
    an oracle observer (the scenario's own rule). ``where`` prefixes the field names
    (``scenarios.NAME.`` in a compare file)."""
    from ..blocks import ParameterError
    from ..control.base import require_implementable

    spec, source, smp = sweep.spec, sweep.source, sweep.sample
    for i, rid in enumerate(spec.trajectories):
        try:
            sweep.parse_id(rid)
        except SweepError as exc:
            raise SweepError(f"invalid sweep {source}:\n  {where}trajectories[{i}] = {rid!r}: "
                             f"{str(exc).removeprefix(f'run id {rid!r} is ')}; allowed c00-"
                             f"s000000 to c{len(sweep.cells) - 1:02d}-s{spec.runs - 1:06d}"
                             ) from None
    try:
        check_initial_lengths(smp, sweep.base, where)
    except ParameterError as exc:
        raise SweepError(f"invalid sweep {source}:\n  {exc}") from None
    check_pitch_range(smp, sweep.base, list(sweep.reference_centres), where)
    drawn = sweep.drawn()
    if {("fault", "k"), ("fault", "tau_a")} & drawn and any(
            c.spec.scenario.thrusters is not None for c in sweep.cells):
        raise SweepError(f"invalid sweep {source}: {where}sample.fault draws per-DOF faults, "
                         "but the scenario has [thrusters], whose faults are per thruster "
                         "(per-DOF faults are refused there); sample onsets and ramps only, or "
                         "drop [thrusters]")
    if any(table == "controller_model" for table, _ in drawn):
        for c in sweep.cells:
            try:
                require_implementable(c.spec.observer, f"{where}sample.controller_model",
                                      "drawn", f"in cell {c.values or 'base'}: the oracle "
                                      "observer reads the true disturbance and ignores the "
                                      "model")
            except ParameterError as exc:
                raise SweepError(f"invalid sweep {source}:\n  {exc}") from None


@registry.with_consent
def sweep_from_dict(raw: dict[str, Any], source: str = "<dict>",
                    where: Path | None = None) -> Sweep:
    """Validate a sweep mapping: the file, its plugins, its base, its samples, the grid
    cells."""
    plugins = load_file_plugins(raw, where, SweepError)
    try:
        spec = SweepFile.model_validate(raw)
    except ValidationError as exc:
        raise SweepError(format_errors(exc, source)) from None
    base = load_base(spec.base, where, SweepError)
    base = with_horizon(base, spec, source, "sweep", SweepError)
    all_plugins = tuple(dict.fromkeys(list(base.plugins) + list(plugins)))
    base = dataclasses.replace(base, plugins=all_plugins)
    sample = sample_section(spec.sample, base.scenario, source)
    cells = tuple(Cell(v, c) for v, c in grid_cells(spec, base))
    sweep = Sweep(spec, base, cells, source, all_plugins, sample)
    check_sweep(sweep)
    return sweep


@registry.with_consent
def load_sweep(path: str | Path) -> Sweep:
    """Load and validate a sweep file; its ``base`` may be a preset or a path relative to it."""
    path = Path(path)
    return sweep_from_dict(read_spec_file(path, "sweep", SweepError), str(path), path.parent)
