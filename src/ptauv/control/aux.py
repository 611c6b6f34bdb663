"""Auxiliary anti-saturation systems (registry kind ``aux``): the dynamics of χ.

A controller with an auxiliary system has a static option ``aux`` naming one of these and
declares, in ``aux_modes``, which ones its law supports (how χ enters the law is the
controller's: SPEC 7 and 8). Each entry gives χ̇ from χ, the controller's surface variable
``s`` (S for sliding mode, z2 for backstepping), the η-frame saturation deficit a = M_η⁻¹Δτ,
the gains k_χ, χ0 and the controller's predefined-time term PT(χ).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import Array

from ..registry import register


class AuxSystem:
    """Base class: ``rate(chi, s, a, k_chi, chi0, pt_chi) -> χ̇``."""

    kind: str

    @staticmethod
    def rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array,
             pt_chi: Array) -> Array:  # pragma: no cover - interface
        raise NotImplementedError


@register("aux", "paper")
class PaperAux(AuxSystem):
    """The paper's auxiliary system (eq 26 / eq 47):
    ‖χ‖ > χ0: χ̇ = −k χ + a − (|sᵀa| + ½‖a‖²)/‖χ‖² χ − PT(χ); else χ̇ = −k χ − PT(χ).
    From χ(0) = 0 it stays at 0 (SPEC 7, 12)."""

    @staticmethod
    def rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array, pt_chi: Array) -> Array:
        n2 = jnp.sum(chi * chi)
        big = n2 > chi0 * chi0
        safe = jnp.where(big, n2, 1.0)
        corr = (jnp.abs(jnp.sum(s * a)) + 0.5 * jnp.sum(a * a)) / safe
        branch1 = -k_chi * chi + a - corr * chi - pt_chi
        branch2 = -k_chi * chi - pt_chi
        return jnp.where(big, branch1, branch2)


@register("aux", "antiwindup")
class AntiWindupAux(AuxSystem):
    """Ours (SPEC 7): χ̇ = −k_χ χ − PT(χ) + a; the reaching law then acts on S̄ = S − χ."""

    @staticmethod
    def rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array, pt_chi: Array) -> Array:
        return -k_chi * chi - pt_chi + a


@register("aux", "none")
class NoAux(AuxSystem):
    """No auxiliary system: χ ≡ 0."""

    @staticmethod
    def rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array, pt_chi: Array) -> Array:
        return jnp.zeros_like(chi)
