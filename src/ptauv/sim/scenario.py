"""The scenario aggregate: every block of one closed-loop run, and the rules across blocks and
layers (each written once, here or on the block the rule belongs to).

The default is the paper's Case 1 from initial state 1. The default blocks are named through
the registry (:func:`ptauv.registry.default`), so this module imports no concrete controller,
observer, reference or disturbance.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, NamedTuple

import numpy as np

from ..blocks import Param, ParameterError, fields_of, param, pytree_block, sub_block, to_plain
from ..control.base import Controller, Observer, require_implementable
from ..control.discrete import SAMPLED_WHY
from ..frames import ETA_UNITS, NU_UNITS
from ..model.actuators import ActuatorParams
from ..model.currents import OceanCurrent
from ..model.disturbances import Disturbance
from ..model.mismatch import ModelMismatch
from ..model.params import VehicleParams
from ..model.references import Reference
from ..model.sensors import SensorSet
from ..model.thrusters import ThrusterSystem
from ..model.vehicle import (  # noqa: F401  (re-exported: the shell's helpers)
    Vehicle,
    adapt_to_vehicle,
    check_block_lengths,
    check_length,
    dof_info,
    fit_vector,
)
from ..paper import PAPER_ETA0_IC1
from .config import SimConfig

LAYERS: dict[str, type] = {"controller_model": ModelMismatch, "thrusters": ThrusterSystem,
                           "current": OceanCurrent, "sensors": SensorSet}
"""The optional layers: :class:`Scenario` field (= the file's table) → block class. A layer
that is ``None`` is off, and the compiled loop is the one without it."""

_ORACLE_WHY = {
    "controller_model": "the oracle observer's algebraic loop assumes the exact model",
    "current": "the oracle's closed-form lumped disturbance leaves out what the current does "
               "to the controller's model",
    "thrusters": "the oracle's closed-form algebraic loop assumes the per-DOF fault model",
}
"""Why each layer refuses an oracle observer (:func:`~ptauv.control.base.require_implementable`)."""


@pytree_block
class Scenario:
    """Everything that defines one closed-loop run (all numeric leaves are batchable).

    The default is the paper's Case 1 from initial state 1: the vehicle of Tables 1–2, the
    paper's faults and disturbance, the spiral, the predefined-time sliding-mode controller with
    the paper's auxiliary system and the paper (oracle) observer.

    Attributes:
        vehicle, actuator, disturbance, reference, controller, observer: the blocks.
        eta0: initial η [m, m, m, rad, rad] (NED); nu0: initial ν [m/s, m/s, m/s, rad/s, rad/s].
        controller_model, thrusters, current, sensors: the optional layers (:data:`LAYERS`).
    """

    vehicle: Vehicle = sub_block(registered=("vehicle", "auv5"))
    actuator: ActuatorParams = sub_block(ActuatorParams())
    disturbance: Disturbance = sub_block(registered=("disturbance", "sinusoidal"))
    reference: Reference = sub_block(registered=("reference", "spiral"))
    controller: Controller = sub_block(registered=("controller", "smc"))
    observer: Observer = sub_block(registered=("observer", "paper"))
    eta0: Any = param(PAPER_ETA0_IC1, units=ETA_UNITS, doc="initial η (paper eq 59, state 1)",
                      search="smooth", dof=True)
    nu0: Any = param((0.0,) * 5, units=NU_UNITS, doc="initial ν (assumed 0)", dof=True)
    controller_model: ModelMismatch | None = sub_block(None)
    """The controller's and observer's model of the vehicle (``None``: the exact vehicle)."""
    thrusters: ThrusterSystem | None = sub_block(None)
    """Thruster allocation, per-thruster faults and thrust dynamics (``None``: the per-DOF
    actuator of the paper)."""
    current: OceanCurrent | None = sub_block(None)
    """Ocean current in NED (``None``: still water)."""
    sensors: SensorSet | None = sub_block(None)
    """Measurements the controller and observer see (``None``: the true state,
    continuously)."""

    study_table = "initial"
    """The file table of ``eta0`` and ``nu0`` (and of the studies' ranges of them)."""

    def _validate(self) -> None:
        check_dof_lengths(self)
        if self.thrusters is not None:
            rows = np.shape(self.thrusters.B)[-2]
            if rows != type(self.vehicle).n_dof():
                raise ParameterError("thrusters.matrix", f"{rows} rows", f"one row per DOF of "
                                     f"the {dof_info(self.vehicle)} vehicle")
        pi = type(self.vehicle).pitch_index
        check_initial_pitch(np.asarray(self.eta0)[..., pi], 90.0, f"eta0[{pi}]")
        for name in _ORACLE_WHY:
            if getattr(self, name) is not None:
                require_implementable(self.observer, name, "set", _ORACLE_WHY[name])
        if self.thrusters is not None:
            fault = self.actuator.fault
            if np.any(np.asarray(fault.k) != 0) or np.any(np.asarray(fault.tau_a) != 0):
                raise ParameterError("actuator.fault", "per-DOF faults", "k = 0 and tau_a = 0 "
                                     "with [thrusters]", "faults are per thruster there "
                                     "([thrusters.fault]); the per-DOF model would apply them "
                                     "twice")
        for name, base in (("vehicle", Vehicle), ("disturbance", Disturbance),
                           ("reference", Reference), ("controller", Controller),
                           ("observer", Observer)):
            if not isinstance(getattr(self, name), base):
                raise ParameterError(name, type(getattr(self, name)).__name__,
                                     f"a {base.__name__} block")

    def control_model(self) -> VehicleParams:
        """The vehicle as the controller and the observer model it: the vehicle itself, or
        :meth:`~ptauv.model.mismatch.ModelMismatch.apply` of it with a ``controller_model``."""
        if self.controller_model is None:
            return self.vehicle
        return self.controller_model.apply(self.vehicle)

    @classmethod
    def on_vehicle(cls, vehicle: Vehicle, **fields: Any) -> Scenario:
        """A scenario for ``vehicle`` (e.g. a 6-DOF :class:`~ptauv.model.rigid_body.
        RigidBody6`): every block given in ``fields`` and every default block with its per-DOF
        parameters still at a uniform default (zeros, a gain of 4 on every DOF) given the
        vehicle's number of DOFs (:func:`~ptauv.model.vehicle.adapt_to_vehicle`), and ν(0) = 0
        by default. The paper's non-uniform defaults (faults, disturbance, limits, η(0)) must be
        given for another vehicle: the scenario refuses them, naming the field."""
        n = type(vehicle).n_dof()
        fields.setdefault("nu0", (0.0,) * n)
        built = {}
        for f in dataclasses.fields(cls):
            if f.name == "vehicle" or not f.metadata.get("ptauv_block"):
                continue
            block = fields.get(f.name, f.default if f.default is not dataclasses.MISSING
                               else f.default_factory())
            built[f.name] = None if block is None else adapt_to_vehicle(block, n)
        return cls(vehicle=vehicle, **{**fields, **built})

    def label(self) -> str:
        """What ran, for titles and tables: the controller's and the observer's labels."""
        return f"{self.controller.label} controller, {self.observer.label} observer"

    def to_dict(self) -> dict[str, Any]:
        """Plain nested mapping of every parameter, each block tagged with its ``kind``."""
        return to_plain(self)


def check_initial_pitch(theta: Any, pitch_limit_deg: float, field: str) -> None:
    """Initial pitches θ(0) [rad] (one, a batch, or the largest a study may draw) must lie inside
    the pitch limit [deg] (at most 90°, where J(η) is singular): a run starting at or beyond it
    would stop at once. Raises :class:`~ptauv.blocks.ParameterError` naming ``field``."""
    th = np.abs(np.asarray(theta, dtype=float))
    limit = math.radians(pitch_limit_deg)
    if np.any(th >= limit):
        worst = float(np.max(th))
        why = ("J(η) is singular at cos θ = 0" if pitch_limit_deg >= 90 else
               "the run would stop at once at simulation.pitch_limit_deg")
        allowed = ("|θ(0)| < π/2 rad (90°)" if pitch_limit_deg >= 90 else
                   f"|θ(0)| < {pitch_limit_deg:g}° = {limit:.6g} rad, the pitch limit")
        raise ParameterError(field, worst, f"{allowed} (here {math.degrees(worst):.1f}°)", why)


def check_run(scn: Scenario, cfg: SimConfig) -> None:
    """The rules between a scenario and its integration settings (field names as in files):
    sampled control needs an implementable observer; the initial pitch lies inside the pitch
    limit; what the float32 loop refuses (:func:`ptauv.sim.precision.check`)."""
    if cfg.control_period is not None:
        require_implementable(scn.observer, "simulation.control_period", cfg.control_period,
                              SAMPLED_WHY)
    if cfg.precision == "float32":
        from .precision import check

        check(scn, cfg, "simulation.precision")
    pi = type(scn.vehicle).pitch_index
    check_initial_pitch(np.asarray(scn.eta0)[..., pi], cfg.pitch_limit_deg,
                        f"initial.eta0[{pi}]")


class StudyTable(NamedTuple):
    """The parameters of one block that a study may vary: the block's ``study_table`` name, its
    path in the :class:`Scenario` (``()``: the scenario itself), its class, and the
    (name, :class:`~ptauv.blocks.Param`) pairs declared for the study (fields, then the block's
    ``study_inputs``: values a study may give that are not fields, e.g. a disturbance's
    amplitude scale)."""

    table: str
    path: tuple[str, ...]
    cls: type
    params: tuple[tuple[str, Param], ...]


def _blocks(obj: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], type]]:
    """(path, class) of ``obj`` and every nested block, depth first in field order; an absent
    optional layer counts as its class (:data:`LAYERS`)."""
    out = [(path, type(obj))]
    for f in dataclasses.fields(obj):
        if not f.metadata.get("ptauv_block"):
            continue
        v = getattr(obj, f.name)
        if v is None and path == () and f.name in LAYERS:
            out.append(((f.name,), LAYERS[f.name]))
        elif v is not None:
            out += _blocks(v, path + (f.name,))
    return out


