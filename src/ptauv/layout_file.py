"""Thruster layout files (TOML), validated with messages that name the field.

Either a list of thrusters::

    name = "auv8"
    [[thruster]]
    name = "stern_port"
    position = [-0.70, -0.06, 0.0]   # m, body frame (x forward, y starboard, z down)
    direction = [1.0, 0.0, 0.0]      # unit vector
    f_min = -30.0                    # N (reverse)
    f_max = 45.0                     # N
    time_constant = 0.1              # s, optional (first-order thrust response)
    rate_limit = 200.0               # N/s, optional

or an allocation matrix (rows surge, sway, heave, pitch, yaw; one column per thruster)::

    matrix = [[1, 1, 0], [0, 0, 1], ...]
    f_min = [-30, -30, -50]
    f_max = [45, 45, 50]

Optional keys: ``dofs`` (5, the paper's vehicle, the default; or 6: the layout is for a 6-DOF
vehicle, and ``ptauv thrusters`` analyses its roll row too; a matrix then has 6 rows, roll
before pitch) and ``tau_max`` (the per-DOF box ``ptauv thrusters`` analyses, one value per
DOF; default the paper's τ_max, which exists for 5 DOFs only). In a scenario the vehicle
decides: a thruster list is used with all six rows on a 6-DOF vehicle and refused on the 5-DOF
one when it makes a roll moment.

Shipped layouts (``ptauv thrusters auv8``) live in ``ptauv/layouts``.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, create_model, model_validator

from .blocks import spec_of
from .model.thrusters import (
    Thruster,
    ThrusterError,
    ThrusterLayout,
    ThrusterSystem,
    first_duplicate,
)
from .schema import Strict
from .toml_io import read_toml

Fin = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[Fin], Field(min_length=3, max_length=3)]
Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class ThrusterEntry(Strict):
    name: str = Field(min_length=1)
    position: Vec3 = Field(description="position in the body frame [m]")
    direction: Vec3 = Field(description="unit thrust direction")
    f_min: Fin = Field(description="lowest thrust [N] (negative: reverse)")
    f_max: Fin = Field(description="highest thrust [N]")
    time_constant: Pos | None = Field(None, description="first-order time constant [s]")
    rate_limit: Pos | None = Field(None, description="thrust rate limit [N/s]")


class LayoutFile(Strict):
    name: str = "layout"
    description: str = ""
    dofs: Literal[5, 6] = Field(5, description="the DOFs of the vehicle the layout is for")
    tau_max: list[Annotated[float, Field(gt=0, allow_inf_nan=False)]] | None = Field(
        None, description="the per-DOF box ptauv thrusters analyses [N, N·m]")
    thruster: list[ThrusterEntry] = []
    matrix: list[list[Fin]] | None = None
    f_min: list[Fin] | None = None
    f_max: list[Fin] | None = None

    @model_validator(mode="after")
    def _one_form(self) -> LayoutFile:
        if bool(self.thruster) == (self.matrix is not None):
            raise ValueError("give either [[thruster]] tables or matrix (with f_min, f_max), "
                             "not both and not neither")
        if self.matrix is not None and (self.f_min is None or self.f_max is None):
            raise ValueError("matrix needs f_min and f_max (one value per column)")
        if self.tau_max is not None and len(self.tau_max) != self.dofs:
            raise ValueError(f"tau_max has {len(self.tau_max)} values; the layout is for "
                             f"{self.dofs} DOFs (dofs = {self.dofs}): one per DOF")
        return self


def layout_names() -> list[str]:
    """The shipped layouts."""
    files = resources.files("ptauv") / "layouts"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def layout_from_dict(raw: dict[str, Any], source: str = "<dict>", n_dof: int | None = None
                     ) -> ThrusterLayout:
    """Validate a layout mapping (:class:`ThrusterError` naming the field on failure) for a
    vehicle of ``n_dof`` DOFs (None: the file's ``dofs``)."""
    try:
        spec = LayoutFile.model_validate(raw)
    except ValidationError as exc:
        lines = [f"invalid thruster layout {source}:"]
        for err in exc.errors():
            loc = ".".join(str(x) for x in err["loc"])
            msg = err["msg"].removeprefix("Value error, ")
            lines.append(f"  {loc or 'layout'} = {err.get('input')!r}: {msg}")
        raise ThrusterError("\n".join(lines)) from None
    n = spec.dofs if n_dof is None else n_dof
    box = tuple(spec.tau_max) if spec.tau_max is not None and n == spec.dofs else None
    try:
        if spec.matrix is not None:
            lay = ThrusterLayout.from_matrix(spec.matrix, spec.f_min or [], spec.f_max or [],
                                             n_dof=n)
        else:
            lay = ThrusterLayout.from_thrusters([
                Thruster(t.name, tuple(t.position), tuple(t.direction), t.f_min, t.f_max,
                         t.time_constant, t.rate_limit) for t in spec.thruster], n_dof=n)
    except ThrusterError as exc:
        raise ThrusterError(f"invalid thruster layout {source}: {exc}") from None
    return dataclasses.replace(lay, tau_max=box)


def load_layout(ref: str | Path, n_dof: int | None = None) -> ThrusterLayout:
    """A shipped layout by name, or a layout file, for a vehicle of ``n_dof`` DOFs (None: the
    file's ``dofs``)."""
    import tomllib

    if str(ref) in layout_names():
        text = (resources.files("ptauv") / "layouts" / f"{ref}.toml").read_text()
        return layout_from_dict(tomllib.loads(text), f"'{ref}'", n_dof)
    path = Path(ref)
    if not path.is_file():
        raise ThrusterError(f"no layout file or shipped layout named '{ref}'; shipped: "
                            f"{', '.join(layout_names())}")
    return layout_from_dict(read_toml(path, "layout", ThrusterError), str(path), n_dof)


# ---------------------------------------------------------------------------------------------
# the [thrusters] table of a scenario file
# ---------------------------------------------------------------------------------------------
FloatList = list[Fin]


FAULT_FIELDS = ("loss", "bias", "stuck", "stuck_value", "onset", "ramp")
"""``[thrusters.fault]``: per-thruster fault lists (their ranges are ThrusterSystem's)."""
PER_THRUSTER = ("time_constant", "rate_limit", "weight")
"""``[thrusters]`` lists with one value per thruster (ranges from ThrusterSystem)."""


def _declared(name: str, per_thruster: bool = True) -> tuple[Any, Any]:
    """A ``[thrusters]`` key typed from :class:`~ptauv.model.thrusters.ThrusterSystem`'s own
    declaration of it (one range, written once)."""
    spec = spec_of(next(f for f in dataclasses.fields(ThrusterSystem) if f.name == name))
    desc = spec.doc + (f" [{spec.unit_text()}]" if spec.unit_text() else "")
    elem = Annotated[float, Field(allow_inf_nan=False, **spec.bounds())]
    if per_thruster or spec.dof:  # per thruster, or per DOF of the vehicle (checked later)
        return list[elem] | None, Field(None, description=desc)
    if spec.size:
        return (Annotated[list[elem], Field(min_length=spec.size, max_length=spec.size)],
                Field(list(spec.default), description=desc))
    return elem, Field(spec.default, description=desc)


ThrusterFaultTable = create_model(
    "ThrusterFaultTable", __base__=Strict, __doc__="``[thrusters.fault]``: per-thruster lists "
    "(n values; absent: no fault).", **{n: _declared(n) for n in FAULT_FIELDS})


class _LayoutChoice(Strict):
    layout: str | None = Field(None, description="a shipped layout (auv8) or a layout file")
    thruster: list[ThrusterEntry] = []
    matrix: list[list[Fin]] | None = None
    f_min: FloatList | None = None
    f_max: FloatList | None = None
    names: list[str] | None = None
    fault_aware: bool = False

    @model_validator(mode="after")
    def _one_layout(self) -> _LayoutChoice:
        given = [self.layout is not None, bool(self.thruster), self.matrix is not None]
        if sum(given) != 1:
            raise ValueError("give exactly one of layout = \"NAME or FILE\", "
                             "[[thrusters.thruster]] tables, or matrix (with f_min, f_max)")
        return self


ThrustersTable = create_model(
    "ThrustersTable", __base__=_LayoutChoice, __doc__="``[thrusters]``: a layout (``layout`` = "
    "a shipped name or a file, or inline ``[[thrusters.thruster]]`` / ``matrix``), allocation "
    "weights, fault awareness, faults (the values' ranges are ThrusterSystem's).",
    **{n: _declared(n) for n in PER_THRUSTER},
    priority=_declared("priority", per_thruster=False),
    detection_delay=_declared("detection_delay", per_thruster=False),
    fault=(ThrusterFaultTable, Field(default_factory=ThrusterFaultTable)))


def thruster_system(raw: Any, source: str = "[thrusters]", n_dof: int = 5) -> Any:
    """The :class:`~ptauv.model.thrusters.ThrusterSystem` of a scenario's ``[thrusters]``
    table for a vehicle of ``n_dof`` DOFs (:class:`ThrusterError` naming the field)."""
    import numpy as np

    from .blocks import ParameterError

    if not isinstance(raw, dict):
        raise ThrusterError(f"  thrusters = {raw!r}: must be a table ([thrusters])")
    try:
        t = ThrustersTable.model_validate(raw)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = ".".join(["thrusters", *(str(x) for x in err["loc"])])
            msg = err["msg"].removeprefix("Value error, ")
            lines.append(f"  {loc} = {err.get('input')!r}: {msg}")
        raise ThrusterError("\n".join(lines)) from None
    if t.layout is not None:
        lay = load_layout(t.layout)  # for the DOFs it declares: it must be the vehicle's
        if lay.n_dof != n_dof:
            fits = [n for n in layout_names() if load_layout(n).n_dof == n_dof]
            raise ThrusterError(
                f"  thrusters.layout = {t.layout!r}: a layout for a vehicle of {lay.n_dof} "
                f"DOFs (its dofs = {lay.n_dof}), but this vehicle has {n_dof} DOFs; choose a "
                f"layout whose dofs = {n_dof}"
                + (f" (shipped: {', '.join(fits)})" if fits else "")
                + f" or a vehicle of {lay.n_dof} DOFs"
                + (' ([vehicle] kind = "rigid6")' if lay.n_dof == 6 else ""))
    else:
        lay = layout_from_dict({k: v for k, v in (("thruster", [e.model_dump() for e in
                                                                t.thruster] or None),
                                                  ("matrix", t.matrix), ("f_min", t.f_min),
                                                  ("f_max", t.f_max)) if v is not None},
                               "[thrusters]", n_dof)
    if t.priority is not None and len(t.priority) != n_dof:
        raise ThrusterError(f"  thrusters.priority = {t.priority!r}: {n_dof} values, one per "
                            "DOF of the vehicle")
    n = lay.n
    if t.names is not None:
        if len(t.names) != n:
            raise ThrusterError(f"  thrusters.names = {t.names!r}: {n} names, one per thruster")
        import dataclasses

        dup = first_duplicate(t.names)
        if dup is not None:
            raise ThrusterError(f"  thrusters.names = {list(t.names)!r}: the name {dup[1]!r} is "
                                "given twice; each thruster needs a name of its own")
        lay = dataclasses.replace(lay, names=tuple(t.names))
    priority = np.ones(n_dof) if t.priority is None else np.asarray(t.priority, dtype=float)
    kw: dict[str, Any] = {"priority": priority, "fault_aware": t.fault_aware,
                          "detection_delay": t.detection_delay}
    for name in ("weight", "time_constant", "rate_limit"):
        v = getattr(t, name)
        if v is not None:
            kw[name] = np.asarray(v, dtype=float)
    for name in FAULT_FIELDS:
        v = getattr(t.fault, name)
        if v is not None:
            kw[name] = np.asarray(v, dtype=float)
    if "time_constant" in kw or "rate_limit" in kw:
        tc = kw.get("time_constant", np.zeros(n))
        rl = kw.get("rate_limit", np.zeros(n))
        kw["dynamics"] = bool(np.any(np.asarray(tc) > 0) or np.any(np.asarray(rl) > 0))
    try:
        return ThrusterSystem.from_layout(lay, **kw)
    except ParameterError as exc:
        field = exc.field if exc.field.startswith("thrusters.") else f"thrusters.{exc.field}"
        where = {"loss", "bias", "stuck", "stuck_value", "onset", "ramp"}
        short = field.split(".", 1)[1]
        if short in where:
            field = f"thrusters.fault.{short}"
        raise ThrusterError(f"  {field} = " + str(exc).split(" = ", 1)[1]) from None


def thrusters_table(th: Any) -> dict[str, Any]:
    """The resolved ``[thrusters]`` table of a :class:`ThrusterSystem` (inline matrix form, so
    ``ptauv show`` output runs on its own)."""
    import numpy as np

    lst = lambda a: (np.asarray(a, dtype=float) + 0.0).tolist()  # noqa: E731  (no -0.0)
    out: dict[str, Any] = {
        "matrix": lst(th.B), "f_min": lst(th.f_min), "f_max": lst(th.f_max),
        "names": list(th.names) or [f"T{j + 1}" for j in range(th.n)],
        "priority": lst(th.priority), "weight": lst(th.weight),
        "time_constant": lst(th.time_constant), "rate_limit": lst(th.rate_limit),
        "fault_aware": bool(th.fault_aware), "detection_delay": float(th.detection_delay),
        "fault": {k: lst(getattr(th, k)) for k in ("loss", "bias", "stuck", "stuck_value",
                                                   "onset", "ramp")},
    }
    return out


def render_layout(name: str, lay: ThrusterLayout, tau_max: Any, failures: int) -> str:
    """``ptauv thrusters``: the allocation matrix, the thrust limits, λ* and the per-DOF axis
    intercepts, healthy and after every failure of up to ``failures`` thrusters (plain text:
    tables must not wrap). ``tau_max``: the box, one value per row of the layout's B."""
    import numpy as np

    from .model.attainability import failure_table
    from .model.thrusters import ROW_NAMES, ROW_SYMBOLS

    tau_max = np.asarray(tau_max, dtype=float)
    m = lay.n_dof
    sym = ROW_SYMBOLS[m]
    forces = ", ".join(sym[:3])
    moments = ", ".join(sym[3:])
    L = [f"layout {name}: {lay.n} thrusters, {m} DOFs; box tau_max = {tau_max.tolist()} "
         f"({forces} [N]; {moments} [N·m])"]
    w = max(8, *(len(nm) for nm in lay.names))
    L.append(f"\nB (rows {' '.join(sym)}; columns: thrusters; force or moment per N of thrust):")
    L.append(" " * 9 + " ".join(f"{nm:>{w}}" for nm in lay.names))
    for i, r in enumerate(ROW_NAMES[m]):
        L.append(f"{r:<9}" + " ".join(f"{v + 0.0:>{w}.3f}" for v in lay.B[i]))
    L.append(f"{'f_min':<9}" + " ".join(f"{v:>{w}.1f}" for v in lay.f_min))
    L.append(f"{'f_max':<9}" + " ".join(f"{v:>{w}.1f}" for v in lay.f_max))
    L.append("\nλ*: the largest λ with the box λ·[−tau_max, tau_max] attainable (0: a DOF is "
             "under-actuated);\nintercepts: the largest λ with ∓λ·tau_max,i·e_i attainable, "
             "the other DOFs at zero")
    rows = failure_table(lay, tau_max, failures)
    fw = max(14, *(len(", ".join(r["failed"])) for r in rows))
    L.append(f"\n{'failed':<{fw}} rank  lambda*  " + "  ".join(f"{d + ' −/+':>11}"
                                                           for d in sym))
    for row in rows:
        ic = row["intercepts"]
        L.append(f"{', '.join(row['failed']) or 'none (healthy)':<{fw}} {row['rank']:>4}  "
                 f"{row['lambda_star']:>7.3f}  "
                 + "  ".join(f"{ic[i, 0]:>5.2f}/{ic[i, 1]:<5.2f}" for i in range(m)))
    return "\n".join(L)
