"""The simulation layer: the closed loop and its RK4 integrator (:mod:`.loop`,
:mod:`.integrate`), results as xarray Datasets (:mod:`.results`) and metrics (:mod:`.metrics`).

``ptauv.sim`` exposes the core (typed arrays, no xarray); ``simulate`` / ``simulate_batch``
(Datasets) live in :mod:`ptauv.sim.results` and are re-exported by :mod:`ptauv`.
"""

from .loop import (
    FAIL_LABELS,
    FAIL_NONE,
    FAIL_NONFINITE,
    FAIL_PITCH,
    Carry,
    LoopState,
    Scenario,
    SimConfig,
    SimResult,
    closed_loop,
    initial_state,
    run,
    run_batch,
    state_labels,
)

__all__ = ["FAIL_LABELS", "FAIL_NONE", "FAIL_NONFINITE", "FAIL_PITCH", "Carry", "LoopState",
           "Scenario", "SimConfig", "SimResult", "closed_loop", "initial_state", "run",
           "run_batch", "state_labels"]
