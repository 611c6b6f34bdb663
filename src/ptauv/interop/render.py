"""The Gymnasium environments' ``rgb_array`` frames: the horizontal path (x, y in NED) so far
over the reference (matplotlib's Agg canvas; no window)."""

from __future__ import annotations

from typing import Any

import numpy as np


def path_frame(scn: Any, spec: Any, path: np.ndarray, size: int = 320) -> np.ndarray:
    """An RGB image (size, size, 3) of ``path`` (the η visited, one row per step) and the
    reference's x–y curve over the episode, east to the right, north up."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(4, 4), dpi=size / 4)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    import jax

    t = np.linspace(0.0, spec.horizon * spec.substeps * spec.dt, 200)
    ref = np.asarray(jax.vmap(lambda ti: scn.reference(ti)[0])(t))
    ax.plot(ref[:, 1], ref[:, 0], "--", color="0.5", lw=1, label="reference")
    ax.plot(path[:, 1], path[:, 0], color="C0", lw=1.5, label="vehicle")
    ax.plot(path[-1, 1], path[-1, 0], "o", color="C3", ms=4)
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
