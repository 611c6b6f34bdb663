"""The sweep file: its schema and loading (base scenario, plugins, grid cells).

A sweep file (TOML) has the study header (:class:`ptauv.study.StudyHeader`: ``schema_version``,
``name``, ``description``, ``plugins``, ``seed``, ``t_final``, ``log_interval``, default 0.05 s)
and ``base`` (a preset or a scenario file, relative to the sweep file; required), the number of
random ``runs`` per grid cell, ``chunk_size``, ``trajectories`` (run ids whose trajectories are
saved), distributions under ``[sample.*]`` and grids under ``[grid]``.

The ``[sample.*]`` tables are those of the base scenario's blocks: ``[sample.initial]`` (a box
or ball of initial states), and one table per block with parameters declared ``sample=True``
(``[sample.fault]``: k, tau_a, onset, ramp; ``[sample.disturbance]``: amplitude_scale;
``[sample.controller_model]``: the model errors), each parameter a ``{low, high}`` range checked
against its declared range. Grid choices (controller, observer, aux) are the registered names,
so plugins extend them.
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, Field, ValidationError

from .. import registry
from ..blocks import ParameterError
from ..scenario import ScenarioError, ScenarioSpec, validate
from ..schema import Strict
from ..sim.scenario import Scenario, check_initial_pitch
from ..study import BasedStudy, Fin, Precision, format_errors, precision_field, ranges_model

RUN_ID_PATTERN = r"^c\d{2,}-s\d{6,}$"


class SweepError(ValueError):
    """An invalid sweep file or an output directory that does not match the sweep."""


VecDof = Annotated[list[Fin], Field(min_length=1)]
"""One value per DOF of the base scenario's vehicle (the length is checked against it)."""


def _vec0(**bounds: Any) -> Any:
    item = Annotated[float, Field(allow_inf_nan=False, **bounds)]
    return Annotated[list[item] | None, Field(min_length=1, default=None)]


class InitialSample(Strict):
    """Initial η: the base's (``fixed``), or uniform in a box / ellipsoidal ball around a centre.

    ``around``: ``"base"`` (the base scenario's η(0)), ``"reference"`` (η_d(0)), or a list of
    centres, one picked uniformly per run. ``half_width`` (box) and ``radius`` (ball semi-axes)
    are per DOF of the vehicle ([m, m, m, rad, rad] for the paper's; 0 when not given).
    """

    kind: Literal["fixed", "box", "ball"] = "fixed"
    around: Literal["base", "reference"] | list[VecDof] = "base"
    half_width: _vec0(ge=0)  # type: ignore[valid-type]
    radius: _vec0(ge=0)  # type: ignore[valid-type]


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


class GridSection(Strict):
    """Full-factorial grid; an empty list keeps the base's choice. ``T_c`` is the predefined
    bound [s] (sliding mode: T_s + T_f, split kept; backstepping: √2·T_c1): every controller
    that accepts a ``T_c`` input."""

    T_c: list[Pos] = []
    controller: _registered("controller") = []  # type: ignore[valid-type]
    observer: _registered("observer") = []  # type: ignore[valid-type]
    aux: _registered("aux") = []  # type: ignore[valid-type]


class SweepFile(BasedStudy):
    """The validated content of a sweep file (``sample``: the raw tables, checked against the
    base scenario's blocks by :func:`sample_section`)."""

    name: str = Field("sweep", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    runs: int = Field(100, ge=1, le=10_000_000, description="random runs per grid cell")
    chunk_size: int = Field(200, ge=1, le=100_000)
    precision: Precision | None = precision_field()
    trajectories: list[Annotated[str, Field(pattern=RUN_ID_PATTERN)]] = Field(
        [], description="run ids (cNN-sNNNNNN) whose trajectories are saved")
    sample: dict[str, Any] = {}
    grid: GridSection = GridSection()


def sample_section(raw: Any, scn: Scenario, source: str, what: str = "sweep",
                   prefix: str = "sample") -> BaseModel:
    """The ``[sample.*]`` tables validated against the blocks of ``scn`` (the sweep's base):
    ``initial`` and one table per block with ``sample=True`` parameters."""
    model = ranges_model(scn, "sample", (("initial", InitialSample),))
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise SweepError(format_errors(exc, source, what, prefix)) from None


def any_draws(sample: BaseModel) -> bool:
    """Whether a sample section draws anything (otherwise every run is the base itself)."""
    if sample.initial.kind != "fixed":
        return True
    return any(v is not None for name in type(sample).model_fields if name != "initial"
               for v in dict(getattr(sample, name)).values())


def grid_cells(spec: SweepFile, base: ScenarioSpec) -> tuple[tuple[dict[str, Any],
                                                                   ScenarioSpec], ...]:
    """The grid cells: (grid values, the cell's validated scenario)."""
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


def initial_spread(ini: InitialSample, n: int) -> Any:
    """The box half-widths or ball semi-axes of ``ini`` (zeros when not given), ``n`` values."""
    import numpy as np

    v = ini.half_width if ini.kind == "box" else ini.radius
    return np.zeros(n) if v is None else np.asarray(v, dtype=float)


def check_initial_lengths(sample: BaseModel, base: ScenarioSpec, where: str = "") -> None:
    """``sample.initial``'s vectors have one value per DOF of the base scenario's vehicle."""
    from ..sim.scenario import check_length

    ini, veh = sample.initial, base.scenario.vehicle
    for name in ("half_width", "radius"):
        if getattr(ini, name) is not None:
            check_length(f"{where}sample.initial.{name}", getattr(ini, name), veh)
    if isinstance(ini.around, list):
        for i, c in enumerate(ini.around):
            check_length(f"{where}sample.initial.around[{i}]", c, veh)


def check_pitch_range(sample: BaseModel, base: ScenarioSpec, reference_centres: list[Any],
                      where: str = "") -> None:
    """Reject sampling that could start a run at or beyond the pitch limit (the scenario's own
    rule, :func:`ptauv.sim.scenario.check_initial_pitch`, applied to the largest |θ(0)| the
    draws can reach)."""
    import numpy as np

    ini = sample.initial
    if ini.kind == "fixed":
        return
    veh = base.scenario.vehicle
    n, pi = type(veh).n_dof(), type(veh).pitch_index
    name = "half_width" if ini.kind == "box" else "radius"
    spread = initial_spread(ini, n)[pi]
    field = f"{name}[{pi}]"
    if isinstance(ini.around, list):
        centres = [c[pi] for c in ini.around]
    elif ini.around == "reference":
        centres = [float(c[pi]) for c in reference_centres]
    else:
        centres = [float(np.asarray(base.scenario.eta0)[pi])]
    worst = max(abs(c) for c in centres) + spread
    try:
        check_initial_pitch(worst, base.config.pitch_limit_deg, f"{where}sample.initial.{field}")
    except ParameterError as exc:
        centre = max(centres, key=abs)
        raise SweepError(f"{where}sample.initial.{field} = {spread}: the initial pitch could "
                         f"reach {math.degrees(worst):.1f}° around θ = {centre:.4f} rad; "
                         f"allowed {exc.allowed} ({exc.why})") from None
