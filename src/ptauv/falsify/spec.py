"""Falsification files: the base scenario, the ranges searched, the objective and the budget.

Same family as sweep files (``base``, ``plugins``, ``seed``, ``t_final``, ``log_interval``,
ranges as ``{ low = …, high = … }``); validated with messages that name the field and the
allowed range.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
from pydantic import Field, ValidationError, model_validator

from ..scenario import ScenarioError, ScenarioSpec
from ..sweep.spec import (
    SweepError,
    UniformScalar,
    UniformVec,
    _Strict,
    format_errors,
    load_base,
    load_file_plugins,
    read_spec_file,
)

SCHEMA_VERSION = 1


class FalsifyError(SweepError):
    """An invalid falsification file (or a base scenario the search cannot use)."""


class SearchInitial(_Strict):
    """The initial state box: η(0) components in [low, high] (NED m, rad)."""

    eta0: UniformVec | None = None


class SearchFault(_Strict):
    """Per-DOF fault ranges (a fault is active from its onset; onsets are step changes, searched
    derivative-free only)."""

    k: UniformVec | None = None
    tau_a: UniformVec | None = None
    onset: UniformVec | None = None

    @model_validator(mode="after")
    def _ranges(self) -> SearchFault:
        if self.k is not None and (min(self.k.low) < 0 or max(self.k.high) >= 1):
            raise ValueError("k must lie within [0, 1): k = 1 is total loss of a DOF "
                             "(violates the paper's Hypothesis 1)")
        if self.onset is not None and min(self.onset.low) < 0:
            raise ValueError("onset must lie within [0, ∞) s")
        return self


class SearchDisturbance(_Strict):
    """The sinusoidal disturbance: one amplitude scale (all DOFs) and the phase per DOF [rad]."""

    amplitude_scale: UniformScalar | None = None
    phase: UniformVec | None = None

    @model_validator(mode="after")
    def _scale(self) -> SearchDisturbance:
        if self.amplitude_scale is not None and self.amplitude_scale.low < 0:
            raise ValueError("amplitude_scale must lie within [0, ∞)")
        return self


class SearchSection(_Strict):
    initial: SearchInitial = SearchInitial()
    fault: SearchFault = SearchFault()
    disturbance: SearchDisturbance = SearchDisturbance()


class ObjectiveSection(_Strict):
    """What is maximised. ``robustness``: ρ = max over DOF i and logged t ≥ window_start of
    (|e_i(t)| − tol_i)/tol_i (the claim is falsified iff ρ > 0); ``peak_input``: max over i, t
    of |τ_c,i|/τ_max,i; ``residual``: the RMS over t ≥ window_start of ‖e/tol‖ (per-DOF
    normalised error). The gradient search ascends a logsumexp-smoothed max with sharpness
    ``temperature``; the exact value is what is reported."""

    kind: Literal["robustness", "peak_input", "residual"] = "robustness"
    window_start: float | None = Field(None, ge=0, allow_inf_nan=False,
                                       description="start of the scored window [s] (default: "
                                       "the controller's predefined bound)")
    temperature: float = Field(20.0, gt=0, le=1e4, allow_inf_nan=False)


class GradientSection(_Strict):
    """Projected gradient ascent (optax Adam) in the unit box, from ``batch`` random starts."""

    learning_rate: float = Field(0.05, gt=0, le=1, allow_inf_nan=False,
                                 description="Adam step in the normalised [0, 1] coordinates")
    share: float = Field(0.5, ge=0, le=1, allow_inf_nan=False,
                         description="fraction of the budget spent on the gradient search "
                         "(the rest: CMA-ES)")
    cost: float | Literal["measured"] = Field(
        "measured", description="simulations one gradient counts as: measured on this machine "
        "(the run then depends on timing), or a number (e.g. the report's measured value) for a "
        "reproducible run")

    @model_validator(mode="after")
    def _cost(self) -> GradientSection:
        if self.cost != "measured" and not (1.0 <= float(self.cost) <= 1000.0):
            raise ValueError(f"cost = {self.cost}: must be \"measured\" or a number of "
                             "simulations in [1, 1000]")
        return self


class CMAESSection(_Strict):
    """CMA-ES (population = ``batch``) started at the best point of the gradient phase."""

    sigma: float = Field(0.25, gt=0, le=1, allow_inf_nan=False,
                         description="initial step size in the normalised coordinates")


class FalsifyFile(_Strict):
    """The validated content of a falsification file."""

    schema_version: int = Field(1, ge=1, le=SCHEMA_VERSION)
    name: str = Field("falsify", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    base: str = Field(description="the base scenario: a preset name or a scenario file")
    plugins: list[str] = []
    seed: int = Field(0, ge=0)
    t_final: float | None = Field(None, gt=0, le=1e6, allow_inf_nan=False)
    log_interval: float = Field(0.05, gt=0, allow_inf_nan=False,
                                description="the grid the objective is scored on [s]")
    budget: int = Field(400, ge=1, le=10_000_000,
                        description="simulations for the search (a gradient evaluation counts "
                        "as its measured cost in simulations); the Monte Carlo baseline gets "
                        "the same")
    batch: int = Field(16, ge=2, le=4096, description="runs per compiled batch: Monte Carlo "
                       "chunk, gradient starts, CMA-ES population")
    search: SearchSection = SearchSection()
    objective: ObjectiveSection = ObjectiveSection()
    gradient: GradientSection = GradientSection()
    cmaes: CMAESSection = CMAESSection()


class Dim(NamedTuple):
    """One searched coordinate: ``table.field[i]`` in [low, high]; ``smooth``: the objective
    is differentiable in it (onsets are not)."""

    name: str
    table: str
    field: str
    index: int | None
    low: float
    high: float
    smooth: bool


@dataclasses.dataclass(frozen=True)
class Falsification:
    """A loaded falsification file: its spec, the base scenario (horizon and log grid applied),
    the searched coordinates, the fixed values (ranges with low = high) and the scored window."""

    spec: FalsifyFile
    base: ScenarioSpec
    dims: tuple[Dim, ...]
    fixed: tuple[Dim, ...]
    window_start: float
    source: str
    plugins: tuple[str, ...] = ()


MISSING = {"base": "required: a falsification searches around a base scenario; name a "
                   "preset (`ptauv scenarios`) or a scenario file"}


def _dims(spec: FalsifyFile) -> list[Dim]:
    out: list[Dim] = []
    s = spec.search
    for table, field, rng, smooth in (
            ("initial", "eta0", s.initial.eta0, True),
            ("fault", "k", s.fault.k, True), ("fault", "tau_a", s.fault.tau_a, True),
            ("fault", "onset", s.fault.onset, False),
            ("disturbance", "phase", s.disturbance.phase, True)):
        if rng is None:
            continue
        for i, (lo, hi) in enumerate(zip(rng.low, rng.high)):
            out.append(Dim(f"{table}.{field}[{i}]", table, field, i, lo, hi, smooth))
    a = s.disturbance.amplitude_scale
    if a is not None:
        out.append(Dim("disturbance.amplitude_scale", "disturbance", "amplitude_scale", None,
                       a.low, a.high, True))
    return out


def falsify_from_dict(raw: dict[str, Any], source: str = "<dict>",
                      where: Path | None = None) -> Falsification:
    """Validate a falsification mapping (``where``: the directory relative paths start from)."""
    plugins = load_file_plugins(raw, where, FalsifyError)
    try:
        spec = FalsifyFile.model_validate(raw)
    except ValidationError as exc:
        raise FalsifyError(format_errors(exc, source, "falsification file",
                                         missing=MISSING)) from None
    try:
        base = load_base(spec.base, where)
    except (ScenarioError, SweepError) as exc:
        raise FalsifyError(f"invalid falsification file {source}: {exc}") from None
    changes: dict[str, Any] = {"log_interval": spec.log_interval}
    if spec.t_final is not None:
        changes["t_final"] = spec.t_final
    try:
        base = base.with_config(**changes)
    except Exception as exc:  # noqa: BLE001 - a ParameterError naming the field
        raise FalsifyError(f"invalid falsification file {source}:\n  {exc}") from None
    dims = _dims(spec)
    searched = tuple(d for d in dims if d.high > d.low)
    fixed = tuple(d for d in dims if d.high == d.low)
    errors = []
    if not searched:
        errors.append("  search: nothing to search (every range has low = high, or none is "
                      "given); give at least one [search.*] range with low < high")
    scn, cfg = base.scenario, base.config
    if (spec.search.disturbance.phase is not None
            or spec.search.disturbance.amplitude_scale is not None) \
            and not hasattr(scn.disturbance, "phase"):
        errors.append(f"  search.disturbance: needs the sinusoidal disturbance; the base has "
                      f"kind = {scn.disturbance.kind!r}")
    window = spec.objective.window_start
    if window is None and spec.objective.kind != "peak_input":
        bound = scn.controller.bound()
        if bound is None:
            errors.append(f"  objective.window_start: required: the controller "
                          f"{scn.controller.kind!r} has no predefined bound to start the window "
                          "at")
        window = bound
    window = 0.0 if window is None else float(window)
    if window >= cfg.t_final:
        errors.append(f"  objective.window_start = {window:g}: must be below the horizon "
                      f"t_final = {cfg.t_final:g} s (nothing would be scored)")
    if scn.thrusters is not None:
        errors.append("  base: scenarios with [thrusters] are not searched yet (the "
                      "allocator's active-set loop has no reverse-mode derivative)")
    if scn.observer.oracle and scn.controller.affine_in_estimate is False:
        errors.append("  base: the oracle observer with a controller that is not affine in "
                      "the estimate solves a fixed-point loop with no reverse-mode derivative")
    theta = [d for d in searched + fixed if d.field == "eta0" and d.index == 3]
    if theta and max(abs(theta[0].low), abs(theta[0].high)) >= np.radians(
            cfg.pitch_limit_deg):
        errors.append("  search.initial.eta0: θ(0) range reaches the pitch limit "
                      f"{cfg.pitch_limit_deg:g}°")
    if errors:
        raise FalsifyError(f"invalid falsification file {source}:\n" + "\n".join(errors))
    return Falsification(spec, base, searched, fixed, window, source, tuple(plugins or ()))


def load_falsify(path: str | Path) -> Falsification:
    """Load and validate a falsification file (its ``base`` may be relative to it)."""
    path = Path(path)
    return falsify_from_dict(read_spec_file(path, "falsification", FalsifyError), str(path),
                             path.parent)
