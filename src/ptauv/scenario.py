"""TOML scenario files, validated by pydantic (unknown keys rejected), and the shipped presets.

A scenario file has the tables ``[simulation]``, ``[vehicle]``, ``[actuator]`` (with
``[actuator.fault]``), ``[disturbance]``, ``[reference]``, ``[initial]``, ``[controller]``,
``[observer]`` and ``[metrics]``, plus top-level ``name``, ``description`` and optionally
``base`` — a preset name or a path (relative to the file) whose values this file overrides
(tables merge key by key; a table that names a different ``kind`` replaces the base's table).
Every table and key is optional; defaults are the paper's Case 1 (SPEC sections 2–7).
"""

from __future__ import annotations

import copy
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model

from . import _toml
from ._pytree import ParameterError
from .actuators import PAPER_TAU_MAX, ActuatorParams, FaultSchedule
from .controllers import ComputedTorquePD, PTBackstepping, PTSlidingMode
from .disturbances import SinusoidalDisturbance
from .metrics import DEFAULT_TOL
from .observers import LevantObserver, NDObserver, NoObserver, PaperObserver, PTSMObserver
from .params import VehicleParams
from .references import Circle, Line, Spiral
from .sim import PAPER_ETA0_IC1, Scenario, SimConfig


class ScenarioError(ValueError):
    """A scenario file is invalid. The message lists each bad field, the value and what is
    allowed."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _vec(*, default: Any, **constraints: Any) -> Any:
    item = Annotated[float, Field(allow_inf_nan=False, **constraints)]
    return Annotated[list[item], Field(min_length=5, max_length=5, default=list(default))]


_Z5 = (0.0,) * 5
Fin = Annotated[float, Field(allow_inf_nan=False)]


class SimulationSection(_Strict):
    dt: float = Field(1e-3, gt=0, le=0.1, description="RK4 step [s]")
    t_final: float = Field(100.0, gt=0, le=1e6, description="horizon [s]")
    log_interval: float = Field(0.01, gt=0, description="output decimation [s]")
    control_period: float | None = Field(None, gt=0, description="sampled controller [s]")
    pitch_limit_deg: float = Field(85.0, gt=0, lt=90)


_veh_fields = {f: (float | None, Field(None, allow_inf_nan=False))
               for f in VehicleParams._scalar_names()}
VehicleSection = create_model("VehicleSection", __base__=_Strict, **_veh_fields)  # type: ignore


class FaultSection(_Strict):
    k: _vec(default=FaultSchedule().k.tolist(), ge=0, lt=1)  # type: ignore[valid-type]
    tau_a: _vec(default=FaultSchedule().tau_a.tolist())  # type: ignore[valid-type]
    onset: _vec(default=_Z5, ge=0)  # type: ignore[valid-type]
    ramp: _vec(default=_Z5, ge=0)  # type: ignore[valid-type]


class ActuatorSection(_Strict):
    tau_max: _vec(default=PAPER_TAU_MAX, gt=0)  # type: ignore[valid-type]
    fault: FaultSection = FaultSection()


class DisturbanceSection(_Strict):
    kind: Literal["sinusoidal", "none"] = "sinusoidal"
    amplitude: _vec(default=SinusoidalDisturbance().amplitude.tolist())  # type: ignore
    omega: _vec(default=SinusoidalDisturbance().omega.tolist())  # type: ignore[valid-type]
    phase: _vec(default=SinusoidalDisturbance().phase.tolist())  # type: ignore[valid-type]
    offset: _vec(default=_Z5)  # type: ignore[valid-type]


class SpiralRef(_Strict):
    kind: Literal["spiral"] = "spiral"
    radius: float = Field(2.0, ge=0, allow_inf_nan=False)
    omega: Fin = 0.1
    climb: Fin = -0.01
    cx: Fin = 0.0
    cy: Fin = 0.0
    z0: Fin = 0.0
    pitch: float = Field(0.0, gt=-math.pi / 2, lt=math.pi / 2)
    yaw: Fin = 0.0


class CircleRef(_Strict):
    kind: Literal["circle"]
    radius: float = Field(2.0, ge=0, allow_inf_nan=False)
    omega: Fin = 0.1
    cx: Fin = 0.0
    cy: Fin = 0.0
    depth: Fin = 0.0
    pitch: float = Field(0.0, gt=-math.pi / 2, lt=math.pi / 2)
    yaw: Fin = 0.0
    yaw_tangent: bool = False


class LineRef(_Strict):
    kind: Literal["line"]
    start: _vec(default=_Z5)  # type: ignore[valid-type]
    velocity: _vec(default=(0.5, 0, 0, 0, 0))  # type: ignore[valid-type]


class InitialSection(_Strict):
    eta0: _vec(default=PAPER_ETA0_IC1)  # type: ignore[valid-type]
    nu0: _vec(default=_Z5)  # type: ignore[valid-type]


Pexp = Annotated[float, Field(gt=0, lt=1)]
Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class SMCSection(_Strict):
    kind: Literal["smc"] = "smc"
    C1: NonNeg = 1.0
    T_s: Pos = 10.0
    T_f: Pos = 5.0
    T_c: Pos | None = Field(None, description="if set, T_s and T_f are rescaled (ratio kept) to "
                                                "sum to T_c [s]")
    p1: Pexp = 7.0 / 13.0
    p2: Pexp = 1.0 / 5.0
    k_chi: NonNeg = 2.0
    chi0: Pos = 0.05
    eps: Pos = 1e-3
    aux: Literal["paper", "antiwindup", "none"] = "paper"

    def build(self) -> PTSlidingMode:
        T_s, T_f = self.T_s, self.T_f
        if self.T_c is not None:
            T_s, T_f = self.T_c * T_s / (T_s + T_f), self.T_c * T_f / (T_s + T_f)
        return PTSlidingMode(C1=self.C1, T_s=T_s, T_f=T_f, p1=self.p1, p2=self.p2,
                             k_chi=self.k_chi, chi0=self.chi0, eps=self.eps, aux=self.aux)


class BacksteppingSection(_Strict):
    kind: Literal["backstepping"]
    c1: Pos = 1.0
    c2: Pos = 1.0
    T1: Pos = 0.1
    T_c1: Pos = 15.0 / math.sqrt(2.0)
    T_c: Pos | None = Field(None, description="if set, the practical settling bound √2·T_c1 "
                                                "[s]: T_c1 = T_c/√2")
    p1: Pexp = 7.0 / 13.0
    omega1: Pos = 1e-3
    omega2: Pos = 1e-3
    k_chi: NonNeg = 2.0
    chi0: Pos = 0.05
    law: Literal["std", "paper"] = "std"
    aux: Literal["paper", "none"] = "paper"

    def build(self) -> PTBackstepping:
        kw = self.model_dump(exclude={"kind", "T_c"})
        if self.T_c is not None:
            kw["T_c1"] = self.T_c / math.sqrt(2.0)
        return PTBackstepping(**kw)


class PDSection(_Strict):
    kind: Literal["pd"]
    kp: _vec(default=(4.0,) * 5, ge=0)  # type: ignore[valid-type]
    kd: _vec(default=(4.0,) * 5, ge=0)  # type: ignore[valid-type]

    def build(self) -> ComputedTorquePD:
        return ComputedTorquePD(kp=self.kp, kd=self.kd)


class PaperObsSection(_Strict):
    kind: Literal["paper"] = "paper"
    k1: Pos = 1.0
    k2: Pos = 10.0
    k3: Pos = 5.0
    T_c0: Pos = 2.0
    p1: Pexp = 7.0 / 13.0
    zeta_hat0: _vec(default=_Z5)  # type: ignore[valid-type]

    def build(self) -> Any:
        return PaperObserver(**self.model_dump(exclude={"kind"}))


class LevantObsSection(PaperObsSection):
    kind: Literal["levant"]  # type: ignore[assignment]
    L: Pos = 2000.0

    def build(self) -> Any:
        return LevantObserver(**self.model_dump(exclude={"kind"}))


class PTSMOSection(_Strict):
    kind: Literal["ptsmo"]
    k_o: NonNeg = 5.0
    p_o: Pexp = 0.5
    T_o: Pos = 1.0
    L_o: NonNeg = 40.0
    T_lp: Pos = 0.05

    def build(self) -> Any:
        return PTSMObserver(**self.model_dump(exclude={"kind"}))


class NDOSection(_Strict):
    kind: Literal["ndo"]
    k1: Pos = 5.0

    def build(self) -> Any:
        return NDObserver(k1=self.k1)


class NoObsSection(_Strict):
    kind: Literal["none"]

    def build(self) -> Any:
        return NoObserver()


class MetricsSection(_Strict):
    tol: _vec(default=DEFAULT_TOL, gt=0)  # type: ignore[valid-type]


ControllerSection = Annotated[SMCSection | BacksteppingSection | PDSection,
                              Field(discriminator="kind")]
ObserverSection = Annotated[PaperObsSection | LevantObsSection | PTSMOSection | NDOSection
                            | NoObsSection, Field(discriminator="kind")]
ReferenceSection = Annotated[SpiralRef | CircleRef | LineRef, Field(discriminator="kind")]


class ScenarioFile(_Strict):
    """The validated content of a scenario file."""

    name: str = Field("scenario", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    simulation: SimulationSection = SimulationSection()
    vehicle: VehicleSection = VehicleSection()  # type: ignore[valid-type]
    actuator: ActuatorSection = ActuatorSection()
    disturbance: DisturbanceSection = DisturbanceSection()
    reference: ReferenceSection = SpiralRef()
    initial: InitialSection = InitialSection()
    controller: ControllerSection = SMCSection()
    observer: ObserverSection = PaperObsSection()
    metrics: MetricsSection = MetricsSection()

    # ---- build the runtime objects -------------------------------------------------------
    def build(self) -> tuple[Scenario, SimConfig]:
        """(Scenario, SimConfig); parameter errors are reported with the file's field names."""
        try:
            veh = VehicleParams(**{k: v for k, v in self.vehicle.model_dump().items()
                                   if v is not None})
            fault = FaultSchedule(**self.actuator.fault.model_dump())
            act = ActuatorParams(tau_max=self.actuator.tau_max, fault=fault)
            d = self.disturbance
            dist = (SinusoidalDisturbance.zero() if d.kind == "none" else
                    SinusoidalDisturbance(amplitude=d.amplitude, omega=d.omega, phase=d.phase,
                                          offset=d.offset))
            r = self.reference.model_dump()
            kind = r.pop("kind")
            ref = {"spiral": Spiral, "circle": Circle, "line": Line}[kind](**r)
            scn = Scenario(vehicle=veh, actuator=act, disturbance=dist, reference=ref,
                           controller=self.controller.build(), observer=self.observer.build(),
                           eta0=self.initial.eta0, nu0=self.initial.nu0)
            cfg = SimConfig(**self.simulation.model_dump())
        except ParameterError as exc:
            section = _section_of(exc.field)
            raise ScenarioError(f"scenario '{self.name}': {section}{exc}") from exc
        return scn, cfg

    def bound_s(self) -> float:
        """The predefined settling bound of the controller [s]: T_s + T_f (SMC), √2·T_c1
        (backstepping), NaN for the PD baseline."""
        c = self.controller
        if isinstance(c, (SMCSection, BacksteppingSection)):
            return float(c.build().bound())
        return float("nan")

    def to_toml(self) -> str:
        """The resolved configuration as TOML (every key, vehicle defaults filled in)."""
        data = self.model_dump(exclude_none=True)
        data["vehicle"] = {**VehicleParams().to_dict(), **data["vehicle"]}
        return _toml.dumps(data)


