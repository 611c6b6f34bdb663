"""The controller and observer interfaces (explicit base classes).

A **controller** is a frozen pytree block (gains are leaves and batch with ``jax.vmap``; options
that change the computation are static) registered under kind ``controller``. It implements

``init_state(sig, vehicle) -> state``
    its own state at t = 0 (any pytree; ``()`` for a static controller);
``command(state, sig, vehicle, F_r) -> (tau_c, outputs)``
    the commanded body-frame input τ_c [N, N·m] given the disturbance estimate ``F_r``, and a
    dict of its internals to log (5-vectors; each described in :attr:`Controller.logged`);
``state_derivative(state, sig, vehicle, tau_c, tau_sat, F_r, outputs) -> d state / dt``
    which may use the saturation deficit ``tau_sat − tau_c``;
``bound() -> float | None``
    its guaranteed settling bound [s], or ``None`` when it has none (reported as "no bound");
``extra_metrics(t, logs) -> dict``
    metrics only this controller can compute from its own logged internals.

An **observer** (kind ``observer``) outputs F_r ≈ f_l, the lumped disturbance (body frame
[N, N·m]), from the measured η, ν and the applied sat(τ_c): ``init_state``, ``estimate`` and
``state_derivative``. An *oracle* observer (``oracle = True``) needs the true f_l: then
F_r = estimate(...) + f_l, the simulator solves the resulting algebraic loop and passes
``f_l_true`` to ``state_derivative``; implementable observers ignore ``f_l_true``.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np
from jax import Array

from ..blocks import Param, to_plain
from ..model.params import VehicleParams
from ..paper import PAPER_T_C0
from .signals import Signals


class Logged(NamedTuple):
    """Description of a logged internal: CF ``long_name``, ``units`` and its component axis
    (``"dof"``: η frame x, y, z, θ, ψ; ``"body"``: body frame)."""

    long_name: str
    units: str
    dim: str = "dof"


class Controller(abc.ABC):
    """Base class of every controller block (see the module docstring)."""

    kind: ClassVar[str]
    affine_in_estimate: ClassVar[bool] = True
    """τ_c is affine in F_r with slope −I (the oracle loop then has a closed form)."""
    aux: ClassVar[str] = "none"
    """The auxiliary anti-saturation system in use (an option field on controllers with one)."""
    logged: ClassVar[Mapping[str, Logged]] = {}
    """The internals ``command`` returns, with their descriptions."""
    file_inputs: ClassVar[Mapping[str, Param]] = {}
    """Convenience keys a scenario file may give instead of fields (e.g. ``T_c``); resolved by
    :meth:`apply_inputs` before the block is built."""

    @abc.abstractmethod
    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any: ...

    @abc.abstractmethod
    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]: ...

    @abc.abstractmethod
    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams, tau_c: Array,
                         tau_sat: Array, F_r: Array, outputs: dict[str, Array]) -> Any: ...

    def bound(self) -> float | None:
        """The guaranteed settling bound [s], or ``None`` (no bound)."""
        return None

    def extra_metrics(self, t: np.ndarray, logs: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """Metrics from this controller's own internals (``logs``: name → (time, 5) array)."""
        return {}

    @classmethod
    def apply_inputs(cls, table: dict[str, Any]) -> dict[str, Any]:
        """Resolve :attr:`file_inputs` in a validated file table into field values."""
        return table

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


class Observer(abc.ABC):
    """Base class of every disturbance-observer block (see the module docstring)."""

    kind: ClassVar[str]
    oracle: ClassVar[bool] = False
    file_inputs: ClassVar[Mapping[str, Param]] = {}

    @abc.abstractmethod
    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any: ...

    @abc.abstractmethod
    def estimate(self, state: Any, sig: Signals, vehicle: VehicleParams) -> Array: ...

    @abc.abstractmethod
    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> Any: ...

    def error_window_start(self) -> float:
        """Start [s] of the window where the estimation error is scored: the observer's own
        predefined time, or the paper's T_c0 = 2 s for observers without one (so all observers
        are compared over the same window)."""
        return PAPER_T_C0

    @property
    def label(self) -> str:
        """Name for tables and legends (oracles say so)."""
        return f"{self.kind} (oracle)" if self.oracle else self.kind

    @classmethod
    def apply_inputs(cls, table: dict[str, Any]) -> dict[str, Any]:
        return table

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)

def max_abs_finite(x: np.ndarray) -> list[float | None]:
    """Per-DOF max |x| over time ignoring NaN (None where a DOF has no finite sample)."""
    a = np.abs(np.asarray(x, dtype=float))
    fin = np.isfinite(a)
    return [float(a[fin[:, j], j].max()) if fin[:, j].any() else None for j in range(a.shape[1])]
