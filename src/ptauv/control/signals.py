"""What a controller or observer sees at one evaluation of the closed loop."""

from __future__ import annotations

from typing import NamedTuple

from jax import Array

from ..model.plant import Trig


class Signals(NamedTuple):
    """Measured and reference signals at time ``t`` [s].

    eta, nu: plant state (η NED/attitude, ν body frame). tr: sin/cos of θ and ψ.
    eta_d, deta_d, ddeta_d: reference and its derivatives (η frame).
    eta_e = η − η_d and deta_e = J(η)ν − η̇_d (η frame).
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
