"""Vehicle parameters (SPEC section 2): a frozen, validated, batchable parameter set.

Units are SI. Hydrodynamic derivatives follow SNAME/Fossen notation: added-mass derivatives
(``X_udot`` …) in kg or kg·m², linear damping (``X_u`` …) in kg/s or kg·m²/s, quadratic damping
(``X_uu`` = X_{|u|u} …) in kg/m or kg·m². Damping derivatives are non-positive for a passive hull.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np

from .. import toml_io
from ..blocks import ParameterError, param, pytree_block, spec_of, to_plain
from ..frames import BODY_NAMES, DOF_NAMES, ETA_UNITS, FORCE_UNITS, NU_UNITS
from ..registry import register
from . import auv5
from .vehicle import Vehicle

GRAVITY = 9.81
"""Gravitational acceleration used for the default weight [m/s²]."""

_DAMPING = "damping derivatives of a passive hull are non-positive, so D(ν) ≥ 0"
ADDED_MASS = ("X_udot", "Y_vdot", "Z_wdot", "M_qdot", "N_rdot")
LINEAR_DAMPING = ("X_u", "Y_v", "Z_w", "M_q", "N_r")
QUADRATIC_DAMPING = ("X_uu", "Y_vv", "Z_ww", "M_qq", "N_rr")


@register("vehicle", "auv5")
@pytree_block
class VehicleParams(Vehicle):
    """The paper's 5-DOF AUV (surge, sway, heave, pitch, yaw; registry kind ``vehicle``, name
    ``auv5``, the default): rigid-body and hydrodynamic parameters, diagonal M and D.

    Each field's units, source and allowed range are declared on it (``ptauv show`` prints the
    values, :data:`PROVENANCE` the sources). The inertia including added mass, m − X_u̇ … and
    I_yy − M_q̇, I_zz − N_ṙ, must be positive.
    """

    m: Any = param(30.0, units="kg", doc="mass (paper, Table 1)", gt=0)
    I_yy: Any = param(5.468, units="kg·m²", doc="pitch moment of inertia (paper, Table 1)", gt=0)
    I_zz: Any = param(5.468, units="kg·m²", doc="yaw moment of inertia (paper, Table 1)", gt=0)
    X_udot: Any = param(-7.14, units="kg", doc="surge added mass (paper, Table 2; label garbled, "
                        "identified by units)")
    Y_vdot: Any = param(-67.7, units="kg", doc="sway added mass (paper, Table 2; label garbled, "
                        "identified by units)")
    Z_wdot: Any = param(-60.63, units="kg", doc="heave added mass (paper, Table 2; label garbled, "
                        "identified by units)")
    M_qdot: Any = param(-0.48, units="kg·m²", doc="pitch added inertia (assumed equal to N_rdot: "
                        "body of revolution, I_yy = I_zz)")
    N_rdot: Any = param(-0.48, units="kg·m²", doc="yaw added inertia (paper, Table 2)")
    X_u: Any = param(-5.8, units="kg/s", doc="linear surge damping (paper, Table 2)", le=0,
                     why=_DAMPING)
    Y_v: Any = param(-49.15, units="kg/s", doc="linear sway damping (paper, Table 2)", le=0,
                     why=_DAMPING)
    Z_w: Any = param(-49.52, units="kg/s", doc="linear heave damping (paper, Table 2)", le=0,
                     why=_DAMPING)
    M_q: Any = param(-0.56, units="kg·m²/s", doc="linear pitch damping (assumed equal to N_r)",
                     le=0, why=_DAMPING)
    N_r: Any = param(-0.56, units="kg·m²/s", doc="linear yaw damping (paper, Table 2)", le=0,
                     why=_DAMPING)
    X_uu: Any = param(-9.29, units="kg/m", doc="quadratic surge damping (paper, Table 2)", le=0,
                      why=_DAMPING)
    Y_vv: Any = param(-79.71, units="kg/m", doc="quadratic sway damping (paper, Table 2)", le=0,
                      why=_DAMPING)
    Z_ww: Any = param(-80.15, units="kg/m", doc="quadratic heave damping (paper, Table 2)", le=0,
                      why=_DAMPING)
    M_qq: Any = param(-115.06, units="kg·m²", doc="quadratic pitch damping (assumed equal to "
                      "N_rr)", le=0, why=_DAMPING)
    N_rr: Any = param(-115.06, units="kg·m²", doc="quadratic yaw damping (paper, Table 2)", le=0,
                      why=_DAMPING)
    W: Any = param(30.0 * GRAVITY, units="N", doc="weight (assumed m·9.81: neutrally buoyant)",
                   ge=0)
    B: Any = param(30.0 * GRAVITY, units="N", doc="buoyancy (assumed equal to W: neutrally "
                   "buoyant)", ge=0)
    z_B: Any = param(-0.02, units="m", doc="buoyancy centre on the downward body z axis, "
                     "relative to the centre of gravity (assumed −0.02 m: buoyancy 2 cm above "
                     "gravity, so pitch oscillates stably; z_B < 0 is metacentrically stable)")

    dof_names = DOF_NAMES
    body_names = BODY_NAMES
    eta_units = ETA_UNITS
    nu_units = NU_UNITS
    force_units = FORCE_UNITS
    pitch_index = 3

    def _validate(self) -> None:
        for name, base in (("X_udot", self.m), ("Y_vdot", self.m), ("Z_wdot", self.m),
                           ("M_qdot", self.I_yy), ("N_rdot", self.I_zz)):
            v = np.asarray(getattr(self, name))
            if not np.all(np.asarray(base) - v > 0):
                raise ParameterError(name, v, f"< {np.asarray(base).max():g}",
                                     "the inertia including added mass must be positive")

    @classmethod
    def field_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    def mass_vector(self) -> Any:
        """Diagonal of M = diag(m − X_u̇, m − Y_v̇, m − Z_ẇ, I_yy − M_q̇, I_zz − N_ṙ)
        [kg, kg, kg, kg·m², kg·m²] (works on concrete and traced values)."""
        return jnp.stack([
            self.m - self.X_udot, self.m - self.Y_vdot, self.m - self.Z_wdot,
            self.I_yy - self.M_qdot, self.I_zz - self.N_rdot,
        ])

    # ---- the Vehicle interface (SPEC section 1) ----------------------------------------------
    def M_mul(self, x: Any) -> Any:
        """M x = diag(m − X_u̇, …) x."""
        return self.mass_vector() * x

    def M_inv_mul(self, x: Any) -> Any:
        """M⁻¹ x."""
        return x / self.mass_vector()

    def coriolis(self, nu: Any) -> Any:
        """C(ν) ν (paper eq 3 with row 5's dropped zero restored)."""
        return auv5.coriolis(self, nu)

    def coriolis_matrix(self, nu: Any) -> Any:
        return auv5.coriolis_matrix(self, nu)

    def damping_matrix(self, nu: Any) -> Any:
        return jnp.diag(auv5.damping(self, nu))

    def restoring(self, tr: Any) -> Any:
        """g(η) = [(W−B) sin θ, 0, −(W−B) cos θ, −z_B B sin θ, 0]."""
        return auv5.restoring(self, tr)

    def nominal_forces(self, tr: Any, nu: Any) -> Any:
        """C(ν)ν + D(ν)ν + g(η)."""
        return auv5.coriolis(self, nu) + auv5.damping(self, nu) * nu + auv5.restoring(self, tr)

    def kinetic_energy(self, nu: Any) -> Any:
        return 0.5 * jnp.sum(self.mass_vector() * nu * nu)

    def potential_energy(self, eta: Any) -> Any:
        return auv5.potential_energy(self, eta)

    def with_model_error(self, mismatch: Any) -> VehicleParams:
        """Each coefficient c becomes c · (1 + error/100): the added masses, linear and
        quadratic damping per DOF, and z_B."""
        changes: dict[str, Any] = {}
        for names, err in ((ADDED_MASS, mismatch.added_mass),
                           (LINEAR_DAMPING, mismatch.linear_damping),
                           (QUADRATIC_DAMPING, mismatch.quadratic_damping)):
            scale = 1.0 + jnp.asarray(err) / 100.0
            for i, name in enumerate(names):
                changes[name] = getattr(self, name) * scale[..., i]
        changes["z_B"] = self.z_B * (1.0 + jnp.asarray(mismatch.z_B) / 100.0)
        return dataclasses.replace(self, **changes)

    # ---- TOML ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Plain ``{field: value}`` mapping."""
        return to_plain(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VehicleParams:
        """Build from a mapping; unknown keys are rejected with the list of known ones (a
        ``kind`` key, as :meth:`to_dict` writes it, must name this vehicle)."""
        data = dict(data)
        kind = data.pop("kind", cls.kind)
        if kind != cls.kind:
            raise ParameterError("vehicle.kind", kind, f"'{cls.kind}' for {cls.__name__}")
        known = set(cls.field_names())
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], f"one of {sorted(known)}",
                                 "unknown vehicle parameter")
        return cls(**{k: float(v) for k, v in data.items()})

    def save_toml(self, path: str | Path) -> None:
        """Write the parameter set as a ``[vehicle]`` TOML table."""
        Path(path).write_text(toml_io.dumps({"vehicle": self.to_dict()}))

    @classmethod
    def load_toml(cls, path: str | Path) -> VehicleParams:
        """Read a parameter set from the ``[vehicle]`` table of a TOML file (or its top level)."""
        data = tomllib.loads(Path(path).read_text())
        return cls.from_dict(data.get("vehicle", data))


PROVENANCE: dict[str, str] = {f.name: spec_of(f).doc for f in dataclasses.fields(VehicleParams)}
"""Where each default of :class:`VehicleParams` comes from (paper table, or the assumption)."""
VehicleParams.PROVENANCE = PROVENANCE  # type: ignore[attr-defined]
