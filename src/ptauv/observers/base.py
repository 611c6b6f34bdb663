"""The disturbance-observer interface.

An observer outputs F_r ≈ f_l (the lumped disturbance, body frame [N, N·m]) from the measured
η, ν and the applied sat(τ_c). It is a frozen pytree with pure methods:

``init_state(sig, vehicle) -> state``
``estimate(state, sig, vehicle) -> F``
    the estimate computable from its state and measurements.
``state_derivative(state, sig, vehicle, tau_sat, f_l_true) -> d state / dt``

Class attributes: ``name`` and ``oracle``. An *oracle* observer needs the true f_l (the paper's
observer, SPEC 6.1): then F_r = estimate(...) + f_l, the resulting algebraic loop is solved by the
simulator, and ``f_l_true`` is passed to ``state_derivative``. Implementable observers have
``oracle = False`` and must ignore ``f_l_true``.
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

import jax.numpy as jnp
from jax import Array

from .._pytree import pytree_dataclass
from ..params import VehicleParams
from ..signals import Signals


class Observer(Protocol):
    name: ClassVar[str]
    oracle: ClassVar[bool]

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any: ...

    def estimate(self, state: Any, sig: Signals, vehicle: VehicleParams) -> Array: ...

    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> Any: ...


@pytree_dataclass
class NoObserver:
    """F_r ≡ 0: the controller gets no disturbance estimate."""

    name: ClassVar[str] = "none"
    oracle: ClassVar[bool] = False

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def estimate(self, state: Any, sig: Signals, vehicle: VehicleParams) -> Array:
        return jnp.zeros_like(sig.nu)

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()

    def to_dict(self) -> dict[str, Any]:
        return {}
