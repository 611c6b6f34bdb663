"""Vehicle parameters (SPEC section 2): a frozen, validated, batchable parameter set.

Units are SI. Hydrodynamic derivatives follow SNAME/Fossen notation: added-mass derivatives
(``X_udot`` …) in kg or kg·m², linear damping (``X_u`` …) in kg/s or kg·m²/s, quadratic damping
(``X_uu`` = X_{|u|u} …) in kg/m or kg·m². Damping derivatives are non-positive for a passive hull.
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import _toml
from ._pytree import ParameterError, check, pytree_dataclass, to_plain

_GRAVITY = 9.81


@pytree_dataclass
class VehicleParams:
    """Rigid-body and hydrodynamic parameters of the 5-DOF AUV (surge, sway, heave, pitch, yaw).

    Attributes (defaults and provenance in :attr:`PROVENANCE`):
        m: mass [kg]. I_yy, I_zz: moments of inertia about body y and z [kg·m²].
        X_udot, Y_vdot, Z_wdot: added mass [kg]; M_qdot, N_rdot: added inertia [kg·m²].
        X_u, Y_v, Z_w: linear damping [kg/s]; M_q, N_r: linear angular damping [kg·m²/s].
        X_uu, Y_vv, Z_ww: quadratic damping [kg/m]; M_qq, N_rr: quadratic angular damping [kg·m²].
        W, B: weight and buoyancy [N]. z_B: buoyancy centre on the downward body z axis [m]
            (relative to the centre of gravity; ``z_B < 0`` is metacentrically stable).
    """

    m: Any = 30.0
    I_yy: Any = 5.468
    I_zz: Any = 5.468
    X_udot: Any = -7.14
    Y_vdot: Any = -67.7
    Z_wdot: Any = -60.63
    M_qdot: Any = -0.48
    N_rdot: Any = -0.48
    X_u: Any = -5.8
    Y_v: Any = -49.15
    Z_w: Any = -49.52
    M_q: Any = -0.56
    N_r: Any = -0.56
    X_uu: Any = -9.29
    Y_vv: Any = -79.71
    Z_ww: Any = -80.15
    M_qq: Any = -115.06
    N_rr: Any = -115.06
    W: Any = 30.0 * _GRAVITY
    B: Any = 30.0 * _GRAVITY
    z_B: Any = -0.02

    PROVENANCE: ClassVar[dict[str, str]] = {
        "m": "paper, Table 1",
        "I_yy": "paper, Table 1",
        "I_zz": "paper, Table 1",
        "X_udot": "paper, Table 2 (label garbled; identified by units)",
        "Y_vdot": "paper, Table 2 (label garbled; identified by units)",
        "Z_wdot": "paper, Table 2 (label garbled; identified by units)",
        "N_rdot": "paper, Table 2",
        "M_qdot": "assumed equal to N_rdot (body of revolution, I_yy = I_zz)",
        "X_u": "paper, Table 2",
        "Y_v": "paper, Table 2",
        "Z_w": "paper, Table 2",
        "N_r": "paper, Table 2",
        "M_q": "assumed equal to N_r",
        "X_uu": "paper, Table 2",
        "Y_vv": "paper, Table 2",
        "Z_ww": "paper, Table 2",
        "N_rr": "paper, Table 2",
        "M_qq": "assumed equal to N_rr",
        "W": "assumed m·9.81 (neutrally buoyant)",
        "B": "assumed equal to W (neutrally buoyant)",
        "z_B": "assumed −0.02 m (buoyancy 2 cm above gravity: pitch oscillates stably)",
    }

    def _validate(self) -> None:
        for name in self._scalar_names():
            v = np.asarray(getattr(self, name), dtype=float)
            check(name, v, np.isfinite, "a finite number")
        check("m", np.asarray(self.m), lambda v: v > 0, "m > 0 kg")
        check("I_yy", np.asarray(self.I_yy), lambda v: v > 0, "I_yy > 0 kg·m²")
        check("I_zz", np.asarray(self.I_zz), lambda v: v > 0, "I_zz > 0 kg·m²")
        for name, base in (("X_udot", self.m), ("Y_vdot", self.m), ("Z_wdot", self.m),
                           ("M_qdot", self.I_yy), ("N_rdot", self.I_zz)):
            v = np.asarray(getattr(self, name))
            if not np.all(np.asarray(base) - v > 0):
                raise ParameterError(name, v, f"< {np.asarray(base).max():g}",
                                     "the inertia including added mass must be positive")
        for name in ("X_u", "Y_v", "Z_w", "M_q", "N_r", "X_uu", "Y_vv", "Z_ww", "M_qq", "N_rr"):
            check(name, np.asarray(getattr(self, name)), lambda v: v <= 0, "≤ 0",
                  "damping derivatives of a passive hull are non-positive, so D(ν) ≥ 0")
        check("W", np.asarray(self.W), lambda v: v >= 0, "W ≥ 0 N")
        check("B", np.asarray(self.B), lambda v: v >= 0, "B ≥ 0 N")

    @classmethod
    def _scalar_names(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    # ---- derived quantities (work on concrete or traced values) ------------------------------
    def mass_vector(self) -> Any:
        """Diagonal of M = diag(m − X_u̇, m − Y_v̇, m − Z_ẇ, I_yy − M_q̇, I_zz − N_ṙ)."""
        import jax.numpy as jnp

        return jnp.stack([
            self.m - self.X_udot, self.m - self.Y_vdot, self.m - self.Z_wdot,
            self.I_yy - self.M_qdot, self.I_zz - self.N_rdot,
        ])

    # ---- TOML ---------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, float]:
        """Plain ``{field: value}`` mapping."""
        return to_plain(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VehicleParams:
        """Build from a mapping; unknown keys are rejected with the list of known ones."""
        known = set(cls._scalar_names())
        unknown = sorted(set(data) - known)
        if unknown:
            raise ParameterError(unknown[0], data[unknown[0]], f"one of {sorted(known)}",
                                 "unknown vehicle parameter")
        return cls(**{k: float(v) for k, v in data.items()})

    def save_toml(self, path: str | Path) -> None:
        """Write the parameter set as a ``[vehicle]`` TOML table."""
        Path(path).write_text(_toml.dumps({"vehicle": self.to_dict()}))

    @classmethod
    def load_toml(cls, path: str | Path) -> VehicleParams:
        """Read a parameter set from the ``[vehicle]`` table of a TOML file (or its top level)."""
        data = tomllib.loads(Path(path).read_text())
        return cls.from_dict(data.get("vehicle", data))
