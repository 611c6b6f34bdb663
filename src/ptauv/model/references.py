"""Reference trajectories η_d(t) with analytic first and second derivatives (SPEC section 4).

Every reference is a registered block (kind ``reference``) callable as
``ref(t) -> (η_d, η̇_d, η̈_d)`` in the η frame (NED position [m], pitch and yaw [rad]) and a
pytree, so its numeric parameters batch with ``jax.vmap``.
"""

from __future__ import annotations

import abc
import math
from typing import Any

import jax.numpy as jnp
from jax import Array

from ..blocks import option, param, pytree_block, to_plain
from ..frames import ETA_UNITS, NU_UNITS
from ..registry import register
from . import trig as _trig

RefSample = tuple[Array, Array, Array]
_HALF_PI = math.pi / 2
_PITCH = "a pitch reference must stay inside |θ| < 90° (J(η) is singular at cos θ = 0)"


class Reference(abc.ABC):
    """Base class of reference blocks (registry kind ``reference``)."""

    kind: str

    @abc.abstractmethod
    def __call__(self, t: Array) -> RefSample:
        """(η_d, η̇_d, η̈_d) at time ``t`` [s]: the desired NED position [m] and pitch, yaw
        [rad], and their first and second time derivatives (η frame), each a 5-vector; JAX
        functions of ``t`` (it may be traced)."""

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@register("reference", "spiral")
@pytree_block
class Spiral(Reference):
    """Helix: x = cx + R sin(ωt), y = cy + R cos(ωt), z = z0 + climb·t, θ = pitch, ψ = yaw.

    The default is the paper's eq 57: η_d = [2 sin 0.1t, 2 cos 0.1t, −0.01t, 0, 0].
    """

    radius: Any = param(2.0, units="m", doc="radius (paper eq 57)", ge=0)
    omega: Any = param(0.1, units="rad/s", doc="angular rate (paper eq 57)")
    climb: Any = param(-0.01, units="m/s", doc="vertical rate, NED: negative rises (paper)")
    cx: Any = param(0.0, units="m", doc="centre x")
    cy: Any = param(0.0, units="m", doc="centre y")
    z0: Any = param(0.0, units="m", doc="depth at t = 0")
    pitch: Any = param(0.0, units="rad", doc="constant pitch reference", gt=-_HALF_PI,
                       lt=_HALF_PI, why=_PITCH)
    yaw: Any = param(0.0, units="rad", doc="constant yaw reference")

    def __call__(self, t: Array) -> RefSample:
        R, w = self.radius, self.omega
        s, c = _trig.sincos(w * t)
        z = jnp.zeros_like(s)
        eta = jnp.stack([self.cx + R * s, self.cy + R * c, self.z0 + self.climb * t,
                         z + self.pitch, z + self.yaw])
        deta = jnp.stack([R * w * c, -R * w * s, z + self.climb, z, z])
        ddeta = jnp.stack([-R * w * w * s, -R * w * w * c, z, z, z])
        return eta, deta, ddeta


@register("reference", "circle")
@pytree_block
class Circle(Reference):
    """Horizontal circle at constant depth: x = cx + R sin(ωt), y = cy + R cos(ωt), z = depth.

    With ``yaw_tangent`` (static) the yaw reference follows the path tangent, ψ_d = yaw − ωt
    (ψ_d = 0 at t = 0 is the +x direction of travel); otherwise ψ_d = yaw. Pitch is ``pitch``.
    """

    radius: Any = param(2.0, units="m", doc="radius", ge=0)
    omega: Any = param(0.1, units="rad/s", doc="angular rate")
    cx: Any = param(0.0, units="m", doc="centre x")
    cy: Any = param(0.0, units="m", doc="centre y")
    depth: Any = param(0.0, units="m", doc="depth (NED z)")
    pitch: Any = param(0.0, units="rad", doc="constant pitch reference", gt=-_HALF_PI,
                       lt=_HALF_PI, why=_PITCH)
    yaw: Any = param(0.0, units="rad", doc="yaw offset")
    yaw_tangent: bool = option(False, doc="yaw follows the path tangent")

    def __call__(self, t: Array) -> RefSample:
        R, w = self.radius, self.omega
        s, c = _trig.sincos(w * t)
        z = jnp.zeros_like(s)
        if self.yaw_tangent:
            psi, dpsi = self.yaw - w * t, z - w
        else:
            psi, dpsi = z + self.yaw, z
        eta = jnp.stack([self.cx + R * s, self.cy + R * c, z + self.depth, z + self.pitch, psi])
        deta = jnp.stack([R * w * c, -R * w * s, z, z, dpsi])
        ddeta = jnp.stack([-R * w * w * s, -R * w * w * c, z, z, z])
        return eta, deta, ddeta


@register("reference", "line")
@pytree_block
class Line(Reference):
    """Straight line at constant rate: η_d = start + velocity·t (all five components)."""

    start: Any = param((0.0, 0.0, 0.0, 0.0, 0.0), units=ETA_UNITS,
                       doc="η_d(0)", dof=True)
    velocity: Any = param((0.5, 0.0, 0.0, 0.0, 0.0),
                          units=NU_UNITS, doc="η̇_d", dof=True)

    def __call__(self, t: Array) -> RefSample:
        v = jnp.asarray(self.velocity)
        return jnp.asarray(self.start) + v * t, v + 0.0 * t, jnp.zeros_like(v) * t
