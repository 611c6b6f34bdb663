"""Falsification files: the base scenario, the ranges searched, the objective and the budget.

Same family as sweep files (``base``, ``plugins``, ``seed``, ``t_final``, ``log_interval``,
ranges as ``{ low = …, high = … }``); validated with messages that name the field and the
allowed range.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Literal, NamedTuple

from pydantic import Field, ValidationError, model_validator

from .. import registry
from ..blocks import ParameterError
from ..scenario import ScenarioSpec
from ..schema import Strict
from ..sim.scenario import check_initial_pitch, study_tables
from ..study import (
    BasedStudy,
    format_errors,
    gradient_precision_error,
    load_base,
    load_file_plugins,
    missing_base,
    ranges_model,
    read_spec_file,
    with_horizon,
)
from ..sweep.spec import SweepError


class FalsifyError(SweepError):
    """An invalid falsification file (or a base scenario the search cannot use)."""


class ObjectiveSection(Strict):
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


class GradientSection(Strict):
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


class CMAESSection(Strict):
    """CMA-ES (population = ``batch``) started at the best point of the gradient phase."""

    sigma: float = Field(0.25, gt=0, le=1, allow_inf_nan=False,
                         description="initial step size in the normalised coordinates")


class FalsifyFile(BasedStudy):
    """The validated content of a falsification file (``search``: the raw ``[search.*]``
    tables, checked against the base scenario's blocks)."""

    name: str = Field("falsify", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    budget: int = Field(400, ge=1, le=10_000_000,
                        description="simulations for the search (a gradient evaluation counts "
                        "as its measured cost in simulations); the Monte Carlo baseline gets "
                        "the same")
    batch: int = Field(16, ge=2, le=4096, description="runs per compiled batch: Monte Carlo "
                       "chunk, gradient starts, CMA-ES population")
    search: dict[str, Any] = {}
    objective: ObjectiveSection = ObjectiveSection()
    gradient: GradientSection = GradientSection()
    cmaes: CMAESSection = CMAESSection()


class Dim(NamedTuple):
    """One searched coordinate: ``table.field[i]`` in [low, high]; ``path``: the block's place
    in the scenario; ``smooth``: the objective is differentiable in it (onsets are not)."""

    name: str
    table: str
    field: str
    index: int | None
    low: float
    high: float
    smooth: bool
    path: tuple[str, ...] = ()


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


MISSING = missing_base("falsification")


def _dims(search: Any, base: ScenarioSpec) -> list[Dim]:
    """Every coordinate the ``[search.*]`` tables give, in the scenario's field order (the
    blocks' declarations: ``search="smooth"`` or ``"step"``)."""
    out: list[Dim] = []
    for table in study_tables(base.scenario, "search"):
        section = getattr(search, table.table)
        for name, spec in table.params:
            rng = getattr(section, name)
            if rng is None:
                continue
            smooth = spec.search == "smooth"
            if spec.size is None:
                out.append(Dim(f"{table.table}.{name}", table.table, name, None, rng.low,
                               rng.high, smooth, table.path))
                continue
            for i, (lo, hi) in enumerate(zip(rng.low, rng.high)):
                out.append(Dim(f"{table.table}.{name}[{i}]", table.table, name, i, lo, hi,
                               smooth, table.path))
    return out


@registry.with_consent
def falsify_from_dict(raw: dict[str, Any], source: str = "<dict>",
                      where: Path | None = None) -> Falsification:
    """Validate a falsification mapping (``where``: the directory relative paths start from)."""
    plugins = load_file_plugins(raw, where, FalsifyError)
    try:
        spec = FalsifyFile.model_validate(raw)
    except ValidationError as exc:
        raise FalsifyError(format_errors(exc, source, "falsification file",
                                         missing=MISSING)) from None
    base = load_base(spec.base, where, FalsifyError)
    base = with_horizon(base, spec, source, "falsification file", FalsifyError)
    try:
        search = ranges_model(base.scenario, "search").model_validate(spec.search)
    except ValidationError as exc:
        raise FalsifyError(format_errors(exc, source, "falsification file", "search") + (
            "\n  (searchable here: " + ", ".join(
                f"search.{t.table}.{n}" for t in study_tables(base.scenario, "search")
                for n, _ in t.params) + ")")) from None
    dims = _dims(search, base)
    searched = tuple(d for d in dims if d.high > d.low)
    fixed = tuple(d for d in dims if d.high == d.low)
    errors = []
    if not searched:
        errors.append("  search: nothing to search (every range has low = high, or none is "
                      "given); give at least one [search.*] range with low < high")
    g = spec.gradient
    if g.share > 0 and any(d.smooth for d in searched):
        per = 1.0 if g.cost == "measured" else float(g.cost)  # a gradient costs ≥ 1 simulation
        need = 2 * spec.batch * per
        if g.share * spec.budget < need:
            errors.append(f"  budget = {spec.budget}: the gradient phase (gradient.share = "
                          f"{g.share:g}) needs at least 2 iterations × batch {spec.batch} × "
                          f"{per:g} simulation(s) per gradient = {need:g} simulations; raise "
                          f"budget to at least {need / g.share:.0f}, lower batch, or set "
                          "gradient.share = 0 (CMA-ES only)")
    scn, cfg = base.scenario, base.config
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
    if (line := gradient_precision_error(cfg, "falsifier")) is not None:
        errors.append(line)
    if scn.thrusters is not None:
        errors.append("  base: scenarios with [thrusters] are not searched yet (the "
                      "allocator's active-set loop has no reverse-mode derivative)")
    if scn.observer.oracle and scn.controller.affine_in_estimate is False:
        errors.append("  base: the oracle observer with a controller that is not affine in "
                      "the estimate solves a fixed-point loop with no reverse-mode derivative")
    pi = type(scn.vehicle).pitch_index
    theta = [d for d in searched + fixed if d.field == "eta0" and d.index == pi]
    if theta:
        try:
            check_initial_pitch(max(abs(theta[0].low), abs(theta[0].high)),
                                cfg.pitch_limit_deg, f"search.initial.eta0[{pi}]")
        except ParameterError as exc:
            errors.append(f"  {exc}")
    if errors:
        raise FalsifyError(f"invalid falsification file {source}:\n" + "\n".join(errors))
    return Falsification(spec, base, searched, fixed, window, source, tuple(plugins or ()))


@registry.with_consent
def load_falsify(path: str | Path) -> Falsification:
    """Load and validate a falsification file (its ``base`` may be relative to it)."""
    path = Path(path)
    return falsify_from_dict(read_spec_file(path, "falsification", FalsifyError), str(path),
                             path.parent)
