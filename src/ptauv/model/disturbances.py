"""External disturbances d(t), body frame [N, N, N, N·m, N·m] (SPEC section 4).

A disturbance is a registered block (kind ``disturbance``) callable as ``d(t)``; its
``scaled(s)`` copy multiplies the disturbance by ``s`` (sweeps sample amplitude scales).
"""

from __future__ import annotations

import abc
import math
from typing import Any

import jax.numpy as jnp
from jax import Array

from ..blocks import Param, param, pytree_block, to_plain
from ..frames import FORCE_UNITS
from ..registry import register
from . import trig as _trig


class Disturbance(abc.ABC):
    """Base class of disturbance blocks (registry kind ``disturbance``)."""

    kind: str
    study_table = "disturbance"
    """The studies' table of its parameters (``[sample.disturbance]``, ``[search.disturbance]``)."""
    study_inputs: dict[str, Param] = {
        "amplitude_scale": Param(1.0, ge=0, sample=True, search="smooth",
                                 doc="one factor per run multiplying the disturbance")}
    """Values a study may give that are not fields: applied by :meth:`with_study_input`."""

    def with_study_input(self, name: str, value: Any) -> Disturbance:
        """This disturbance with a study input applied (``amplitude_scale``: :meth:`scaled`)."""
        if name != "amplitude_scale":
            raise KeyError(name)
        return self.scaled(value)

    @abc.abstractmethod
    def __call__(self, t: Array) -> Array:
        """d(t): the external disturbance at time ``t`` [s], body frame [N, N·m], one value per
        DOF of the vehicle (a JAX function of ``t``; a scalar is broadcast to every DOF)."""

    @abc.abstractmethod
    def scaled(self, s: Any) -> Disturbance:
        """This disturbance multiplied by ``s`` (a scalar, or one per run of a batch: amplitudes
        with a leading run axis)."""

    def amplitudes(self) -> Any:
        """Per-DOF amplitude [N, N·m] (what sweeps record and scale); zero by default (a
        scalar: every DOF)."""
        return 0.0

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@register("disturbance", "sinusoidal")
@pytree_block
class SinusoidalDisturbance(Disturbance):
    """d_i(t) = offset_i + amplitude_i · sin(omega_i t + phase_i).

    The default is the paper's eq 58 in 5-DOF order (the roll term dropped):
    d = [−1.5 sin 0.6t, −sin 0.5t, −2 sin 0.4t, −3 cos 0.3t, −2 sin 0.1t].
    """

    amplitude: Any = param((-1.5, -1.0, -2.0, -3.0, -2.0), units=FORCE_UNITS,
                           doc="amplitude per DOF (paper eq 58)", dof=True)
    omega: Any = param((0.6, 0.5, 0.4, 0.3, 0.1), units="rad/s", doc="angular frequency", dof=True)
    phase: Any = param((0.0, 0.0, 0.0, math.pi / 2, 0.0), units="rad", doc="phase",
                       search="smooth", dof=True)
    offset: Any = param((0.0, 0.0, 0.0, 0.0, 0.0), units=FORCE_UNITS, doc="constant offset",
                        dof=True)

    @classmethod
    def zero(cls, n_dof: int = 5) -> SinusoidalDisturbance:
        """A sinusoidal disturbance with zero amplitude and offset on ``n_dof`` DOFs."""
        z = (0.0,) * n_dof
        return cls(amplitude=z, omega=z, phase=z, offset=z)

    def __call__(self, t: Array) -> Array:
        return self.offset + self.amplitude * _trig.sin(self.omega * t + self.phase)

    def scaled(self, s: Any) -> SinusoidalDisturbance:
        """The amplitude multiplied by ``s`` (``s`` of shape (n,) scales a batch of n)."""
        import dataclasses

        amp = jnp.asarray(self.amplitude) * jnp.asarray(s, dtype=float)[..., None]
        return dataclasses.replace(self, amplitude=amp)

    def amplitudes(self) -> Any:
        import numpy as np

        return np.asarray(self.amplitude)


@register("disturbance", "none")
@pytree_block
class NoDisturbance(Disturbance):
    """d(t) ≡ 0 (on every DOF of the vehicle)."""

    def __call__(self, t: Array) -> Array:
        return jnp.zeros(()) * t

    def scaled(self, s: Any) -> NoDisturbance:
        return self
