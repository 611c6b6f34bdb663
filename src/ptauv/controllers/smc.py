"""Predefined-time sliding-mode controller with an auxiliary anti-saturation system (Case 1,
SPEC section 7)."""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from .._pytree import ParameterError, check, pytree_dataclass, static_field, to_plain
from ..params import VehicleParams
from ..plant import M_eta_inv_mul, body_command
from ..pt import phi_sig_set, pt_term
from ..signals import Signals

AUX_MODES = ("paper", "antiwindup", "none")


def aux_paper_rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array,
                   pt_chi: Array) -> Array:
    """The paper's auxiliary system (eq 26 / eq 47), with s = S (Case 1) or z2 (Case 2):
    ‖χ‖ > χ0: χ̇ = −k χ + a − (|sᵀa| + ½‖a‖²)/‖χ‖² χ − PT(χ); else χ̇ = −k χ − PT(χ)."""
    n2 = jnp.sum(chi * chi)
    big = n2 > chi0 * chi0
    safe = jnp.where(big, n2, 1.0)
    corr = (jnp.abs(jnp.sum(s * a)) + 0.5 * jnp.sum(a * a)) / safe
    branch1 = -k_chi * chi + a - corr * chi - pt_chi
    branch2 = -k_chi * chi - pt_chi
    return jnp.where(big, branch1, branch2)


@pytree_dataclass
class PTSlidingMode:
    """Predefined-time sliding-mode controller (paper eq 22–26 as corrected by SPEC 7).

    Surface S = η̇_e + C1 η_e + k_f [φ(η_e) + 5^{p2/2} sig^{1+p2}(η_e)], k_f = π/(2 p2 T_f), with
    the C¹-regularised φ (width ``eps``); the reaching law uses PT_{T_s}(·; p1, 15^{p1/2}).
    τ_c = M J⁻¹ (a_des − J̇ν) + Cν + Dν + g − F_r with
    a_des = η̈_d − C1 η̇_e − k_f [φ'(η_e) + 5^{p2/2}(1+p2)|η_e|^{p2}] ⊙ η̇_e + (reaching terms).

    ``aux`` (static) selects the auxiliary system: ``"paper"`` (eq 26: starting from χ(0) = 0 it
    stays 0 — see the docs), ``"antiwindup"`` (ours: χ̇ = −k_χ χ − PT(χ) + M_η⁻¹Δτ and the
    reaching law on S̄ = S − χ), or ``"none"``. Predefined settling bound T_c = T_s + T_f [s].

    Units: C1 [1/s], T_s, T_f [s], k_chi [1/s], chi0 [m/s] (η-frame velocity units).
    """

    C1: Any = 1.0
    T_s: Any = 10.0
    T_f: Any = 5.0
    p1: Any = 7.0 / 13.0
    p2: Any = 1.0 / 5.0
    k_chi: Any = 2.0
    chi0: Any = 0.05
    eps: Any = 1e-3
    aux: str = static_field("paper")

    name: ClassVar[str] = "smc"
    affine_in_estimate: ClassVar[bool] = True

    def _validate(self) -> None:
        if self.aux not in AUX_MODES:
            raise ParameterError("aux", self.aux, f"one of {list(AUX_MODES)}")
        check("C1", self.C1, lambda v: v >= 0, "C1 ≥ 0")
        check("T_s", self.T_s, lambda v: v > 0, "T_s > 0 s")
        check("T_f", self.T_f, lambda v: v > 0, "T_f > 0 s")
        check("p1", self.p1, lambda v: (v > 0) & (v < 1), "0 < p1 < 1")
        check("p2", self.p2, lambda v: (v > 0) & (v < 1), "0 < p2 < 1")
        check("k_chi", self.k_chi, lambda v: v >= 0, "k_chi ≥ 0")
        check("chi0", self.chi0, lambda v: v > 0, "chi0 > 0")
        check("eps", self.eps, lambda v: v > 0, "eps > 0")

    def bound(self) -> float:
        """Predefined settling bound T_c = T_s + T_f [s]."""
        return float(self.T_s + self.T_f)

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> dict[str, Array]:
        return {"chi": jnp.zeros_like(sig.nu)}

    def _pt(self, x: Array) -> Array:
        return pt_term(x, self.T_s, self.p1, 15.0 ** (self.p1 / 2.0))

    def surface(self, eta_e: Array, deta_e: Array) -> tuple[Array, Array]:
        """(S, the η̇_e-multiplier of Ṡ's nonlinear part) for error η_e and its rate."""
        k_f = jnp.pi / (2.0 * self.p2 * self.T_f)
        c5 = 5.0 ** (self.p2 / 2.0)
        ph, dph, hi, pw = phi_sig_set(eta_e, self.p2, self.eps)
        S = deta_e + self.C1 * eta_e + k_f * (ph + c5 * hi)
        gain = k_f * (dph + c5 * (1.0 + self.p2) * pw)
        return S, gain

    def command(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        chi = state["chi"]
        S, gain = self.surface(sig.eta_e, sig.deta_e)
        a_des = sig.ddeta_d - self.C1 * sig.deta_e - gain * sig.deta_e
        if self.aux == "antiwindup":
            Sb = S - chi
            a_des = a_des - Sb - self._pt(Sb) - self.k_chi * chi - self._pt(chi)
        else:
            a_des = a_des - S - self._pt(S) - chi
        tau = body_command(vehicle, sig.tr, sig.nu, a_des, F_r)
        return tau, {"S": S, "chi": chi}

    def state_derivative(self, state: dict[str, Array], sig: Signals, vehicle: VehicleParams,
                         tau_c: Array, tau_sat: Array, F_r: Array,
                         outputs: dict[str, Array]) -> dict[str, Array]:
        chi = state["chi"]
        if self.aux == "none":
            return {"chi": jnp.zeros_like(chi)}
        a = M_eta_inv_mul(vehicle, sig.tr, tau_sat - tau_c)
        if self.aux == "antiwindup":
            return {"chi": -self.k_chi * chi - self._pt(chi) + a}
        return {"chi": aux_paper_rate(chi, outputs["S"], a, self.k_chi, self.chi0,
                                      self._pt(chi))}

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)
