"""The controller interface.

A controller is a frozen pytree (gains are leaves and batch with ``jax.vmap``; options that change
the computation are static fields) with three pure methods:

``init_state(sig, vehicle) -> state``
    its own state at t = 0 (any pytree; ``()`` for a static controller).
``command(state, sig, vehicle, F_r) -> (tau_c, outputs)``
    the commanded body-frame input τ_c [N, N·m] given the disturbance estimate ``F_r`` and
    a dict of 5-vectors to log (e.g. the sliding variable ``S``).
``state_derivative(state, sig, vehicle, tau_c, tau_sat, F_r, outputs) -> d state / dt``
    which may use the saturation deficit ``tau_sat − tau_c``.

Class attributes: ``name`` (str) and ``affine_in_estimate`` (True when τ_c = τ_c|_{F=0} − F_r;
the oracle observer's algebraic loop is then solved in closed form).
"""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

from jax import Array

from ..params import VehicleParams
from ..signals import Signals


class Controller(Protocol):
    name: ClassVar[str]
    affine_in_estimate: ClassVar[bool]

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any: ...

    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]: ...

    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams, tau_c: Array,
                         tau_sat: Array, F_r: Array, outputs: dict[str, Array]) -> Any: ...
