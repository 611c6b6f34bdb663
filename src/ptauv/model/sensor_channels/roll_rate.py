"""Roll rate p [rad/s] from the gyro (6-DOF vehicles; the 5-DOF vehicle has no roll)."""

from __future__ import annotations

import math
from typing import Any

from ...blocks import param, pytree_block
from ...registry import register
from ..sensors import SensorChannel

_DEG = math.pi / 180.0


@register("sensor", "roll_rate")
@pytree_block
class RollRate(SensorChannel):
    """Roll rate p [rad/s] from the gyro that gives q, r (channel ``rate``): the same defaults,
    100 Hz and σ = 0.1 °/s. Ignored on a vehicle without roll (the paper's 5-DOF model)."""

    measures = ('p',)
    key = 65
    rate: Any = param(100.0, units="Hz", gt=0, doc="roll-rate rate (gyro)")
    sigma: Any = param(0.1 * _DEG, units="rad/s", ge=0, doc="roll-rate noise σ")
    bias: Any = param(0.0, units="rad/s", doc="roll-rate bias")