def _section_of(field: str) -> str:
    if field in VehicleParams._scalar_names():
        return "vehicle."
    if field in ("k", "tau_a", "onset", "ramp"):
        return "actuator.fault."
    if field in ("dt", "t_final", "log_interval", "control_period", "pitch_limit_deg"):
        return "simulation."
    if field in ("tau_max",):
        return "actuator."
    return ""


# ---------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------
def preset_names() -> list[str]:
    """Names of the presets shipped with ptauv."""
    files = resources.files("ptauv") / "presets"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def _preset_text(name: str) -> str:
    path = resources.files("ptauv") / "presets" / f"{name}.toml"
    if not path.is_file():
        raise ScenarioError(f"unknown preset '{name}'; available: {', '.join(preset_names())}")
    return path.read_text()


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, val in over.items():
        if (isinstance(val, dict) and isinstance(out.get(key), dict)
                and val.get("kind", out[key].get("kind")) == out[key].get("kind")):
            out[key] = _merge(out[key], val)
        else:
            out[key] = copy.deepcopy(val)
    return out


def _resolve(data: dict[str, Any], where: Path | None, seen: tuple[str, ...] = ()) -> dict:
    base = data.pop("base", None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ScenarioError(f"base = {base!r} is invalid: allowed a preset name or a file path")
    if base in seen:
        raise ScenarioError(f"base = '{base}' forms a cycle: {' -> '.join(seen + (base,))}")
    cand = (where / base) if where is not None else Path(base)
    if base in preset_names():
        parent = tomllib.loads(_preset_text(base))
        parent_dir = None
    elif cand.is_file():
        parent = tomllib.loads(cand.read_text())
        parent_dir = cand.parent
    else:
        raise ScenarioError(f"base = '{base}' is neither a preset ({', '.join(preset_names())}) "
                            f"nor a file")
    parent = _resolve(parent, parent_dir, seen + (base,))
    return _merge(parent, data)


def format_validation_error(exc: ValidationError, source: str, what: str = "scenario") -> str:
    """One line per error: the field's dotted path, the value given and what is allowed."""
    lines = [f"invalid {what} {source}:"]
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"])
        if err["type"] == "extra_forbidden":
            parent = err["loc"][:-1]
            table = ".".join(map(str, parent)) or "the top level"
            lines.append(f"  {loc}: unknown key in {table} (check the spelling; "
                         "`ptauv show` prints every key of a resolved scenario)")
            continue
        given = err.get("input")
        lines.append(f"  {loc} = {given!r}: {err['msg']}")
    return "\n".join(lines)


def parse_scenario(data: dict[str, Any], source: str = "<dict>",
                   where: Path | None = None) -> ScenarioFile:
    """Validate a scenario mapping (after resolving ``base``)."""
    data = _resolve(copy.deepcopy(data), where)
    for table, kind in (("reference", "spiral"), ("controller", "smc"), ("observer", "paper")):
        if isinstance(data.get(table), dict):
            data[table].setdefault("kind", kind)
    try:
        return ScenarioFile.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, source)) from None


def load_scenario(spec: str | Path) -> ScenarioFile:
    """Load a scenario from a preset name or a TOML file path."""
    spec_s = str(spec)
    if spec_s in preset_names():
        return parse_scenario(tomllib.loads(_preset_text(spec_s)), f"preset '{spec_s}'")
    path = Path(spec)
    if not path.is_file():
        raise ScenarioError(f"no scenario file or preset named '{spec_s}'; presets: "
                            f"{', '.join(preset_names())}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None
    return parse_scenario(data, str(path), path.parent)
