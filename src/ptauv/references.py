"""Reference trajectories η_d(t) with analytic first and second derivatives (SPEC section 4).

Every reference is a callable ``ref(t) -> (η_d, η̇_d, η̈_d)`` in the η frame (NED position [m],
pitch and yaw [rad]) and a pytree, so its numeric parameters batch with ``jax.vmap``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax import Array

from ._pytree import check, pytree_dataclass, static_field, to_plain

RefSample = tuple[Array, Array, Array]


@pytree_dataclass
class Spiral:
    """Helix: x = cx + R sin(ωt), y = cy + R cos(ωt), z = z0 + climb·t, θ = pitch, ψ = yaw.

    The default is the paper's eq 57: η_d = [2 sin 0.1t, 2 cos 0.1t, −0.01t, 0, 0].
    Units: radius, centre, z0 [m]; omega [rad/s]; climb [m/s] (NED: negative rises);
    pitch, yaw [rad].
    """

    radius: Any = 2.0
    omega: Any = 0.1
    climb: Any = -0.01
    cx: Any = 0.0
    cy: Any = 0.0
    z0: Any = 0.0
    pitch: Any = 0.0
    yaw: Any = 0.0

    kind: ClassVar[str] = "spiral"

    def _validate(self) -> None:
        check("radius", np.asarray(self.radius), lambda v: v >= 0, "radius ≥ 0 m")

    def __call__(self, t: Array) -> RefSample:
        R, w = self.radius, self.omega
        s, c = jnp.sin(w * t), jnp.cos(w * t)
        z = jnp.zeros_like(s)
        eta = jnp.stack([self.cx + R * s, self.cy + R * c, self.z0 + self.climb * t,
                         z + self.pitch, z + self.yaw])
        deta = jnp.stack([R * w * c, -R * w * s, z + self.climb, z, z])
        ddeta = jnp.stack([-R * w * w * s, -R * w * w * c, z, z, z])
        return eta, deta, ddeta

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@pytree_dataclass
class Circle:
    """Horizontal circle at constant depth: x = cx + R sin(ωt), y = cy + R cos(ωt), z = depth.

    With ``yaw_tangent`` (static) the yaw reference follows the path tangent, ψ_d = yaw − ωt
    (ψ_d = 0 at t = 0 is the +x direction of travel); otherwise ψ_d = yaw. Pitch is ``pitch``.
    """

    radius: Any = 2.0
    omega: Any = 0.1
    cx: Any = 0.0
    cy: Any = 0.0
    depth: Any = 0.0
    pitch: Any = 0.0
    yaw: Any = 0.0
    yaw_tangent: bool = static_field(False)

    kind: ClassVar[str] = "circle"

    def _validate(self) -> None:
        check("radius", np.asarray(self.radius), lambda v: v >= 0, "radius ≥ 0 m")

    def __call__(self, t: Array) -> RefSample:
        R, w = self.radius, self.omega
        s, c = jnp.sin(w * t), jnp.cos(w * t)
        z = jnp.zeros_like(s)
        if self.yaw_tangent:
            psi, dpsi = self.yaw - w * t, z - w
        else:
            psi, dpsi = z + self.yaw, z
        eta = jnp.stack([self.cx + R * s, self.cy + R * c, z + self.depth, z + self.pitch, psi])
        deta = jnp.stack([R * w * c, -R * w * s, z, z, dpsi])
        ddeta = jnp.stack([-R * w * w * s, -R * w * w * c, z, z, z])
        return eta, deta, ddeta

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@pytree_dataclass
class Line:
    """Straight line at constant rate: η_d = start + velocity·t (all five components).

    Units: start [m, m, m, rad, rad]; velocity [m/s, m/s, m/s, rad/s, rad/s].
    """

    start: Any = (0.0, 0.0, 0.0, 0.0, 0.0)
    velocity: Any = (0.5, 0.0, 0.0, 0.0, 0.0)

    kind: ClassVar[str] = "line"
    _vector_fields: ClassVar[dict[str, int]] = {"start": 5, "velocity": 5}

    def __call__(self, t: Array) -> RefSample:
        v = jnp.asarray(self.velocity)
        return jnp.asarray(self.start) + v * t, v + 0.0 * t, jnp.zeros_like(v) * t

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


REFERENCES: dict[str, type] = {"spiral": Spiral, "circle": Circle, "line": Line}
