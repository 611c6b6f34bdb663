"""Disturbance observers of SPEC section 6. All output F_r ≈ f_l (body frame [N, N·m]).

Signals used: η, ν and the applied sat(τ_c). With ``p = M ν`` the momentum and
``n(η, ν) = C(ν)ν + D(ν)ν + g(η)``, the plant is ṗ = sat(τ_c) + f_l − n.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from .._pytree import check, pytree_dataclass, to_plain
from ..params import VehicleParams
from ..plant import J_T_mul, M_eta_inv_mul, mass_vector, nominal_forces
from ..pt import pt_term, sig
from ..signals import Signals


def _check_common(obj: Any) -> None:
    check("k1", obj.k1, lambda v: v > 0, "k1 > 0")


@pytree_dataclass
class PaperObserver:
    """The paper's predefined-time observer (eq 14–17, SPEC 6.1) — an **oracle**.

    States: w (auxiliary integral, w(0) = M ν(0)) and ζ̂ (ζ̂(0) = ``zeta_hat0``, 0 in the paper).
    ζ_a = k1 (w − M ν) obeys ζ̇_a = −k1 (ζ_a + f_l); γ = k2 ζ_a;
    ζ̂̇ = −k2 k3 ζ̂ + γ̇/k2 + k3 γ + ½ M_η⁻ᵀ M_η⁻¹ ζ̃ + PT_{T_c0}(ζ̃; p1, 15^{p1/2}), ζ̃ = ζ_a − ζ̂,
    F_r = −ζ̂ − γ̇/(k1 k2). γ̇ contains the unknown f_l, so this observer is only runnable in
    simulation with the true γ̇ (``oracle = True``); then F_r = ζ_a − ζ̂ + f_l and F_r − f_l = −ζ̃
    reaches 0 before T_c0 (Theorem 1). With the paper's ζ̂(0) = 0 = ζ_a(0), ζ̃ ≡ 0 from t = 0.
    """

    k1: Any = 1.0
    k2: Any = 10.0
    k3: Any = 5.0
    T_c0: Any = 2.0
    p1: Any = 7.0 / 13.0
    zeta_hat0: Any = (0.0, 0.0, 0.0, 0.0, 0.0)

    name: ClassVar[str] = "paper"
    oracle: ClassVar[bool] = True
    _vector_fields: ClassVar[dict[str, int]] = {"zeta_hat0": 5}

    def _validate(self) -> None:
        _check_common(self)
        check("k2", self.k2, lambda v: v > 0, "k2 > 0")
        check("k3", self.k3, lambda v: v > 0, "k3 > 0")
        check("T_c0", self.T_c0, lambda v: v > 0, "T_c0 > 0 s")
        check("p1", self.p1, lambda v: (v > 0) & (v < 1), "0 < p1 < 1")

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"w": mass_vector(veh) * sig_.nu, "zeta_hat": jnp.asarray(self.zeta_hat0) + 0.0}

    def _zeta_a(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return self.k1 * (st["w"] - mass_vector(veh) * sig_.nu)

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return self._zeta_a(st, sig_, veh) - st["zeta_hat"]  # + f_l, added by the simulator

    def _zeta_hat_dot(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                      zeta_a: Array, gamma_dot: Array) -> Array:
        zt = zeta_a - st["zeta_hat"]
        mvec = mass_vector(veh)
        damp = 0.5 * J_T_mul(sig_.tr, M_eta_inv_mul(veh, sig_.tr, zt)) / mvec
        c = 15.0 ** (self.p1 / 2.0)
        return (-self.k2 * self.k3 * st["zeta_hat"] + gamma_dot / self.k2
                + self.k3 * self.k2 * zeta_a + damp + pt_term(zt, self.T_c0, self.p1, c))

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        zeta_a = self._zeta_a(st, sig_, veh)
        w_dot = tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) - zeta_a
        gamma_dot = -self.k1 * self.k2 * (zeta_a + f_l_true)
        return {"w": w_dot, "zeta_hat": self._zeta_hat_dot(st, sig_, veh, zeta_a, gamma_dot)}

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@pytree_dataclass
class LevantObserver(PaperObserver):
    """The paper's observer with γ̇ from a Levant robust exact differentiator (SPEC 6.2) —
    implementable.

    e0 = r0 − γ, ṙ0 = −1.5 L^{1/2} sig^{1/2}(e0) + r1, ṙ1 = −1.1 L sign(e0), L ≥ sup|γ̈|;
    F_r = −ζ̂ − r1/(k1 k2), and r1 replaces γ̇ in ζ̂̇. States: w, ζ̂, r0, r1 (r0(0) = γ(0) = 0).
    """

    L: Any = 2000.0

    name: ClassVar[str] = "levant"
    oracle: ClassVar[bool] = False

    def _validate(self) -> None:
        super()._validate()
        check("L", self.L, lambda v: v > 0, "L > 0 (a bound on |γ̈|)")

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        st = super().init_state(sig_, veh)
        z = jnp.zeros_like(sig_.nu)
        return {**st, "r0": z, "r1": z}

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return -st["zeta_hat"] - st["r1"] / (self.k1 * self.k2)

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        zeta_a = self._zeta_a(st, sig_, veh)
        w_dot = tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) - zeta_a
        e0 = st["r0"] - self.k2 * zeta_a
        r0_dot = -1.5 * jnp.sqrt(self.L) * sig(e0, 0.5) + st["r1"]
        r1_dot = -1.1 * self.L * jnp.sign(e0)
        return {"w": w_dot, "zeta_hat": self._zeta_hat_dot(st, sig_, veh, zeta_a, st["r1"]),
                "r0": r0_dot, "r1": r1_dot}


@pytree_dataclass
class PTSMObserver:
    """Predefined-time sliding-mode observer on the momentum p = M ν (SPEC 6.3) — implementable,
    the recommended default outside the paper reproduction.

    e = p − p̂, p̂̇ = sat(τ_c) − C ν − D ν − g + v,
    v = k_o e + PT_{T_o}(e; p_o, 5^{p_o/2}) + L_o sign(e), T_lp Ḟ_r = v − F_r.
    Then ė = f_l − v: e reaches its chattering band before T_o (for L_o > sup|f_l|) and the
    low-pass filter (time constant T_lp [s]) extracts F_r ≈ f_l from the switching v.
    States: p̂ (p̂(0) = M ν(0)) and F_r (0).
    """

    k_o: Any = 5.0
    p_o: Any = 0.5
    T_o: Any = 1.0
    L_o: Any = 40.0
    T_lp: Any = 0.05

    name: ClassVar[str] = "ptsmo"
    oracle: ClassVar[bool] = False

    def _validate(self) -> None:
        check("k_o", self.k_o, lambda v: v >= 0, "k_o ≥ 0")
        check("p_o", self.p_o, lambda v: (v > 0) & (v < 1), "0 < p_o < 1")
        check("T_o", self.T_o, lambda v: v > 0, "T_o > 0 s")
        check("L_o", self.L_o, lambda v: v >= 0, "L_o ≥ 0 (should exceed sup|f_l|)")
        check("T_lp", self.T_lp, lambda v: v > 0, "T_lp > 0 s")

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"p_hat": mass_vector(veh) * sig_.nu, "F_r": jnp.zeros_like(sig_.nu)}

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return st["F_r"]

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        e = mass_vector(veh) * sig_.nu - st["p_hat"]
        c = 5.0 ** (self.p_o / 2.0)
        v = self.k_o * e + pt_term(e, self.T_o, self.p_o, c) + self.L_o * jnp.sign(e)
        return {"p_hat": tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) + v,
                "F_r": (v - st["F_r"]) / self.T_lp}

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


@pytree_dataclass
class NDObserver:
    """Chen's exponential nonlinear disturbance observer (baseline, SPEC 6.4).

    ζ_a = k1 (w − M ν), ẇ = sat(τ_c) − C ν − D ν − g − ζ_a, F_r = −ζ_a; then
    d(F_r − f_l)/dt = −k1 (F_r − f_l) − ḟ_l: exponential convergence at rate k1 [1/s].
    """

    k1: Any = 5.0

    name: ClassVar[str] = "ndo"
    oracle: ClassVar[bool] = False

    def _validate(self) -> None:
        _check_common(self)

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"w": mass_vector(veh) * sig_.nu}

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return -self.k1 * (st["w"] - mass_vector(veh) * sig_.nu)

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        zeta_a = self.k1 * (st["w"] - mass_vector(veh) * sig_.nu)
        return {"w": tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) - zeta_a}

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)
