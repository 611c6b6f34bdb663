"""Naming what stopped a run: the labels of the flattened closed-loop state, and the failing
quantity of a failure record (for messages, the Dataset's ``fail_quantity`` and sweep rows)."""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from .config import SimConfig
from .dynamics import initial_state
from .state import FAIL_PITCH


def state_labels(scn: Any) -> list[str]:
    """Human-readable names of the flattened closed-loop state components (for error messages),
    in the order of the failure index."""
    X = jax.eval_shape(initial_state, scn)
    veh = type(scn.vehicle)
    labels = []
    for path, leaf in jax.tree_util.tree_flatten_with_path(X)[0]:
        name = ".".join(str(getattr(k, "key", getattr(k, "name", getattr(k, "idx", k))))
                        for k in path)
        n = int(np.prod(leaf.shape)) if leaf.shape else 1
        if name in ("eta", "nu") and n == veh.n_dof():
            comp = veh.dof_names if name == "eta" else veh.body_names
            labels += [f"{name}[{i}] ({comp[i]})" for i in range(n)]
        else:
            labels += [f"{name}[{i}]" for i in range(n)] if leaf.shape else [name]
    return labels


def failure_quantity(code: int, index: int, cfg: SimConfig, labels: list[str],
                     pitch_index: int = 3) -> str:
    """The quantity that stopped a run: the pitch limit (θ = η[``pitch_index``]), or the first
    non-finite state component named by ``labels`` (from :func:`state_labels`)."""
    if code == FAIL_PITCH:
        return f"eta[{pitch_index}] (theta): |θ| ≥ {cfg.pitch_limit_deg}°"
    return labels[index] if index < len(labels) else f"state[{index}]"
