"""Degrees of freedom, frames and units of the paper's 5-DOF vehicle and of a 6-DOF rigid body:
one source for every name and unit tuple (blocks, logged variables, tables and messages read
them from here; a vehicle block names its own, :mod:`ptauv.model.vehicle`).

η = [x, y, z, θ, ψ]: NED position [m] and pitch, yaw [rad]; ν = [u, v, w, q, r]: body-frame
linear [m/s] and angular [rad/s] velocities; τ = [X, Y, Z, M, N]: body-frame forces [N] and
moments [N·m]. The 6-DOF rigid body adds roll: η = [x, y, z, φ, θ, ψ],
ν = [u, v, w, p, q, r], τ = [X, Y, Z, K, M, N]. No JAX here: importing this module is cheap.
"""

from __future__ import annotations

from typing import Any

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "theta", "psi")
"""η-frame degrees of freedom in ptauv's fixed order: x, y, z (NED) [m], pitch θ, yaw ψ [rad]."""

BODY_NAMES: tuple[str, ...] = ("u", "v", "w", "q", "r")
"""Body-frame velocity components: surge u, sway v, heave w [m/s], pitch rate q, yaw rate r
[rad/s]."""

MEASUREMENT_NAMES: tuple[str, ...] = DOF_NAMES + BODY_NAMES
"""The measurement vector [x, y, z, θ, ψ, u, v, w, q, r] (η, then ν over ground)."""

ETA_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad")
"""Units of η (and of η_d, η_e, the settling tolerance)."""
NU_UNITS: tuple[str, ...] = ("m/s", "m/s", "m/s", "rad/s", "rad/s")
"""Units of ν and of η̇ (and of the sliding variables that are velocities)."""
ACCEL_UNITS: tuple[str, ...] = ("m/s²", "m/s²", "m/s²", "rad/s²", "rad/s²")
"""Units of η̈ (desired accelerations)."""
FORCE_UNITS: tuple[str, ...] = ("N", "N", "N", "N·m", "N·m")
"""Units of a body-frame force/moment vector τ (surge, sway, heave, pitch, yaw)."""


def unit_text(units: tuple[str, ...]) -> str:
    """The CF ``units`` attribute of a vector: its components' units in order, e.g.
    ``"m, m, m, rad, rad"``."""
    return ", ".join(units)


ETA = unit_text(ETA_UNITS)
"""``"m, m, m, rad, rad"``."""
NU = unit_text(NU_UNITS)
"""``"m/s, m/s, m/s, rad/s, rad/s"``."""
ACCEL = unit_text(ACCEL_UNITS)
"""``"m/s², m/s², m/s², rad/s², rad/s²"``."""
FORCE = unit_text(FORCE_UNITS)
"""``"N, N, N, N·m, N·m"``."""


DOF6_NAMES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi")
"""η of a 6-DOF rigid body: x, y, z (NED) [m], roll φ, pitch θ, yaw ψ [rad] (zyx Euler)."""
BODY6_NAMES: tuple[str, ...] = ("u", "v", "w", "p", "q", "r")
"""ν of a 6-DOF rigid body: u, v, w [m/s], p, q, r [rad/s] (body frame)."""
ETA6_UNITS: tuple[str, ...] = ("m", "m", "m", "rad", "rad", "rad")
NU6_UNITS: tuple[str, ...] = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
FORCE6_UNITS: tuple[str, ...] = ("N", "N", "N", "N·m", "N·m", "N·m")


def accel_units(nu_units: tuple[str, ...]) -> tuple[str, ...]:
    """The units of ν̇ from those of ν (``m/s`` → ``m/s²``)."""
    return tuple(u.replace("/s", "/s²") for u in nu_units)


def units_for(units: str | tuple[str, ...], vehicle: type) -> str | tuple[str, ...]:
    """``units`` written for the paper's 5-DOF vehicle (one of the η, ν, η̈ or τ families, as a
    tuple or as :func:`unit_text`) in the DOFs of ``vehicle`` (a vehicle class with
    ``eta_units``, ``nu_units``, ``force_units``); anything else unchanged."""
    fams = {ETA_UNITS: vehicle.eta_units, NU_UNITS: vehicle.nu_units,
            ACCEL_UNITS: accel_units(vehicle.nu_units), FORCE_UNITS: vehicle.force_units}
    if isinstance(units, tuple):
        return fams.get(units, units)
    for five, mine in fams.items():
        if units == unit_text(five):
            return unit_text(mine)
    return units


def dofs_in_table(columns: Any) -> tuple[str, ...]:
    """The DOF names of a run table (sweep, comparison) from its per-DOF ``settling_{dof}_s``
    columns, in η order: the 5-DOF names, or the 6-DOF ones for a table of 6-DOF runs."""
    cols = set(columns)
    return tuple(d for d in DOF6_NAMES if f"settling_{d}_s" in cols)