def study_tables(scn: Scenario, what: str) -> tuple[StudyTable, ...]:
    """The blocks of ``scn`` with parameters declared for a study, in the scenario's field
    order (which is also the sweep's fixed draw order): ``what`` = ``"sample"`` (sweep draws,
    ``sample=True``) or ``"search"`` (falsification, ``search`` set)."""
    out = []
    for path, cls in _blocks(scn):
        table = getattr(cls, "study_table", None)
        if not isinstance(table, str):
            continue
        specs = [(n, s) for n, s in fields_of(cls) if isinstance(s, Param)]
        specs += [(n, dataclasses.replace(s, name=n))
                  for n, s in getattr(cls, "study_inputs", {}).items()]
        chosen = tuple((n, s) for n, s in specs
                       if (s.sample if what == "sample" else s.search is not None))
        if chosen:
            out.append(StudyTable(table, path, cls, chosen))
    return tuple(out)


def block_at(scn: Any, path: tuple[str, ...]) -> Any:
    """The block at ``path`` in ``scn`` (``()``: the scenario itself)."""
    for name in path:
        scn = getattr(scn, name)
    return scn


def replace_at(scn: Any, path: tuple[str, ...], **changes: Any) -> Any:
    """``scn`` with the block at ``path`` replaced by ``dataclasses.replace(block, **changes)``
    (``path = ()``: the scenario itself); study inputs (not fields) are applied through the
    block's ``with_study_input(name, value)``."""
    if not path:
        fields = {f.name for f in dataclasses.fields(scn)}
        block = dataclasses.replace(scn, **{k: v for k, v in changes.items() if k in fields})
        for k, v in changes.items():
            if k not in fields:
                block = block.with_study_input(k, v)
        return block
    head, rest = path[0], path[1:]
    return dataclasses.replace(scn, **{head: replace_at(getattr(scn, head), rest, **changes)})


def _file_path(path: str) -> str:
    return f"initial.{path}" if path in ("eta0", "nu0") else path


def check_dof_lengths(scn: Scenario) -> None:
    """Every per-DOF vector of the scenario has one value per DOF of its vehicle (a scalar where
    the parameter accepts one); a :class:`~ptauv.blocks.ParameterError` names the field as
    files write it and the length expected."""
    batch = tuple(np.shape(scn.eta0))[:-1]  # a stacked batch's leading shape
    check_block_lengths(scn, scn.vehicle, batch, _file_path)
