"""Nonsingular practical predefined-time backstepping controller (Case 2, SPEC section 8)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from .._pytree import ParameterError, check, pytree_dataclass, static_field, to_plain
from ..params import VehicleParams
from ..plant import J_dot_mul, M_eta_inv_mul, M_eta_mul, body_command, nominal_forces
from ..pt import lemma2_residual, lemma2_time_bound, sig_pair
from ..signals import Signals
from .smc import aux_paper_rate

LAWS = ("std", "paper")
AUX2_MODES = ("paper", "none")


@pytree_dataclass
class PTBackstepping:
    """Nonsingular practical predefined-time backstepping (paper eq 33–47, SPEC 8).

    With k_c = π/(2 p1 T_c1) and z1 = η_e:
    ᾱ = c1 z1 + k_c [sig^{1−p1}(z1) + 15^{p1/2} sig^{1+p1}(z1)], s1 = z1ᵀᾱ,
    α_1d = −ᾱ s1 / √(s1² + ω1²) (the desired η̇_e; finite everywhere — nonsingular);
    nonlinear first-order filter α̇_1c = −σ1/T1 − k_c [sig^{1−p1}(σ1) + sig^{1+p1}(σ1)],
    σ1 = α_1c − α_1d, α_1c(0) = α_1d(0); z2 = η̇_e − α_1c;
    d̂ = J M⁻¹ (F_r − Cν − Dν − g) + J̇ν − η̈_d − α̇_1c;
    ū = z1 + c2 z2 + d̂ + k_c [sig^{1−p1}(z2) + 15^{p1/2} sig^{1+p1}(z2)] + χ2;
    ``law="std"``: u = −ū; ``law="paper"`` (eq 45): u = −ū s2/√(s2² + ω2²), s2 = z2ᵀū;
    τ_c = M J⁻¹ u. ``aux="paper"``: χ2 from eq 47 (as eq 26 with z2 for S and T_c1 for T_s);
    ``aux="none"``: χ2 ≡ 0.

    Practical settling bound √2·T_c1 [s] (Lemma 2); residual set of Theorem 4 from
    :meth:`residual_bound`. Units: c1, c2 [1/s]; T1, T_c1 [s]; ω1 [m²/s], ω2 [m²/s³].
    """

    c1: Any = 1.0
    c2: Any = 1.0
    T1: Any = 0.1
    T_c1: Any = 15.0 / math.sqrt(2.0)
    p1: Any = 7.0 / 13.0
    omega1: Any = 1e-3
    omega2: Any = 1e-3
    k_chi: Any = 2.0
    chi0: Any = 0.05
    law: str = static_field("std")
    aux: str = static_field("paper")

    name: ClassVar[str] = "backstepping"

    def _validate(self) -> None:
        if self.law not in LAWS:
            raise ParameterError("law", self.law, f"one of {list(LAWS)}")
        if self.aux not in AUX2_MODES:
            raise ParameterError("aux", self.aux, f"one of {list(AUX2_MODES)}")
        for f in ("c1", "c2", "T1", "T_c1", "omega1", "omega2", "chi0"):
            check(f, getattr(self, f), lambda v: v > 0, f"{f} > 0")
        check("k_chi", self.k_chi, lambda v: v >= 0, "k_chi ≥ 0")
        check("p1", self.p1, lambda v: (v > 0) & (v < 1), "0 < p1 < 1")

    @property
    def affine_in_estimate(self) -> bool:
        """τ_c is affine in F_r (slope −I) for the ``std`` law only."""
        return self.law == "std"

    @property
    def k_c(self) -> Any:
        return jnp.pi / (2.0 * self.p1 * self.T_c1)

    def bound(self) -> float:
        """Practical predefined settling bound √2·T_c1 [s]."""
        return lemma2_time_bound(float(self.T_c1))

    def residual_bound(self) -> dict[str, float]:
        """Theorem 4 (eq 55–56): Γ2 = 2ω1 + 2ω2 + 1 and the residual set V2 ≤ … ;
        ‖η_e‖ ≤ √V2 because V2 ≥ η_eᵀη_e."""
        gamma2 = 2.0 * float(self.omega1) + 2.0 * float(self.omega2) + 1.0
        v2 = lemma2_residual(gamma2, float(self.T_c1), float(self.p1))
        return {"Gamma2": gamma2, "V2_bound": v2, "eta_e_norm_bound": math.sqrt(v2)}

    # -- pieces -----------------------------------------------------------------------------
    def _pt15(self, x: Array) -> Array:
        lo, hi, _ = sig_pair(x, self.p1)
        return self.k_c * (lo + 15.0 ** (self.p1 / 2.0) * hi)

    def alpha_1d(self, z1: Array) -> Array:
        """The virtual control α_1d(z1) (eq 37–38)."""
        ab = self.c1 * z1 + self._pt15(z1)
        s1 = jnp.sum(z1 * ab)
        return -ab * s1 / jnp.sqrt(s1 * s1 + self.omega1 * self.omega1)

    def filter_rate(self, alpha_c: Array, alpha_d: Array) -> Array:
        """α̇_1c of the nonlinear first-order filter (eq 34/44)."""
        s = alpha_c - alpha_d
        lo, hi, _ = sig_pair(s, self.p1)
        return -s / self.T1 - self.k_c * (lo + hi)

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> dict[str, Array]:
        return {"alpha_c": self.alpha_1d(sig.eta_e), "chi": jnp.zeros_like(sig.nu)}

    def command(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        z1 = sig.eta_e
        ad = self.alpha_1d(z1)
        ac = state["alpha_c"]
        acd = self.filter_rate(ac, ad)
        z2 = sig.deta_e - ac
        chi = state["chi"] if self.aux == "paper" else jnp.zeros_like(z2)
        tail = z1 + self.c2 * z2 + self._pt15(z2) + chi
        if self.law == "std":
            # u = −ū mapped with the common body-frame map (identical to M J⁻¹ u)
            tau = body_command(vehicle, sig.tr, sig.nu, sig.ddeta_d + acd - tail, F_r)
        else:
            dhat = (M_eta_inv_mul(vehicle, sig.tr, F_r - nominal_forces(vehicle, sig.tr, sig.nu))
                    + J_dot_mul(sig.tr, sig.nu, sig.nu) - sig.ddeta_d - acd)
            ubar = tail + dhat
            s2 = jnp.sum(z2 * ubar)
            u = -ubar * s2 / jnp.sqrt(s2 * s2 + self.omega2 * self.omega2)
            tau = M_eta_mul(vehicle, sig.tr, u)
        return tau, {"z2": z2, "chi": chi, "alpha_c": ac, "sigma1": ac - ad,
                     "alpha_c_dot": acd}

    def state_derivative(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                         tau_c: Array, tau_sat: Array, F_r: Array,
                         outputs: dict[str, Array]) -> dict[str, Array]:
        chi = state["chi"]
        if self.aux == "paper":
            a = M_eta_inv_mul(vehicle, sig.tr, tau_sat - tau_c)
            # PT_{T_c1}(χ2; p1, 15^{p1/2}) has the same constant k_c = π/(2 p1 T_c1)
            dchi = aux_paper_rate(chi, outputs["z2"], a, self.k_chi, self.chi0, self._pt15(chi))
        else:
            dchi = jnp.zeros_like(chi)
        return {"alpha_c": outputs["alpha_c_dot"], "chi": dchi}

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)
