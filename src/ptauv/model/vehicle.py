"""The vehicle interface (registry kind ``vehicle``): a block that owns its degrees of freedom —
their names and units, its kinematics η̇ = J(η)ν and its kinetics M ν̇ + C(ν)ν + D(ν)ν + g(η) = τ.

Two kinds ship: ``auv5``, the paper's 5-DOF vehicle (:class:`~ptauv.model.params.VehicleParams`,
the default), and ``rigid6``, a general 6-DOF rigid body (:class:`~ptauv.model.rigid_body.
RigidBody6`). Everything per DOF — limits, faults, disturbances, references, gains, tolerances,
sensors, thrusters, the logged coordinates — follows the scenario's vehicle: a vector of the
wrong length is refused naming the field and the length expected
(:func:`ptauv.sim.scenario.check_dof_lengths`).
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from jax import Array

from ..blocks import Param, ParameterError


class Vehicle(abc.ABC):
    """Base class of vehicle blocks. Class attributes: ``dof_names`` (η components, NED position
    then attitude), ``body_names`` (ν components), ``eta_units``, ``nu_units``, ``force_units``
    (per component), ``pitch_index`` (θ's index in η, for the pitch limit)."""

    kind: ClassVar[str]
    dof_names: ClassVar[tuple[str, ...]]
    body_names: ClassVar[tuple[str, ...]]
    eta_units: ClassVar[tuple[str, ...]]
    nu_units: ClassVar[tuple[str, ...]]
    force_units: ClassVar[tuple[str, ...]]
    pitch_index: ClassVar[int]

    @classmethod
    def n_dof(cls) -> int:
        """The number of degrees of freedom (length of η, ν and τ)."""
        return len(cls.dof_names)

    @classmethod
    def measurement_names(cls) -> tuple[str, ...]:
        """The measurement vector's components: η, then ν (over ground)."""
        return cls.dof_names + cls.body_names

    @classmethod
    def default_tolerance(cls) -> tuple[float, ...]:
        """The settling tolerance per DOF when a scenario gives none: 1 cm for positions,
        0.005 rad for angles (SPEC 9)."""
        return tuple(0.01 if u == "m" else 0.005 for u in cls.eta_units)

    @abc.abstractmethod
    def M_mul(self, x: Array) -> Array:
        """M x: the inertia matrix (rigid body and added mass) times a body-frame vector."""

    @abc.abstractmethod
    def M_inv_mul(self, x: Array) -> Array:
        """M⁻¹ x: a body-frame force [N, N·m] → acceleration [m/s², rad/s²]."""

    @abc.abstractmethod
    def nominal_forces(self, tr: Any, nu: Array) -> Array:
        """C(ν)ν + D(ν)ν + g(η) [N, N·m] (body frame): the known forces the input must
        overcome; ``tr``: sin/cos of the attitude (:func:`ptauv.model.plant.trig`)."""

    @abc.abstractmethod
    def kinetic_energy(self, nu: Array) -> Array:
        """½ νᵀ M ν [J]."""

    @abc.abstractmethod
    def potential_energy(self, eta: Array) -> Array:
        """The restoring potential U(η) [J] with dU/dt = νᵀ g(η)."""

    @abc.abstractmethod
    def with_model_error(self, mismatch: Any) -> Vehicle:
        """The vehicle as a controller with the relative errors of ``mismatch``
        (:class:`~ptauv.model.mismatch.ModelMismatch`) models it."""

    def lift_reference(self, sample: tuple[Array, Array, Array], reference: Any
                       ) -> tuple[Array, Array, Array]:
        """A reference's (η_d, η̇_d, η̈_d) in this vehicle's DOFs (the identity by default)."""
        return sample


def dof_info(vehicle: Any) -> str:
    """``auv5 (x, y, z, theta, psi)``, for messages."""
    return f"{type(vehicle).kind} ({', '.join(type(vehicle).dof_names)})"


def check_length(field: str, value: Any, vehicle: Any, scalar_ok: bool = False,
                 batch: tuple[int, ...] = ()) -> None:
    """``value`` has one entry per DOF of ``vehicle`` along its last axis (or is one number,
    with ``scalar_ok``: shape () or ``batch``, a batch's leading shape); otherwise a
    :class:`~ptauv.blocks.ParameterError` naming ``field`` and the length. Shapes only, so
    traced values pass through."""
    n = type(vehicle).n_dof()
    shape = tuple(np.shape(value))
    if shape[-1:] == (n,) or (scalar_ok and shape in ((), tuple(batch))):
        return
    shown = value if isinstance(value, (list, tuple)) or not hasattr(value, "shape") else (
        np.asarray(value) if not hasattr(value, "aval") and len(shape) < 2
        else f"an array of shape {shape}")
    raise ParameterError(field, shown, f"{n} values, one per DOF of the {dof_info(vehicle)} "
                         "vehicle" + (" (or one for every DOF)" if scalar_ok else ""))


def dof_params(block: Any, path: tuple[str, ...] = ()) -> list[tuple[str, Param, Any]]:
    """(file path, declaration, value) of every per-DOF parameter of ``block`` and its nested
    blocks (``dof=True``)."""
    out = []
    for f in dataclasses.fields(block):
        spec = f.metadata.get("ptauv")
        v = getattr(block, f.name)
        if isinstance(spec, Param) and spec.dof and v is not None:
            out.append((".".join(path + (f.name,)), spec, v))
        elif f.metadata.get("ptauv_block") and v is not None:
            out += dof_params(v, path + (f.name,))
    return out


def check_block_lengths(block: Any, vehicle: Any, batch: tuple[int, ...] = (),
                        name: Callable[[str], str] = lambda p: p) -> None:
    """Every per-DOF vector of ``block`` and its nested blocks has one value per DOF of
    ``vehicle`` (:func:`check_length`); ``name`` maps a parameter's path to the field name the
    message uses."""
    for path, spec, v in dof_params(block):
        check_length(name(path), v, vehicle, spec.scalar_ok, batch)


def fit_vector(v: Any, n: int) -> Any:
    """A uniform vector (all entries equal) given ``n`` entries; any other left as it is."""
    a = np.asarray(v, dtype=float)
    if a.ndim == 1 and a.shape[0] != n and a.size and np.all(a == a[0]):
        return (float(a[0]),) * n
    return v


def adapt_to_vehicle(block: Any, n: int) -> Any:
    """``block`` with every per-DOF parameter still at a uniform default (the same value for
    every DOF, e.g. a PD gain of 4) given ``n`` values; the others — the paper's faults,
    disturbance, limits, initial state — must be given for a vehicle of another size. Files use
    it for every block once the vehicle is known."""
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(block):
        spec = f.metadata.get("ptauv")
        v = getattr(block, f.name)
        if isinstance(spec, Param) and spec.dof and isinstance(spec.default, tuple):
            a = np.asarray(v)
            if len(set(spec.default)) == 1 and a.ndim == 1 and a.shape[0] != n and \
                    np.array_equal(a, np.asarray(spec.default, dtype=float)):
                changes[f.name] = (spec.default[0],) * n
        elif f.metadata.get("ptauv_block") and v is not None and hasattr(v, "__dataclass_fields__"):
            new = adapt_to_vehicle(v, n)
            if new is not v:
                changes[f.name] = new
    return dataclasses.replace(block, **changes) if changes else block
