"""Ocean current (``[current]``): constant, or first-order Gauss–Markov, in the NED frame.

The plant integrates the velocity relative to the water, ν_r = ν − [Rᵀ V_cⁿ; 0] (0: the
angular components), for an irrotational current V_cⁿ = [north, east, down] [m/s]
(T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed., Wiley
2021, chapter 10 "Environmental forces and moments", section 10.3 "Ocean currents"; the
relative-velocity equations of motion):

    η̇ = J(η) ν_r + [V_cⁿ; 0],   M ν̇_r + C(ν_r) ν_r + D(ν_r) ν_r + g(η) = τ_act.

For a constant irrotational current this is exact whatever the vehicle's weight and buoyancy:
with ν_c = [Rᵀ V_cⁿ; 0], ν̇_c = −ω × ν_c in the body frame, so the rigid-body terms satisfy
M_RB ν̇ + C_RB(ν)ν = M_RB ν̇_r + C_RB(ν_r)ν_r (Fossen 2021, Property 10.1; the products, not the
matrices, are what is used here) and the added mass and damping act on ν_r. For a current that
varies in time (Gauss–Markov) the model neglects the net effect of the water's acceleration on
the body: the Froude–Krylov force ρ∇ Rᵀ V̇_cⁿ (at the centre of buoyancy r_b) against the
rigid-body term m Rᵀ V̇_cⁿ (at r_g), i.e. (m − ρ∇) Rᵀ V̇_cⁿ and (m r_g − ρ∇ r_b) × Rᵀ V̇_cⁿ.
They cancel for a neutrally buoyant vehicle with r_g = r_b; for the BlueROV2 Heavy preset
(m − ρ∇ = 0.1 kg, |r_g − r_b| = 1 cm) the neglected force is 0.1 kg times the current's
acceleration, against hull forces of newtons, for the slowly varying currents this model is
for (correlation times of minutes). The current is
irrotational (no angular component). The controller and the observer see the
velocity over ground, ν = ν_r + [Rᵀ V_cⁿ; 0] (what a DVL locked on the bottom and a gyro
measure); what the current does to the model they use is part of their lumped disturbance.

Gauss–Markov: each component is an Ornstein–Uhlenbeck process around ``velocity`` with
correlation time ``time_constant`` and stationary standard deviation ``sigma``, advanced once
per integration step by its exact discrete update
V_{k+1} = V̄ + e^{−Δt/T}(V_k − V̄) + σ √(1 − e^{−2Δt/T}) w_k, w_k ~ N(0, I) drawn from
``fold_in(key(seed), k)``, and held over the RK4 stages. It starts at the mean.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from jax import Array

from ..blocks import option, param, pytree_block, to_plain

_V = ("m/s", "m/s", "m/s")


@pytree_block
class OceanCurrent:
    """An ocean current in the NED frame: ``constant`` or ``gauss_markov`` (see the module)."""

    model: str = option("constant", choices=("constant", "gauss_markov"),
                        doc="constant, or first-order Gauss–Markov around the mean")
    velocity: Any = param((0.0, 0.0, 0.0), units=_V, size=3,
                          doc="(mean) current velocity V_c in NED: north, east, down")
    time_constant: Any = param(300.0, units="s", gt=0,
                               doc="Gauss–Markov correlation time T")
    sigma: Any = param((0.0, 0.0, 0.0), units=_V, size=3, ge=0,
                       doc="Gauss–Markov stationary standard deviation per component")
    seed: Any = param(0.0, ge=0, lt=2**32, integer=True, doc="Gauss–Markov noise seed")

    @property
    def varies(self) -> bool:
        """True when the current has a state that changes (Gauss–Markov)."""
        return self.model == "gauss_markov"

    def initial(self) -> Array:
        """V_c at t = 0 [m/s]: the mean."""
        return jnp.asarray(self.velocity, dtype=float)

    def advance(self, v: Array, k: Array, dt: float) -> Array:
        """V_c after step k (exact discrete Ornstein–Uhlenbeck update; constant: unchanged)."""
        if not self.varies:
            return v
        a = jnp.exp(-dt / jnp.asarray(self.time_constant))
        key = jax.random.fold_in(jax.random.key(jnp.asarray(self.seed).astype(jnp.uint32)), k)
        w = jax.random.normal(key, (3,), dtype=v.dtype)
        mean = jnp.asarray(self.velocity)
        return mean + a * (v - mean) + jnp.asarray(self.sigma) * jnp.sqrt(1.0 - a * a) * w

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


def _rt(tr: Any, vc: Array) -> Array:
    from .plant import J_inv_mul
    from .rigid_body import Trig6

    pad = 3 if isinstance(tr, Trig6) else 2  # the angular components of the vehicle's ν
    return J_inv_mul(tr, jnp.concatenate([vc, jnp.zeros(pad, dtype=vc.dtype)]))


def ground_velocity(tr: Any, nu_r: Array, vc: Array) -> Array:
    """ν = ν_r + [Rᵀ V_cⁿ; 0]: body-frame velocity over ground from the relative one (the
    angular entries of J⁻¹[V_c; 0] are 0)."""
    return nu_r + _rt(tr, vc)


def ground_acceleration(eta: Array, eta_dot: Array, nud_r: Array, vc: Array) -> Array:
    """ν̇ = ν̇_r + d/dt(Rᵀ(η)) V_cⁿ for a current held over the step: the rotation's rate of
    change along η̇, differentiated exactly for the vehicle's R (``jax.jvp``)."""
    from .plant import trig

    _, d = jax.jvp(lambda e: _rt(trig(e), vc), (eta,), (eta_dot,))
    return nud_r + d
