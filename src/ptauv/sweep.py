"""Monte Carlo sweeps of the predefined-time guarantee: sampling, chunked batched execution on
Dask, incremental and resumable Parquet results.

A sweep file (TOML) names a ``base`` scenario (preset or file), a number of random ``runs`` per
grid cell, a ``seed``, distributions under ``[sample.*]`` (initial state, faults, disturbance
amplitude) and optional grids under ``[grid]`` (T_c, controller, observer, aux). Every run has a
stable id ``c{cell}-s{sample}``; its sampled parameters depend only on (seed, sample), so the
same samples are reused in every grid cell and do not depend on how the runs are chunked.

Runs are grouped into chunks of ``chunk_size`` runs of one cell, each simulated as one vmapped,
compiled batch (:func:`ptauv.sim.run_raw`). Chunks run in-process (``workers=0``), on a Dask
``LocalCluster`` (default: one worker process per core) or on a running Dask scheduler. Each
finished chunk is written atomically to ``DIR/chunks/`` (write, then rename); an interrupted sweep
loses at most the chunks in flight, and ``resume=True`` completes it without redoing finished
chunks. The final table ``DIR/runs.parquet`` is the concatenation of the chunks in (cell, sample)
order, so it is identical to an uninterrupted run's.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pandas as pd
from pydantic import Field, ValidationError, model_validator

from ._pytree import DOF_NAMES
from .scenario import (
    ScenarioError,
    ScenarioFile,
    _preset_text,
    _resolve,
    _Strict,
    _vec,
    format_validation_error,
    parse_scenario,
    preset_names,
)

CHUNK_DIR = "chunks"
MANIFEST = "sweep.json"


class SweepError(ValueError):
    """An invalid sweep file or an output directory that does not match the sweep."""


# ---------------------------------------------------------------------------------------------
# the sweep file
# ---------------------------------------------------------------------------------------------
class UniformVec(_Strict):
    """Independent uniform draws per DOF: low[i] ≤ x[i] ≤ high[i]."""

    low: _vec(default=(0.0,) * 5)  # type: ignore[valid-type]
    high: _vec(default=(0.0,) * 5)  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _ordered(self) -> UniformVec:
        for i, (lo, hi) in enumerate(zip(self.low, self.high)):
            if hi < lo:
                raise ValueError(f"high[{i}] = {hi} is below low[{i}] = {lo}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(np.asarray(self.low), np.asarray(self.high))


class UniformScalar(_Strict):
    low: float = Field(1.0, allow_inf_nan=False)
    high: float = Field(1.0, allow_inf_nan=False)

    @model_validator(mode="after")
    def _ordered(self) -> UniformScalar:
        if self.high < self.low:
            raise ValueError(f"high = {self.high} is below low = {self.low}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


Vec5 = Annotated[list[Annotated[float, Field(allow_inf_nan=False)]],
                 Field(min_length=5, max_length=5)]


class InitialSample(_Strict):
    """Initial η: the base's (``fixed``), or uniform in a box / ellipsoidal ball around a centre.

    ``around``: ``"base"`` (the base scenario's η(0)), ``"reference"`` (η_d(0)), or a list of
    centres, one picked uniformly per run. ``half_width`` (box) and ``radius`` (ball semi-axes)
    are per DOF [m, m, m, rad, rad].
    """

    kind: Literal["fixed", "box", "ball"] = "fixed"
    around: Literal["base", "reference"] | list[Vec5] = "base"
    half_width: _vec(default=(0.0,) * 5, ge=0)  # type: ignore[valid-type]
    radius: _vec(default=(0.0,) * 5, ge=0)  # type: ignore[valid-type]


class FaultSample(_Strict):
    """Per-DOF uniform draws of the fault schedule; an absent field keeps the base's value."""

    k: UniformVec | None = None
    tau_a: UniformVec | None = None
    onset: UniformVec | None = None
    ramp: UniformVec | None = None

    @model_validator(mode="after")
    def _k_range(self) -> FaultSample:
        if self.k is not None and (min(self.k.low) < 0 or max(self.k.high) >= 1):
            raise ValueError("k must be drawn within [0, 1): k = 1 is total loss of a DOF "
                             "(violates the paper's Hypothesis 1)")
        for name in ("onset", "ramp"):
            u = getattr(self, name)
            if u is not None and min(u.low) < 0:
                raise ValueError(f"{name} must be drawn within [0, ∞) s")
        return self


class DisturbanceSample(_Strict):
    """``amplitude_scale``: one uniform factor per run multiplying all base amplitudes."""

    amplitude_scale: UniformScalar | None = None


class SampleSection(_Strict):
    initial: InitialSample = InitialSample()
    fault: FaultSample = FaultSample()
    disturbance: DisturbanceSample = DisturbanceSample()


Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class GridSection(_Strict):
    """Full-factorial grid; an empty list keeps the base's choice. ``T_c`` is the predefined
    bound [s] (sliding mode: T_s + T_f, split kept; backstepping: √2·T_c1)."""

    T_c: list[Pos] = []
    controller: list[Literal["smc", "backstepping"]] = []
    observer: list[Literal["paper", "levant", "ptsmo", "ndo", "none"]] = []
    aux: list[Literal["paper", "antiwindup", "none"]] = []


class SweepFile(_Strict):
    """The validated content of a sweep file."""

    name: str = Field("sweep", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    base: str = "case1_ic1_tc15"
    runs: int = Field(100, ge=1, le=10_000_000, description="random runs per grid cell")
    seed: int = Field(0, ge=0)
    chunk_size: int = Field(200, ge=1, le=100_000)
    t_final: float | None = Field(None, gt=0, description="override the base horizon [s]")
    log_interval: float = Field(0.05, gt=0, description="metrics/trajectory sampling [s]")
    trajectories: list[str] = Field([], description="run ids whose trajectories are saved")
    sample: SampleSection = SampleSection()
    grid: GridSection = GridSection()


# ---------------------------------------------------------------------------------------------
# expansion: cells, samples, run ids, scenario dicts
# ---------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Sweep:
    """A loaded sweep: the file, its resolved base scenario (as a dict) and the grid cells."""

    spec: SweepFile
    base: dict[str, Any]
    cells: tuple[dict[str, Any], ...]
    source: str

    @property
    def n_runs(self) -> int:
        return len(self.cells) * self.spec.runs

    def run_id(self, cell: int, sample: int) -> str:
        return f"c{cell:02d}-s{sample:06d}"

    def parse_id(self, run_id: str) -> tuple[int, int]:
        try:
            c, s = run_id.split("-")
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

    def fingerprint(self) -> str:
        blob = json.dumps({"spec": self.spec.model_dump(), "base": self.base}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    # -- sampling ----------------------------------------------------------------------------
    def draw(self, sample: int) -> dict[str, Any]:
        """The sampled parameters of sample index ``sample`` (same in every cell)."""
        rng = np.random.default_rng([self.spec.seed, sample])
        smp = self.spec.sample
        out: dict[str, Any] = {}
        ini = smp.initial
        if ini.kind != "fixed":
            if isinstance(ini.around, list):
                centre = np.asarray(ini.around[int(rng.integers(len(ini.around)))], dtype=float)
            else:
                centre = None  # resolved per cell (base η0 or η_d(0))
            if ini.kind == "box":
                offset = rng.uniform(-1.0, 1.0, 5) * np.asarray(ini.half_width)
            else:
                d = rng.normal(size=5)
                d /= np.linalg.norm(d) or 1.0
                offset = d * rng.uniform() ** (1 / 5) * np.asarray(ini.radius)
            out["eta0_offset"] = offset
            out["eta0_centre"] = centre
        for name in ("k", "tau_a", "onset", "ramp"):
            u = getattr(smp.fault, name)
            if u is not None:
                out[f"fault_{name}"] = u.draw(rng)
        if smp.disturbance.amplitude_scale is not None:
            out["dist_scale"] = smp.disturbance.amplitude_scale.draw(rng)
        return out

    def scenario_dict(self, cell: int, sample: int) -> dict[str, Any]:
        """The fully expanded scenario of one run (valid input for ``ptauv run``)."""
        d = _strip(copy.deepcopy(self.cells[cell]))
        d["name"] = f"{self.spec.name}-{self.run_id(cell, sample)}"
        d["description"] = (f"run {self.run_id(cell, sample)} of sweep '{self.spec.name}' "
                            f"(seed {self.spec.seed})")
        dr = self.draw(sample)
        if "eta0_offset" in dr:
            centre = dr["eta0_centre"]
            if centre is None:
                if self.spec.sample.initial.around == "reference":
                    centre = self.reference_centres[cell]
                else:
                    centre = np.asarray(d["initial"]["eta0"], dtype=float)
            d["initial"]["eta0"] = (np.asarray(centre) + dr["eta0_offset"]).tolist()
        for name in ("k", "tau_a", "onset", "ramp"):
            if f"fault_{name}" in dr:
                d["actuator"]["fault"][name] = dr[f"fault_{name}"].tolist()
        if "dist_scale" in dr:
            amp = np.asarray(d["disturbance"]["amplitude"], dtype=float) * dr["dist_scale"]
            d["disturbance"]["amplitude"] = amp.tolist()
        return d

    def scenario_file(self, cell: int, sample: int) -> ScenarioFile:
        return parse_scenario(self.scenario_dict(cell, sample), self.run_id(cell, sample))

    @functools.cached_property
    def reference_centres(self) -> tuple[np.ndarray, ...]:
        """η_d(0) of each cell's reference (the centre for ``around = "reference"``)."""
        out = []
        for cell in self.cells:
            scn, _ = parse_scenario(_strip(copy.deepcopy(cell))).build()
            out.append(np.asarray(scn.reference(0.0)[0]))
        return tuple(out)

    def grid_values(self, cell: int) -> dict[str, Any]:
        return dict(self.cells[cell].get("_grid", {}))


def _build_cells(spec: SweepFile, base: dict[str, Any]) -> tuple[dict[str, Any], ...]:
    g = spec.grid
    axes = [("controller", g.controller), ("T_c", g.T_c), ("observer", g.observer),
            ("aux", g.aux)]
    present = [(k, v) for k, v in axes if v]
    cells = []
    for combo in itertools.product(*[v for _, v in present]) if present else [()]:
        d = copy.deepcopy(base)
        d.pop("name", None)
        values = dict(zip([k for k, _ in present], combo))
        ctrl = d.setdefault("controller", {})
        if "controller" in values and values["controller"] != ctrl.get("kind", "smc"):
            ctrl = {"kind": values["controller"]}
            d["controller"] = ctrl
        if "T_c" in values:
            ctrl["T_c"] = values["T_c"]
            if ctrl.get("kind", "smc") == "backstepping":
                ctrl.pop("T_c1", None)
        if "aux" in values:
            kind = ctrl.get("kind", "smc")
            if kind == "backstepping" and values["aux"] == "antiwindup":
                raise SweepError("grid.aux = 'antiwindup' is not available for the backstepping "
                                 "controller (allowed: paper, none)")
            ctrl["aux"] = values["aux"]
        if "observer" in values:
            obs = d.setdefault("observer", {})
            if values["observer"] != obs.get("kind", "paper"):
                d["observer"] = {"kind": values["observer"]}
        try:
            parse_scenario(copy.deepcopy(d), f"grid cell {values}")
        except ScenarioError as exc:
            raise SweepError(str(exc)) from None
        d["_grid"] = values
        cells.append(d)
    return tuple(cells)


def _strip(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != "_grid"}


def load_sweep(path: str | Path) -> Sweep:
    """Load and validate a sweep file; its ``base`` may be a preset or a path relative to it."""
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"no sweep file '{path}'")
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML: {exc}") from None
    return sweep_from_dict(raw, str(path), path.parent)


def sweep_from_dict(raw: dict[str, Any], source: str = "<dict>",
                    where: Path | None = None) -> Sweep:
    try:
        spec = SweepFile.model_validate(raw)
    except ValidationError as exc:
        raise SweepError(format_validation_error(exc, source, "sweep")) from None
    base_ref = spec.base
    try:
        if base_ref in preset_names():
            base = tomllib.loads(_preset_text(base_ref))
            base = _resolve(base, None)
        else:
            bpath = (where / base_ref) if where is not None else Path(base_ref)
            if not bpath.is_file():
                raise SweepError(f"base = '{base_ref}' is neither a preset nor a file")
            base = _resolve(tomllib.loads(bpath.read_text()), bpath.parent)
        # normalise the base through the schema so every key is explicit
        sf = parse_scenario(base, f"base '{base_ref}'")
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    base = sf.model_dump(exclude_none=True)
    if spec.t_final is not None:
        base["simulation"]["t_final"] = spec.t_final
    base["simulation"]["log_interval"] = spec.log_interval
    try:
        parse_scenario(copy.deepcopy(base), "sweep base").build()
    except ScenarioError as exc:
        raise SweepError(f"{exc} (check t_final and log_interval: the log interval must be a "
                         "whole number of steps dividing the horizon)") from None
    sweep = Sweep(spec, base, _build_cells(spec, base), source)
    for rid in spec.trajectories:
        sweep.parse_id(rid)
    _check_pitch_range(sweep)
    return sweep


def _check_pitch_range(sweep: Sweep) -> None:
    """Reject sampling that could start a run at |θ(0)| ≥ 90° (J is singular there)."""
    ini = sweep.spec.sample.initial
    if ini.kind == "fixed":
        return
    spread = ini.half_width[3] if ini.kind == "box" else ini.radius[3]
    field = "half_width[3]" if ini.kind == "box" else "radius[3]"
    if isinstance(ini.around, list):
        centres = [c[3] for c in ini.around]
    elif ini.around == "reference":
        centres = [float(c[3]) for c in sweep.reference_centres]
    else:
        centres = [sweep.base["initial"]["eta0"][3]]
    worst = max(abs(c) for c in centres) + spread
    if worst >= math.pi / 2:
        raise SweepError(f"sample.initial.{field} = {spread}: initial pitch could reach "
                         f"{math.degrees(worst):.1f}° around θ = {max(centres, key=abs):.4f} rad; "
                         "allowed |θ(0)| < 90° (J(η) is singular at cos θ = 0)")


# ---------------------------------------------------------------------------------------------
# one chunk (runs in a worker)
# ---------------------------------------------------------------------------------------------
def _row(sweep: Sweep, cell: int, sample: int, sf: ScenarioFile, scn: Any, m: dict[str, Any],
         status: int, fail_time: float, fail_quantity: str, eta_d0: np.ndarray) -> dict:
    row: dict[str, Any] = {"run_id": sweep.run_id(cell, sample), "cell": cell, "sample": sample}
    for k, v in sweep.grid_values(cell).items():
        row[f"grid_{k}"] = v
    row["controller"] = sf.controller.kind
    row["observer"] = sf.observer.kind
    row["aux"] = getattr(sf.controller, "aux", "none")
    row["status"] = status
    row["fail_time"] = fail_time
    row["fail_quantity"] = fail_quantity
    row["bound_s"] = m["bound_s"]
    ov = m["settling_time_overall_s"]
    row["settling_overall_s"] = np.nan if ov is None else ov
    row["ratio_overall"] = row["settling_overall_s"] / m["bound_s"]
    row["within_bound"] = m["settled_within_bound"]
    eta0 = np.asarray(scn.eta0)
    e0 = eta0 - eta_d0
    row["init_pos_error"] = float(np.linalg.norm(e0[:3]))
    row["init_att_error"] = float(np.linalg.norm(e0[3:]))
    fault = scn.actuator.fault
    row["fault_k_max"] = float(np.max(fault.k))
    row["fault_tau_a_max"] = float(np.max(np.abs(fault.tau_a)))
    amp = np.abs(np.asarray(scn.disturbance.amplitude))
    row["dist_amp_max"] = float(np.max(amp))
    for j, dof in enumerate(DOF_NAMES):
        st = m["settling_time_s"][j]
        row[f"settling_{dof}_s"] = np.nan if st is None else st
        row[f"ratio_{dof}"] = row[f"settling_{dof}_s"] / m["bound_s"]
        for key, col in (("max_abs_tau_commanded", "max_tau_c"), ("max_abs_tau_applied",
                         "max_tau_sat"), ("saturation_fraction", "sat_frac"),
                         ("observer_error_max_after_Tc0", "obs_err"), ("final_abs_error",
                         "final_err"), ("rms_error_after_settling", "rms_after")):
            v = m[key][j]
            row[f"{col}_{dof}"] = np.nan if v is None else v
        row[f"tau_max_{dof}"] = m["tau_max"][j]
        row[f"eta0_{dof}"] = float(eta0[j])
        row[f"k_{dof}"] = float(fault.k[j])
        row[f"tau_a_{dof}"] = float(fault.tau_a[j])
        row[f"onset_{dof}"] = float(fault.onset[j])
        row[f"ramp_{dof}"] = float(fault.ramp[j])
        row[f"dist_amp_{dof}"] = float(np.asarray(scn.disturbance.amplitude)[j])
    return row


def run_chunk(sweep: Sweep, cell: int, start: int, stop: int,
              keep: Sequence[str] = ()) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Simulate samples [start, stop) of one cell as one vmapped batch.

    The batch is padded to ``chunk_size`` runs (repeating the last) so every chunk of a cell
    has one shape and compiles once. Returns the per-run metrics table and, for run ids in
    ``keep``, their decimated trajectories as xarray Datasets.
    """
    import jax

    from . import _config
    from ._pytree import stack
    from .metrics import metrics_from_arrays
    from .observers import error_window_start
    from .results import to_dataset
    from .sim import run_raw

    _config.assert_x64()
    files = [sweep.scenario_file(cell, s) for s in range(start, stop)]
    built = [f.build() for f in files]
    scns = [b[0] for b in built]
    cfg = built[0][1]
    pad = sweep.spec.chunk_size - len(scns)
    batch = stack(scns + [scns[-1]] * max(pad, 0))
    raw = jax.tree_util.tree_map(np.asarray, jax.device_get(run_raw(batch, cfg, batched=True)))
    logs = raw["logs"]
    for key, arr in logs.items():
        if arr.dtype != np.float64:
            raise TypeError(f"worker returned {key} as {arr.dtype}: float64 (x64) is required")
    n = len(scns)
    names = [sweep.run_id(cell, s) for s in range(start, stop)]
    sub = jax.tree_util.tree_map(lambda a: a[:n], raw)
    ds = to_dataset(sub, cfg, scns, names)
    t = ds["time"].values
    rows = []
    for i, (sf, scn) in enumerate(zip(files, scns)):
        one = ds.isel(run=i)
        get = lambda v, one=one: one[v].transpose("time", "dof").values
        m = metrics_from_arrays(t, get("eta_e"), get("tau_c"), get("tau_sat"), get("F_r"),
                                get("f_l"), sf.bound_s(), np.asarray(scn.actuator.tau_max),
                                sf.metrics.tol, error_window_start(scn.observer))
        eta_d0 = np.asarray(one["eta_d"].values[0])
        rows.append(_row(sweep, cell, start + i, sf, scn, m, int(one["status"]),
                         float(one["fail_time"]), str(one["fail_quantity"].values), eta_d0))
    df = pd.DataFrame(rows)
    kept = {rid: ds.sel(run=rid) for rid in keep if rid in names}
    return df, kept


def _chunk_task(payload: dict[str, Any], cell: int, start: int, stop: int,
                keep: list[str]) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Dask entry point: rebuild the sweep from plain data in the worker process."""
    import ptauv  # noqa: F401  (x64 in the worker)

    sweep = Sweep(SweepFile.model_validate(payload["spec"]), payload["base"],
                  tuple(payload["cells"]), payload["source"])
    return run_chunk(sweep, cell, start, stop, keep)


# ---------------------------------------------------------------------------------------------
# the driver
# ---------------------------------------------------------------------------------------------
def _chunk_path(out: Path, cell: int, start: int) -> Path:
    return out / CHUNK_DIR / f"chunk-c{cell:02d}-s{start:07d}.parquet"


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def _prepare_out(sweep: Sweep, out: Path, resume: bool) -> None:
    man = out / MANIFEST
    fp = sweep.fingerprint()
    if man.is_file():
        old = json.loads(man.read_text())
        if old.get("fingerprint") != fp:
            raise SweepError(f"{out} holds results of a different sweep (fingerprint "
                             f"{old.get('fingerprint')} ≠ {fp}); use another --out")
        if not resume and any((out / CHUNK_DIR).glob("chunk-*.parquet")):
            raise SweepError(f"{out} already holds results of this sweep; pass --resume to "
                             "complete it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    doc = {"name": sweep.spec.name, "fingerprint": fp, "source": sweep.source,
           "n_cells": len(sweep.cells), "runs_per_cell": sweep.spec.runs,
           "n_chunks": len(sweep.chunks()), "spec": sweep.spec.model_dump(),
           "cells": [c.get("_grid", {}) for c in sweep.cells]}
    _atomic_write(man, lambda p: p.write_text(json.dumps(doc, indent=2)))


def _payload(sweep: Sweep) -> dict[str, Any]:
    return {"spec": sweep.spec.model_dump(), "base": sweep.base, "cells": list(sweep.cells),
            "source": sweep.source}


def _executor(workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def run_sweep(sweep: Sweep, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, progress: bool = True,
              max_chunks: int | None = None, log: Callable[[str], None] = print
              ) -> pd.DataFrame | None:
    """Run (or resume) a sweep into ``out``; returns the final table, or None if stopped early.

    ``workers=0`` runs the chunks in this process; ``workers=N`` starts a LocalCluster of N
    processes (default: one per core); ``scheduler`` connects to a running Dask scheduler.
    ``max_chunks`` stops after that many new chunks (used to test interruption).
    """
    out = Path(out)
    _prepare_out(sweep, out, resume)
    chunks = sweep.chunks()
    todo = [c for c in chunks if not _chunk_path(out, c[0], c[1]).is_file()]
    if len(todo) < len(chunks):
        log(f"resuming: {len(chunks) - len(todo)} of {len(chunks)} chunks already done")
    if max_chunks is not None:
        todo = todo[:max_chunks]
    keep = list(sweep.spec.trajectories)
    done_runs = 0

    def save(cell: int, start: int, df: pd.DataFrame, kept: dict[str, Any]) -> None:
        from .results import to_netcdf

        for rid, ds in kept.items():
            _atomic_write(out / "trajectories" / f"{rid}.nc", lambda p, ds=ds: to_netcdf(ds, p))
        _atomic_write(_chunk_path(out, cell, start),
                      lambda p: df.to_parquet(p, index=False))

    bar = _Bar(len(todo), sum(c[2] - c[1] for c in todo), progress)
    try:
        if workers == 0 and not scheduler:
            for cell, start, stop in todo:
                df, kept = run_chunk(sweep, cell, start, stop, keep)
                save(cell, start, df, kept)
                done_runs += stop - start
                bar.advance(stop - start)
        else:
            from dask.distributed import as_completed

            client, cluster = _executor(workers, scheduler)
            try:
                payload = client.scatter(_payload(sweep), broadcast=True)
                futs = {client.submit(_chunk_task, payload, c, s, e, keep, pure=False): (c, s, e)
                        for c, s, e in todo}
                for fut in as_completed(futs):
                    cell, start, stop = futs[fut]
                    df, kept = fut.result()
                    save(cell, start, df, kept)
                    bar.advance(stop - start)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    except KeyboardInterrupt:
        bar.close()
        n_done = sum(_chunk_path(out, c[0], c[1]).is_file() for c in chunks)
        log(f"interrupted: {n_done} of {len(chunks)} chunks are saved in {out}; rerun with "
            "--resume to complete the sweep")
        raise
    bar.close()
    if not all(_chunk_path(out, c[0], c[1]).is_file() for c in chunks):
        return None
    return finalize(sweep, out, log)


def sweep(path: str | Path, out: str | Path, **kwargs: Any) -> pd.DataFrame | None:
    """Load the sweep file at ``path`` and run it into ``out`` (see :func:`run_sweep`)."""
    return run_sweep(load_sweep(path), out, **kwargs)


def finalize(sweep: Sweep, out: Path, log: Callable[[str], None] = print) -> pd.DataFrame:
    """Concatenate the chunks in order into runs.parquet (+ CSV) and write the summary."""
    frames = [pd.read_parquet(_chunk_path(out, c, s)) for c, s, _ in sweep.chunks()]
    table = pd.concat(frames, ignore_index=True)
    _atomic_write(out / "runs.parquet", lambda p: table.to_parquet(p, index=False))
    _atomic_write(out / "runs.csv", lambda p: table.to_csv(p, index=False))
    from .sweep_report import write_summary

    write_summary(sweep, table, out)
    log(f"wrote {out / 'runs.parquet'} ({len(table)} runs) and {out / 'summary.md'}")
    return table


def run_one(sweep: Sweep, run_id: str, out: str | Path) -> Any:
    """Re-run one run of a sweep alone (``--only ID``): its expanded scenario file, results,
    metrics and figures under ``out/only/ID``."""
    from . import _toml
    from .reproduce import run_and_write

    cell, sample = sweep.parse_id(run_id)
    d = sweep.scenario_dict(cell, sample)
    target = Path(out) / "only" / run_id
    target.mkdir(parents=True, exist_ok=True)
    (target / f"{run_id}.toml").write_text(_toml.dumps(d))
    sf = parse_scenario(d, run_id)
    return run_and_write(sf, target)


class _Bar:
    """A rich progress bar of chunks with runs/s and time left (no-op when disabled)."""

    def __init__(self, n_chunks: int, n_runs: int, show: bool) -> None:
        self.prog = None
        if show and n_chunks:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.prog = Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("runs · {task.fields[chunks]} chunks ·"),
                                 TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                                 TextColumn("left"), TimeRemainingColumn())
            self.prog.start()
            self.n_chunks = n_chunks
            self.chunks_done = 0
            self.task = self.prog.add_task("sweep", total=n_runs, rate="",
                                           chunks=f"0/{n_chunks}")
            import time

            self._t0 = time.perf_counter()
            self._done = 0

    def advance(self, runs: int) -> None:
        if self.prog is None:
            return
        import time

        self._done += runs
        self.chunks_done += 1
        rate = self._done / max(time.perf_counter() - self._t0, 1e-9)
        self.prog.update(self.task, advance=runs, rate=f"{rate:.1f} runs/s",
                         chunks=f"{self.chunks_done}/{self.n_chunks}")

    def close(self) -> None:
        if self.prog is not None:
            self.prog.stop()
            self.prog = None


__all__ = ["SweepError", "SweepFile", "Sweep", "sweep", "load_sweep", "sweep_from_dict",
           "run_sweep", "run_chunk", "run_one", "finalize"]
