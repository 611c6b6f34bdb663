"""Roll φ [rad] from the AHRS (6-DOF vehicles; the 5-DOF vehicle has no roll)."""

from __future__ import annotations

import math
from typing import Any

from ...blocks import param, pytree_block
from ...registry import register
from ..sensors import SensorChannel

_DEG = math.pi / 180.0


@register("sensor", "roll")
@pytree_block
class Roll(SensorChannel):
    """Roll φ [rad] from the AHRS that gives θ, ψ (channel ``attitude``): the same defaults,
    100 Hz and σ = 0.2°. Ignored on a vehicle without roll (the paper's 5-DOF model)."""

    measures = ('phi',)
    key = 64
    rate: Any = param(100.0, units="Hz", gt=0, doc="roll rate (AHRS)")
    sigma: Any = param(0.2 * _DEG, units="rad", ge=0, doc="roll noise σ")
    bias: Any = param(0.0, units="rad", doc="roll bias")
