"""What a controller or observer sees at one evaluation of the closed loop."""

from __future__ import annotations

from typing import NamedTuple

from jax import Array

from ..model.plant import J_mul, Trig, trig


class Signals(NamedTuple):
    """Measured and reference signals at time ``t`` [s].

    eta, nu: plant state (η NED/attitude, ν body frame). tr: sin/cos of θ and ψ.
    eta_d, deta_d, ddeta_d: reference and its derivatives (η frame).
    eta_e = η − η_d and deta_e = J(η)ν − η̇_d (η frame).
    dt: the step [s] over which the block's state is integrated from this evaluation (the
    simulator's RK4 step; the discrete controller's sub-step); 0 in continuous time. A
    switching term uses it to discretise its sign implicitly (:func:`ptauv.control.pt.switch`).
    """

    t: Array
    eta: Array
    nu: Array
    tr: Trig
    eta_d: Array
    deta_d: Array
    ddeta_d: Array
    eta_e: Array
    deta_e: Array
    dt: Array | float = 0.0


def from_state(t: Array, eta: Array, nu: Array, reference: tuple[Array, Array, Array],
               tr: Trig | None = None, dt: Array | float = 0.0) -> Signals:
    """The signals for time t [s], (η [NED, rad], ν [body]) and the reference
    (η_d, η̇_d, η̈_d) [η frame]; ``tr``: sin/cos of η's attitude if already computed; ``dt``:
    the integration step [s] (:attr:`Signals.dt`)."""
    eta_d, deta_d, ddeta_d = reference
    tr = trig(eta) if tr is None else tr
    return Signals(t, eta, nu, tr, eta_d, deta_d, ddeta_d, eta - eta_d, J_mul(tr, nu) - deta_d,
                   dt)
