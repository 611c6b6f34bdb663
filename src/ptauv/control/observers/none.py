"""No observer: F_r ≡ 0."""

from __future__ import annotations

from typing import Any, ClassVar

import jax.numpy as jnp
from jax import Array

from ...blocks import pytree_block
from ...model.params import VehicleParams
from ...registry import register
from ..base import Observer
from ..signals import Signals


@register("observer", "none")
@pytree_block
class NoObserver(Observer):
    """F_r ≡ 0: the controller gets no disturbance estimate."""

    float32_sampled: ClassVar[bool] = True  # measured: docs/precision.md

    def init_state(self, sig: Signals, vehicle: VehicleParams) -> tuple[()]:
        return ()

    def estimate(self, state: Any, sig: Signals, vehicle: VehicleParams) -> Array:
        return jnp.zeros_like(sig.nu)

    def state_derivative(self, state: Any, *args: Any) -> tuple[()]:
        return ()
