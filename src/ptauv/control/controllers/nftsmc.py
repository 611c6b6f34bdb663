"""Nonsingular fast terminal sliding-mode controller (Yang & Yang 2011; a baseline)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from jax import Array

from ... import frames
from ...blocks import ParameterError, param, pytree_block
from ...model.params import VehicleParams
from ...model.plant import body_command
from ...registry import register
from ..base import Controller, Logged
from ..pt import abs_pow, sig
from ..signals import Signals


@register("controller", "nftsmc")
@pytree_block
class NonsingularFastTerminalSMC(Controller):
    """Nonsingular fast terminal sliding mode (L. Yang and J. Yang, "Nonsingular fast terminal
    sliding-mode control for nonlinear dynamical systems", Int. J. Robust Nonlinear Control
    21(16), 2011), per DOF in the η frame with e = η_e, ė = η̇_e:

    s = e + α sig^{γ1}(e) + β sig^{γ2}(ė),  1 < γ2 < 2,  γ1 > γ2;
    a_des = η̈_d − (1/(β γ2)) sig^{2−γ2}(ė) (1 + α γ1 |e|^{γ1−1}) − k1 s − k2 sig^ρ(s),  0 < ρ < 1,

    mapped to the body frame by :func:`ptauv.model.plant.body_command` with the estimate F_r.
    With η̈ = a_des, ṡ = −β γ2 |ė|^{γ2−1} (k1 s + k2 sig^ρ(s)): no term divides by ė or e, so
    the law is nonsingular (the exponents 2 − γ2 and γ1 − 1 are positive). Finite-time
    convergence, but no settling bound independent of the initial state (:meth:`bound` is
    ``None``). Fractional powers use :func:`ptauv.control.pt.abs_pow` (finite value and gradient
    at 0).
    """

    alpha: Any = param((1.0,) * 5, units=("m^(1-γ1)",) * 3 + ("rad^(1-γ1)",) * 2,
                       doc="weight α of sig^{γ1}(e)", gt=0, dof=True)
    beta: Any = param((1.0,) * 5, doc="weight β of sig^{γ2}(ė) (units s^γ2 m^(1-γ2))", gt=0,
                      dof=True)
    gamma1: Any = param(2.0, doc="exponent γ1 (> γ2)", gt=1)
    gamma2: Any = param(1.5, doc="exponent γ2 (1 < γ2 < 2)", gt=1, lt=2)
    k1: Any = param((1.0,) * 5, units="1/s", doc="linear reaching gain k1", ge=0, dof=True)
    k2: Any = param((1.0,) * 5, doc="power reaching gain k2", ge=0, dof=True)
    rho: Any = param(0.5, doc="reaching exponent ρ", gt=0, lt=1)

    logged: ClassVar[dict[str, Logged]] = {
        "s": Logged("sliding variable s", frames.ETA),
    }

    def _validate(self) -> None:
        g1, g2 = np.asarray(self.gamma1, dtype=float), np.asarray(self.gamma2, dtype=float)
        if np.any(g1 <= g2):
            raise ParameterError("gamma1", g1, f"γ1 > γ2 = {g2}",
                                 "Yang & Yang's fast terminal surface needs γ1 > γ2")

    def init_state(self, sig_: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def surface(self, e: Array, de: Array) -> Array:
        """s = e + α sig^{γ1}(e) + β sig^{γ2}(ė)."""
        return e + self.alpha * sig(e, self.gamma1) + self.beta * sig(de, self.gamma2)

    def accel(self, e: Array, de: Array, ddeta_d: Array) -> tuple[Array, Array]:
        """(a_des, s) for error e and its rate ė (η frame)."""
        s = self.surface(e, de)
        eq = (sig(de, 2.0 - self.gamma2) * (1.0 + self.alpha * self.gamma1
                                            * abs_pow(e, self.gamma1 - 1.0))
              / (self.beta * self.gamma2))
        return ddeta_d - eq - self.k1 * s - self.k2 * sig(s, self.rho), s

    def command(self, state: Any, sig_: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        a_des, s = self.accel(sig_.eta_e, sig_.deta_e, sig_.ddeta_d)
        return body_command(vehicle, sig_.tr, sig_.nu, a_des, F_r), {"s": s}

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def scaled(self, c: float) -> NonsingularFastTerminalSMC:
        """Bandwidth scaled by ``c`` (time compressed by c, so ė scales by c; docs/compare.md):
        β·c^(−γ2) keeps the surface's shape in e, k1·c, k2·c² (an acceleration); α, γ1, γ2, ρ
        unchanged."""
        return NonsingularFastTerminalSMC(
            alpha=self.alpha, beta=np.asarray(self.beta) * c ** (-float(self.gamma2)),
            gamma1=self.gamma1, gamma2=self.gamma2, k1=np.asarray(self.k1) * c,
            k2=np.asarray(self.k2) * c**2, rho=self.rho)
