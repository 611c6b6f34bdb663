"""The paper's predefined-time disturbance observer (eq 14–17, SPEC 6.1) — an oracle.

Signals used: η, ν and the applied sat(τ_c). With ``p = M ν`` the momentum and
``n(η, ν) = C(ν)ν + D(ν)ν + g(η)``, the plant is ṗ = sat(τ_c) + f_l − n.
"""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from ...blocks import param, pytree_block
from ...frames import FORCE_UNITS
from ...model.params import VehicleParams
from ...model.plant import J_T_mul, M_eta_inv_mul, nominal_forces
from ...paper import PAPER_P1, PAPER_T_C0
from ...registry import register
from ..base import Observer
from ..pt import pt_term
from ..signals import Signals


@register("observer", "paper")
@pytree_block
class PaperObserver(Observer):
    """The paper's predefined-time observer (eq 14–17, SPEC 6.1) — an **oracle**.

    States: w (auxiliary integral, w(0) = M ν(0)) and ζ̂ (ζ̂(0) = ``zeta_hat0``, 0 in the paper).
    ζ_a = k1 (w − M ν) obeys ζ̇_a = −k1 (ζ_a + f_l); γ = k2 ζ_a;
    ζ̂̇ = −k2 k3 ζ̂ + γ̇/k2 + k3 γ + ½ M_η⁻ᵀ M_η⁻¹ ζ̃ + PT_{T_c0}(ζ̃; p1, 15^{p1/2}), ζ̃ = ζ_a − ζ̂,
    F_r = −ζ̂ − γ̇/(k1 k2). γ̇ contains the unknown f_l, so this observer is only runnable in
    simulation with the true γ̇ (``oracle = True``); then F_r = ζ_a − ζ̂ + f_l and F_r − f_l = −ζ̃
    reaches 0 before T_c0 (Theorem 1). With the paper's ζ̂(0) = 0 = ζ_a(0), ζ̃ ≡ 0 from t = 0.
    """

    k1: Any = param(1.0, units="1/s", doc="auxiliary-filter gain (paper Case 1)", gt=0)
    k2: Any = param(10.0, doc="observer gain k2 (paper Case 1)", gt=0)
    k3: Any = param(5.0, units="1/s", doc="observer gain k3 (paper Case 1)", gt=0)
    T_c0: Any = param(PAPER_T_C0, units="s", doc="observer predefined time (assumed 2 s)", gt=0)
    p1: Any = param(PAPER_P1, doc="exponent (assumed 7/13)", gt=0, lt=1)
    zeta_hat0: Any = param((0.0,) * 5, units=FORCE_UNITS, doc="initial estimate ζ̂(0) (paper: 0)",
                           dof=True)

    oracle: ClassVar[bool] = True

    def error_window_start(self) -> float:
        return float(self.T_c0)

    def init_state(self, sig_: Signals, veh: VehicleParams) -> dict[str, Array]:
        return {"w": veh.M_mul(sig_.nu), "zeta_hat": jnp.asarray(self.zeta_hat0) + 0.0}

    def _zeta_a(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return self.k1 * (st["w"] - veh.M_mul(sig_.nu))

    def estimate(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams) -> Array:
        return self._zeta_a(st, sig_, veh) - st["zeta_hat"]  # + f_l, added by the simulator

    def _zeta_hat_dot(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                      zeta_a: Array, gamma_dot: Array) -> Array:
        zt = zeta_a - st["zeta_hat"]
        damp = veh.M_inv_mul(0.5 * J_T_mul(sig_.tr, M_eta_inv_mul(veh, sig_.tr, zt)))
        c = 15.0 ** (self.p1 / 2.0)
        return (-self.k2 * self.k3 * st["zeta_hat"] + gamma_dot / self.k2
                + self.k3 * self.k2 * zeta_a + damp + pt_term(zt, self.T_c0, self.p1, c))

    def _w_dot(self, sig_: Signals, veh: VehicleParams, tau_sat: Array, zeta_a: Array) -> Array:
        return tau_sat - nominal_forces(veh, sig_.tr, sig_.nu) - zeta_a

    def state_derivative(self, st: dict[str, Array], sig_: Signals, veh: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> dict[str, Array]:
        zeta_a = self._zeta_a(st, sig_, veh)
        gamma_dot = -self.k1 * self.k2 * (zeta_a + f_l_true)
        return {"w": self._w_dot(sig_, veh, tau_sat, zeta_a),
                "zeta_hat": self._zeta_hat_dot(st, sig_, veh, zeta_a, gamma_dot)}
