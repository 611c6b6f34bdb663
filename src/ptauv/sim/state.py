"""The state types of the closed loop and its failure record: what the integrator carries and
what a run returns, and the names of a failing state component."""

from __future__ import annotations

from typing import Any, NamedTuple

from jax import Array

FAIL_NONE, FAIL_NONFINITE, FAIL_PITCH = 0, 1, 2
FAIL_LABELS = {FAIL_NONE: "ok", FAIL_NONFINITE: "non-finite state", FAIL_PITCH: "pitch limit"}
"""A run's status codes and their labels (the Dataset's ``status``)."""
STATUS_WORDS = {**FAIL_LABELS, FAIL_NONFINITE: "non-finite"}
"""The same, as the sweep's summary.md and report.html tables write them."""


class LoopState(NamedTuple):
    """The closed-loop state: plant (η, ν), the controller's and observer's own states and,
    with thrust dynamics, the thrust each thruster develops [N] (``()`` otherwise: no state)."""

    eta: Array
    nu: Array
    ctrl: Any
    obs: Any
    thr: Any = ()


class Carry(NamedTuple):
    """The time loop's carry: step counter, the flattened :class:`LoopState`, held command
    (sampled control), the failure record (code, step) and the first non-finite state (kept so
    the failing component can be named after the loop)."""

    k: Array
    X: Array
    hold: Array
    code: Array
    k_fail: Array
    X_bad: Array
    vc: Any = ()
    """The ocean current V_c [m/s] (NED) held over the current step (``()``: still water)."""
    meas: Any = ()
    """The held measurement [x, y, z, θ, ψ, u, v, w, q, r] (``()``: no sensors)."""


class SimResult(NamedTuple):
    """What a run returns (arrays; batched runs have a leading run axis).

    logs: name → (time, 5) samples at the log instants (η, ν, η_d, η_e, τ_c, sat(τ_c), τ_act,
    F_r, f_l, d and the controller's internals); empty when the run was asked for metrics only.
    final: the last (finite) :class:`LoopState`. fail_code: ``FAIL_NONE`` / ``FAIL_NONFINITE`` /
    ``FAIL_PITCH``; fail_step: the step of the failure (−1 if none); fail_index: the
    flattened-state component that failed. metrics: the online metric accumulators
    (:class:`ptauv.sim.online.Accumulators`) when the run was given
    :class:`~ptauv.sim.online.MetricInputs`, else ``None``.
    """

    logs: dict[str, Array]
    final: LoopState
    fail_code: Array
    fail_step: Array
    fail_index: Array
    metrics: Any = None
