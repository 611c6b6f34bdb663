"""Compiled horizons: the horizon a run's program is compiled for, so that runs of one
structure whose horizons round alike share one program (``ptauv.sim.engine`` steps only to
each run's own horizon inside it)."""

from __future__ import annotations

import dataclasses

from . import precision
from .config import FLOAT32_MAX_STEPS, SimConfig

MIN_COMPILED_LOGS = 256
"""The fewest log instants a compiled single-run program has (:func:`compiled_config`)."""


def compiled_config(cfg: SimConfig) -> SimConfig:
    """The horizon :func:`ptauv.sim.engine.run` compiles for ``cfg``: the log count rounded up
    to a power of two (at least :data:`MIN_COMPILED_LOGS`), so runs of one structure whose
    horizons differ share a program (the suite's and a user's compilation cache serve them).
    Returns ``cfg`` itself when it is already such a horizon, and when it logs every step
    (``log_interval == dt``: the one-step inner loop compiles differently inside the
    conditional and the results would move by an ulp, measured). Its passes beyond the run's
    horizon take no step (see ``n_live`` in :func:`ptauv.sim.engine.simulate_pure`); what they
    cost is one logged evaluation each, at most as many as the run has logs, and the logs'
    memory at most doubles."""
    if cfg.log_every == 1:  # a one-step inner loop fuses differently inside the cond
        return cfg  # (results would move by an ulp, measured); the pad would cost most here
    n_logs = cfg.n_steps // cfg.log_every + 1
    want = max(MIN_COMPILED_LOGS, 1 << (n_logs - 1).bit_length())
    t_final = (want - 1) * cfg.log_every * cfg.dt
    if want == n_logs or t_final > 1e6:  # (SimConfig's largest horizon)
        return cfg
    if precision.reduced(cfg) and (want - 1) * cfg.log_every > FLOAT32_MAX_STEPS:
        return cfg
    big = dataclasses.replace(cfg, t_final=t_final)
    return big if big.n_steps == (want - 1) * cfg.log_every else cfg
