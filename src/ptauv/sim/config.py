"""The integration settings of a run (static: a change recompiles)."""

from __future__ import annotations

import numpy as np

from ..blocks import ParameterError, config_block, option, param

FLOAT32_MAX_STEPS = 2 ** 17
"""The most steps a float32 run may take (``precision = "float32"``): float32's spacing near
t = k·dt stays ≤ dt/64 up to k = 2¹⁷."""


@config_block
class SimConfig:
    """Integration settings (static: a change recompiles). ``t_final``, ``log_interval`` and
    ``control_period`` must be whole numbers of steps ``dt``, and ``log_interval`` must divide
    ``t_final``."""

    dt: float = param(1e-3, units="s", doc="RK4 step", gt=0, le=0.1)
    t_final: float = param(100.0, units="s", doc="horizon (the paper's figures: 100 s)", gt=0,
                           le=1e6)
    log_interval: float = param(0.01, units="s", doc="output decimation (settling-time "
                                "resolution)", gt=0)
    control_period: float | None = param(None, units="s", doc="sampled control: the "
                                         "discrete controller's step() runs every period and "
                                         "its command is held; absent = continuous-time "
                                         "controller evaluated at every RK4 stage", gt=0,
                                         optional=True)
    control_delay: bool = option(False, doc="sampled control: apply each command one "
                                 "control period late (computation delay)")
    pitch_limit_deg: float = param(85.0, units="deg", doc="|θ| at which a run is stopped", gt=0,
                                   lt=90, why="J(η) is singular at |θ| = 90°")
    precision: str = option("float64", choices=("float64", "float32"), doc="the loop's "
                            "floating-point type: float32 is a faster mode for studies, its "
                            "effect on the results measured in docs/precision.md")

    def _validate(self) -> None:
        self._whole("t_final", self.t_final, self.dt)
        li = self._whole("log_interval", self.log_interval, self.dt)
        if self.n_steps % li:
            raise ParameterError("log_interval", self.log_interval,
                                 f"a divisor of t_final = {self.t_final} s in whole steps of dt")
        if self.control_period is not None:
            self._whole("control_period", self.control_period, self.dt)
        elif self.control_delay:
            raise ParameterError("control_delay", True, "false without control_period",
                                 "the delay is one control period")
        if self.precision == "float32" and self.n_steps > FLOAT32_MAX_STEPS:
            raise ParameterError("t_final", self.t_final, f"at most 2^17 steps of dt = "
                                 f"{self.dt} s ({FLOAT32_MAX_STEPS * self.dt:g} s) with "
                                 "precision = 'float32'",
                                 "float32 time t = k·dt resolves dt/64 up to there")

    @staticmethod
    def _whole(name: str, value: float, dt: float) -> int:
        n = round(value / dt)
        if n < 1 or abs(n * dt - value) > 1e-9 * max(1.0, value):
            raise ParameterError(name, value, f"a whole multiple of dt = {dt} s")
        return n

    @property
    def n_steps(self) -> int:
        return round(self.t_final / self.dt)

    @property
    def log_every(self) -> int:
        return round(self.log_interval / self.dt)

    @property
    def control_every(self) -> int:
        return 0 if self.control_period is None else round(self.control_period / self.dt)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_steps // self.log_every + 1) * self.log_every * self.dt
