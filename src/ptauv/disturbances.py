"""External disturbances d(t), body frame [N, N, N, N·m, N·m] (SPEC section 4)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from ._pytree import pytree_dataclass, to_plain


@pytree_dataclass
class SinusoidalDisturbance:
    """d_i(t) = offset_i + amplitude_i · sin(omega_i t + phase_i).

    Units: amplitude/offset in N (DOFs x, y, z) or N·m (θ, ψ); omega in rad/s; phase in rad.
    The default is the paper's eq 58 in 5-DOF order (the roll term dropped):
    d = [−1.5 sin 0.6t, −sin 0.5t, −2 sin 0.4t, −3 cos 0.3t, −2 sin 0.1t].
    """

    amplitude: Any = (-1.5, -1.0, -2.0, -3.0, -2.0)
    omega: Any = (0.6, 0.5, 0.4, 0.3, 0.1)
    phase: Any = (0.0, 0.0, 0.0, math.pi / 2, 0.0)
    offset: Any = (0.0, 0.0, 0.0, 0.0, 0.0)

    kind: ClassVar[str] = "sinusoidal"
    _vector_fields: ClassVar[dict[str, int]] = {"amplitude": 5, "omega": 5, "phase": 5,
                                                 "offset": 5}

    @classmethod
    def zero(cls) -> SinusoidalDisturbance:
        """No disturbance."""
        z = (0.0,) * 5
        return cls(amplitude=z, omega=z, phase=z, offset=z)

    def __call__(self, t: Array) -> Array:
        return self.offset + self.amplitude * jnp.sin(self.omega * t + self.phase)

    def bound(self) -> Any:
        """sup_t |d_i(t)| per DOF."""
        import numpy as np

        return np.abs(np.asarray(self.offset)) + np.abs(np.asarray(self.amplitude))

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)
