"""The block interfaces of the control layer: controllers, disturbance observers and auxiliary
anti-saturation systems (explicit abstract base classes; each method says its arguments, units
and frames).

A block is a frozen pytree (``@pytree_block``: gains are leaves and batch with ``jax.vmap``;
options that change the computation are static) registered under its kind with
``@ptauv.register(kind, name)``. Every vector is in ptauv's DOF order (:mod:`ptauv.frames`):
η-frame quantities along x, y, z (NED) [m] and θ, ψ [rad]; body-frame ones along surge, sway,
heave [N or m/s] and pitch, yaw [N·m or rad/s].
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, NamedTuple

import numpy as np
from jax import Array

from ..blocks import Param, ParameterError, spec_of, to_plain
from ..model.params import VehicleParams
from ..paper import PAPER_T_C0
from .signals import Signals


class Logged(NamedTuple):
    """Description of a logged internal: CF ``long_name``, ``units`` and its component axis
    (``"dof"``: η frame x, y, z, θ, ψ; ``"body"``: body frame)."""

    long_name: str
    units: str
    dim: str = "dof"


class Gain(NamedTuple):
    """One tunable gain of a block (what ``ptauv tune`` adjusts): its name in tuning files,
    its number of parameters θ, θ → the block's field values, the block → its θ (a
    ``ValueError`` when the block's value lies outside ``interval``, where the
    parametrisation cannot start), and that interval in words."""

    name: str
    size: int
    values: Callable[[Any, Any], dict[str, Any]]
    theta: Callable[[Any], np.ndarray]
    interval: str = ""


def declared_gains(cls: type) -> dict[str, Gain]:
    """The gains of a block class declared ``tune=True`` on their parameters, each kept in its
    declared range by :meth:`ptauv.blocks.Param.tuning_map` (vectors: one θ per component)."""
    out: dict[str, Gain] = {}
    for f in dataclasses.fields(cls):
        spec = spec_of(f)
        if not isinstance(spec, Param) or spec.tune is False:
            continue
        fwd, inv = spec.tuning_map()
        size = spec.size or 1

        def values(th: Any, block: Any, name: str = f.name, fwd: Any = fwd,
                   vector: bool = spec.size is not None) -> dict[str, Any]:
            return {name: fwd(th) if vector else fwd(th[0])}

        def theta(block: Any, name: str = f.name, inv: Any = inv) -> np.ndarray:
            v = np.atleast_1d(np.asarray(getattr(block, name), dtype=float))
            return np.array([inv(float(x)) for x in v])

        out[f.name] = Gain(f.name, size, values, theta, spec.tuning_text())
    return out


class _Tunable:
    """The tuning hook shared by controllers and observers."""

    @classmethod
    def gains(cls) -> dict[str, Gain]:
        """The gains ``ptauv tune`` may tune (default: the parameters declared ``tune=True``).
        A block overrides this to tune coupled parameters together (e.g. the sliding mode's
        split T_s/T_c with T_c kept)."""
        return declared_gains(cls)


class Controller(_Tunable, abc.ABC):
    """Base class of every controller block (registry kind ``controller``).

    Class attributes: ``logged`` (the internals :meth:`command` returns, each described),
    ``affine_in_estimate`` (τ_c is affine in F_r with slope −I: the oracle observer's algebraic
    loop then has a closed form), ``file_inputs`` (convenience keys a file may give instead of
    fields, e.g. ``T_c``, resolved by :meth:`apply_inputs`).
    """

    kind: ClassVar[str]
    affine_in_estimate: ClassVar[bool] = True
    aux: ClassVar[str] = "none"
    """The auxiliary anti-saturation system in use (an option field on controllers with one)."""
    logged: ClassVar[Mapping[str, Logged]] = {}
    file_inputs: ClassVar[Mapping[str, Param]] = {}

    @abc.abstractmethod
    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any:
        """The controller's own state at the first evaluation ``sig`` (t = 0): any pytree of
        arrays (``()`` for a static law). ``vehicle``: the model the controller computes with."""

    @abc.abstractmethod
    def command(self, state: Any, sig: Signals, vehicle: VehicleParams,
                F_r: Array) -> tuple[Array, dict[str, Array]]:
        """The commanded input and the internals to log.

        Args: ``state`` (as :meth:`init_state` returns it), ``sig`` (what the controller sees:
        η, ν, the reference and the errors at time ``sig.t`` [s]), ``vehicle`` (its model),
        ``F_r`` (the observer's estimate of the lumped disturbance, body frame [N, N·m]).
        Returns (τ_c: body-frame command [N, N, N, N·m, N·m] before saturation, {name: array}
        of the internals described in :attr:`logged`)."""

    @abc.abstractmethod
    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams, tau_c: Array,
                         tau_sat: Array, F_r: Array, outputs: dict[str, Array]) -> Any:
        """d state / dt [per s] (same pytree as ``state``), given τ_c, what the actuators are
        expected to deliver (``tau_sat``: sat(τ_c), or the allocated force with thrusters; the
        saturation deficit is ``tau_sat − tau_c``), the estimate ``F_r`` and the ``outputs`` of
        :meth:`command` at the same instant."""

    def bound(self) -> float | None:
        """The guaranteed settling bound [s], or ``None`` (no bound: reported as such)."""
        return None

    def extra_metrics(self, t: np.ndarray, logs: Mapping[str, np.ndarray]) -> dict[str, Any]:
        """Metrics only this controller can compute from its logged internals (``t`` [s],
        ``logs``: name → (time, 5) array); merged into a run's metrics entry."""
        return {}

    @property
    def label(self) -> str:
        """Name for tables, titles and legends: the kind, with the auxiliary system if any."""
        return self.kind if self.aux == "none" else f"{self.kind} (aux {self.aux})"

    @classmethod
    def apply_inputs(cls, table: dict[str, Any]) -> dict[str, Any]:
        """Resolve :attr:`file_inputs` in a validated file table into field values."""
        return table

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


class Observer(_Tunable, abc.ABC):
    """Base class of every disturbance-observer block (registry kind ``observer``): it outputs
    F_r ≈ f_l, the lumped disturbance (body frame [N, N·m]), from what it sees (η, ν) and what
    the actuators are expected to deliver.

    An *oracle* observer (``oracle = True``) needs the true f_l: the simulator adds f_l to its
    :meth:`estimate`, solves the resulting algebraic loop and passes the true f_l to
    :meth:`state_derivative`; it cannot run on a vehicle (no sampled control, no model error,
    no current, no thrusters: :func:`require_implementable`).

    ``float32_sampled``: whether the float32 loop may run this observer under sampled control
    (``docs/precision.md``: measured for each shipped observer; the sliding-mode-type
    differentiators changed PT backstepping verdicts in float32, so the default is no)."""

    kind: ClassVar[str]
    oracle: ClassVar[bool] = False
    float32_sampled: ClassVar[bool] = False
    file_inputs: ClassVar[Mapping[str, Param]] = {}

    @abc.abstractmethod
    def init_state(self, sig: Signals, vehicle: VehicleParams) -> Any:
        """The observer's own state at t = 0 (any pytree of arrays)."""

    @abc.abstractmethod
    def estimate(self, state: Any, sig: Signals, vehicle: VehicleParams) -> Array:
        """F_r: the estimate of the lumped disturbance [N, N, N, N·m, N·m] (body frame); an
        oracle returns its part without f_l."""

    @abc.abstractmethod
    def state_derivative(self, state: Any, sig: Signals, vehicle: VehicleParams,
                         tau_sat: Array, f_l_true: Array) -> Any:
        """d state / dt given what the actuators are expected to deliver (``tau_sat``, body
        frame [N, N·m]); ``f_l_true`` is the true lumped disturbance, which only an oracle may
        read (zero in sampled control)."""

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


class AuxSystem(abc.ABC):
    """Base class of the auxiliary anti-saturation systems (registry kind ``aux``): the dynamics
    of χ and how χ enters a controller's reaching law. A controller with an auxiliary system
    (the PT sliding mode, the PT backstepping) names one in its ``aux`` option and delegates to
    it, so a new system is one registered class (a stateless ``@pytree_block``):

    a_des = (… the law's other terms) − law(surface(s, χ)) − Σ terms(χ)

    where ``s`` is the controller's surface variable (S for the sliding mode, z2 for
    backstepping, η frame) and ``law(x)`` its own reaching term (x + PT_{T_s}(x) for the sliding
    mode, c2 x + PT_{T_c1}(x) for backstepping)."""

    kind: ClassVar[str]
    uses_deficit: ClassVar[bool] = True
    """Whether :meth:`rate` reads the saturation deficit (``False``: the controller skips
    computing it)."""

    @staticmethod
    @abc.abstractmethod
    def rate(chi: Array, s: Array, a: Array, k_chi: Array, chi0: Array, pt_chi: Array) -> Array:
        """χ̇ [per s] from χ, the surface ``s``, the η-frame saturation deficit
        a = M_η⁻¹(τ_sat − τ_c) [m/s², rad/s²], the gain k_χ [1/s], the switching radius χ0 and
        the controller's predefined-time term of χ, PT(χ)."""

    @staticmethod
    @abc.abstractmethod
    def surface(s: Array, chi: Array) -> Array:
        """The variable the controller's reaching law acts on (``s``, or e.g. s − χ)."""

    @staticmethod
    @abc.abstractmethod
    def terms(chi: Array, pt: Callable[[Array], Array], k_chi: Array) -> tuple[Array, ...]:
        """The terms the law subtracts after its reaching term, in order (``pt``: the
        controller's predefined-time term), [m/s², rad/s²]."""


def require_implementable(observer: Observer, field: str, value: Any, why: str) -> None:
    """The one rule for every layer an oracle observer cannot run with (sampled control, a
    model error, a current, thrusters): a :class:`~ptauv.blocks.ParameterError` naming
    ``field``, its ``value``, why, and the registered implementable observers."""
    if not observer.oracle:
        return
    from ..registry import implementable_observers

    names = ", ".join(f'"{n}"' for n in implementable_observers())
    raise ParameterError(field, value, f"an implementable observer (observer '{observer.kind}' "
                         "is an oracle)", f"{why}; use observer kind = {names}")


def max_abs_finite(x: np.ndarray) -> list[float | None]:
    """Per-DOF max |x| over time ignoring NaN (None where a DOF has no finite sample)."""
    a = np.abs(np.asarray(x, dtype=float))
    fin = np.isfinite(a)
    return [float(a[fin[:, j], j].max()) if fin[:, j].any() else None for j in range(a.shape[1])]

