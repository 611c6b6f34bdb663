"""The sweep file: its schema and loading (base scenario, plugins, grid cells).

A sweep file (TOML) has ``schema_version`` (1; absent means 1), ``name``, ``description``,
``base`` (a preset or a scenario file, relative to the sweep file; required), ``plugins``,
the number of random ``runs`` per grid cell, a ``seed``, ``chunk_size``, optional ``t_final``,
``log_interval`` (metrics grid, default 0.05 s), ``trajectories`` (run ids whose trajectories are
saved), distributions under ``[sample.*]`` and grids under ``[grid]``. Grid choices (controller,
observer, aux) are the registered names, so plugins extend them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from .. import registry
from ..scenario import (
    SCHEMA_VERSION,
    ScenarioError,
    ScenarioSpec,
    parse_scenario,
    preset_names,
    preset_text,
    read_toml,
    validate,
)

RUN_ID_PATTERN = r"^c\d{2,}-s\d{6,}$"


class SweepError(ValueError):
    """An invalid sweep file or an output directory that does not match the sweep."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


Fin = Annotated[float, Field(allow_inf_nan=False)]


def _vec(default: Any, **bounds: Any) -> Any:
    item = Annotated[float, Field(allow_inf_nan=False, **bounds)]
    return Annotated[list[item], Field(min_length=5, max_length=5, default=list(default))]


class UniformVec(_Strict):
    """Independent uniform draws per DOF: low[i] ≤ x[i] ≤ high[i]."""

    low: _vec((0.0,) * 5)  # type: ignore[valid-type]
    high: _vec((0.0,) * 5)  # type: ignore[valid-type]

    @model_validator(mode="after")
    def _ordered(self) -> UniformVec:
        for i, (lo, hi) in enumerate(zip(self.low, self.high)):
            if hi < lo:
                raise ValueError(f"high[{i}] = {hi} is below low[{i}] = {lo}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(np.asarray(self.low), np.asarray(self.high))


class UniformScalar(_Strict):
    low: Fin = 1.0
    high: Fin = 1.0

    @model_validator(mode="after")
    def _ordered(self) -> UniformScalar:
        if self.high < self.low:
            raise ValueError(f"high = {self.high} is below low = {self.low}: need low ≤ high")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


Vec5 = Annotated[list[Fin], Field(min_length=5, max_length=5)]


class InitialSample(_Strict):
    """Initial η: the base's (``fixed``), or uniform in a box / ellipsoidal ball around a centre.

    ``around``: ``"base"`` (the base scenario's η(0)), ``"reference"`` (η_d(0)), or a list of
    centres, one picked uniformly per run. ``half_width`` (box) and ``radius`` (ball semi-axes)
    are per DOF [m, m, m, rad, rad].
    """

    kind: Literal["fixed", "box", "ball"] = "fixed"
    around: Literal["base", "reference"] | list[Vec5] = "base"
    half_width: _vec((0.0,) * 5, ge=0)  # type: ignore[valid-type]
    radius: _vec((0.0,) * 5, ge=0)  # type: ignore[valid-type]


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


FAULT_FIELDS = ("k", "tau_a", "onset", "ramp")


class DisturbanceSample(_Strict):
    """``amplitude_scale``: one uniform factor per run multiplying the base disturbance."""

    amplitude_scale: UniformScalar | None = None


class ModelSample(_Strict):
    """Uniform draws of the controller's model errors [%] (:class:`~ptauv.model.mismatch.
    ModelMismatch`): per DOF for each coefficient group, one scalar for z_B. An absent field
    keeps the base's value (0 % when the base has no ``[controller_model]``)."""

    added_mass: UniformVec | None = None
    linear_damping: UniformVec | None = None
    quadratic_damping: UniformVec | None = None
    z_B: UniformScalar | None = None

    @model_validator(mode="after")
    def _range(self) -> ModelSample:
        for name in MODEL_FIELDS:
            u = getattr(self, name)
            if u is None:
                continue
            lo = min(u.low) if isinstance(u, UniformVec) else u.low
            hi = max(u.high) if isinstance(u, UniformVec) else u.high
            if lo <= -100 or hi > 1000:
                raise ValueError(f"{name} must be drawn within (−100, 1000] %: a model "
                                 "coefficient keeps its sign")
        return self

    def any(self) -> bool:
        return any(getattr(self, n) is not None for n in MODEL_FIELDS)


MODEL_FIELDS = ("added_mass", "linear_damping", "quadratic_damping", "z_B")


class SampleSection(_Strict):
    initial: InitialSample = InitialSample()
    fault: FaultSample = FaultSample()
    disturbance: DisturbanceSample = DisturbanceSample()
    controller_model: ModelSample = ModelSample()


Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]


def _registered(kind: str) -> Any:
    def check(values: list[str]) -> list[str]:
        allowed = registry.names(kind)
        for v in values:
            if v not in allowed:
                raise ValueError(f"'{v}' is not a registered {kind}; allowed: "
                                 f"{', '.join(allowed)}")
        return values
    return Annotated[list[str], AfterValidator(check)]


class GridSection(_Strict):
    """Full-factorial grid; an empty list keeps the base's choice. ``T_c`` is the predefined
    bound [s] (sliding mode: T_s + T_f, split kept; backstepping: √2·T_c1): every controller
    that accepts a ``T_c`` input."""

    T_c: list[Pos] = []
    controller: _registered("controller") = []  # type: ignore[valid-type]
    observer: _registered("observer") = []  # type: ignore[valid-type]
    aux: _registered("aux") = []  # type: ignore[valid-type]


class SweepFile(_Strict):
    """The validated content of a sweep file."""

    schema_version: int = Field(1, ge=1, le=SCHEMA_VERSION)
    name: str = Field("sweep", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    base: str = Field(description="the base scenario: a preset name or a scenario file")
    plugins: list[str] = []
    runs: int = Field(100, ge=1, le=10_000_000, description="random runs per grid cell")
    seed: int = Field(0, ge=0)
    chunk_size: int = Field(200, ge=1, le=100_000)
    t_final: float | None = Field(None, gt=0, le=1e6, allow_inf_nan=False,
                                  description="override the base horizon [s]")
    log_interval: float = Field(0.05, gt=0, allow_inf_nan=False,
                                description="metrics/trajectory sampling [s]")
    trajectories: list[Annotated[str, Field(pattern=RUN_ID_PATTERN)]] = Field(
        [], description="run ids (cNN-sNNNNNN) whose trajectories are saved")
    sample: SampleSection = SampleSection()
    grid: GridSection = GridSection()


def grid_cells(spec: SweepFile, base: ScenarioSpec) -> tuple[tuple[dict[str, Any],
                                                                   ScenarioSpec], ...]:
    """The grid cells: (grid values, the cell's validated scenario)."""
    import itertools

    g = spec.grid
    axes = [("controller", g.controller), ("T_c", g.T_c), ("observer", g.observer),
            ("aux", g.aux)]
    present = [(k, v) for k, v in axes if v]
    cells = []
    base_dict = base.to_dict()
    for combo in itertools.product(*[v for _, v in present]) if present else [()]:
        values = dict(zip([k for k, _ in present], combo))
        d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base_dict.items()}
        ctrl = d["controller"]
        if "controller" in values and values["controller"] != ctrl["kind"]:
            ctrl = d["controller"] = {"kind": values["controller"]}
        ctrl_cls = registry.get("controller", ctrl["kind"])
        if "T_c" in values:
            if "T_c" not in ctrl_cls.file_inputs:
                raise SweepError(f"grid.T_c: controller '{ctrl['kind']}' has no predefined "
                                 "bound T_c to set")
            ctrl["T_c"] = values["T_c"]
        if "aux" in values:
            ctrl["aux"] = values["aux"]
        if "observer" in values and values["observer"] != d["observer"]["kind"]:
            d["observer"] = {"kind": values["observer"]}
        try:
            cell = validate(d, f"grid cell {values}", base.plugins)
        except ScenarioError as exc:
            raise SweepError(str(exc)) from None
        cells.append((values, cell))
    return tuple(cells)


def load_base(ref: str, where: Path | None) -> ScenarioSpec:
    """The sweep's base scenario (a preset, or a file relative to the sweep file)."""
    import tomllib

    if ref in preset_names():
        return parse_scenario(tomllib.loads(preset_text(ref)), f"base '{ref}'",
                              inputs=(f"preset:{ref}",))
    path = (where / ref) if where is not None else Path(ref)
    if not path.is_file():
        raise SweepError(f"base = '{ref}' is neither a preset ({', '.join(preset_names())}) "
                         "nor a file")
    return parse_scenario(read_toml(path), f"base '{ref}'", path.parent, inputs=(str(path),))


MISSING = {"base": "required: a sweep samples around a base scenario; name a preset "
                   "(`ptauv scenarios`) or a scenario file"}
"""What a sweep file's required keys mean, for the message when one is missing."""


def format_errors(exc: ValidationError, source: str, what: str = "sweep", prefix: str = "",
                  missing: dict[str, str] | None = None) -> str:
    """One line per error: the field's dotted path (under ``prefix``), the value given and what
    is allowed; ``missing`` explains required keys (sweep and compare files share this)."""
    missing = MISSING if missing is None else missing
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
    """The TOML of a sweep, compare, falsification or tuning file ``path``: ``error`` (with the
    message naming the file) when it is missing or not valid TOML."""
    path = Path(path)
    if not path.is_file():
        raise error(f"no {what} file '{path}'")
    try:
        return read_toml(path, what)
    except ScenarioError as exc:
        raise error(str(exc)) from None


def load_file_plugins(raw: dict[str, Any], where: Path | None, error: type[Exception]) -> Any:
    """Load a sweep or compare file's ``plugins`` before its schema is checked (a malformed
    list is left for the schema to report); a plugin that fails raises ``error``."""
    from .. import registry

    plugins = raw.get("plugins", [])
    if isinstance(plugins, list) and all(isinstance(p, str) for p in plugins):
        try:
            plugins = registry.load_plugins(plugins, where)
        except registry.RegistryError as exc:
            raise error(str(exc)) from None
    return plugins


def check_pitch_range(spec: SweepFile, base: ScenarioSpec,
                      reference_centres: list[np.ndarray]) -> None:
    """Reject sampling that could start a run at |θ(0)| ≥ 90° (J is singular there)."""
    ini = spec.sample.initial
    if ini.kind == "fixed":
        return
    spread = ini.half_width[3] if ini.kind == "box" else ini.radius[3]
    field = "half_width[3]" if ini.kind == "box" else "radius[3]"
    if isinstance(ini.around, list):
        centres = [c[3] for c in ini.around]
    elif ini.around == "reference":
        centres = [float(c[3]) for c in reference_centres]
    else:
        centres = [float(np.asarray(base.scenario.eta0)[3])]
    worst = max(abs(c) for c in centres) + spread
    if worst >= math.pi / 2:
        raise SweepError(f"sample.initial.{field} = {spread}: initial pitch could reach "
                         f"{math.degrees(worst):.1f}° around θ = {max(centres, key=abs):.4f} rad; "
                         "allowed |θ(0)| < 90° (J(η) is singular at cos θ = 0)")
