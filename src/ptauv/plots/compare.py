"""Figures of controller comparisons and the 3-D path of runs (PNG and SVG), without pyplot."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..background import figure
from ..result_io import series
from .runs import FORMATS, new_figure, save

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
          "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


@figure
def path_3d(runs: Sequence[tuple[str, Any]], path: Path, title: str,
            formats: Sequence[str] = FORMATS) -> list[Path]:
    """The NED path (x, y, z) of each run against the reference η_d of the first, with the
    start points marked. z is positive down (NED): the z axis is drawn inverted."""
    fig = new_figure(figsize=(7.5, 6.5))
    ax = fig.add_subplot(projection="3d")
    ref = series(runs[0][1], "eta_d")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], color="k", lw=2.2, alpha=0.45, label="reference")
    for k, (label, ds) in enumerate(runs):
        eta = series(ds, "eta")
        ok = np.all(np.isfinite(eta[:, :3]), axis=1)
        c = COLORS[k % len(COLORS)]
        ax.plot(eta[ok, 0], eta[ok, 1], eta[ok, 2], color=c, lw=1.1, label=label)
        ax.scatter([eta[0, 0]], [eta[0, 1]], [eta[0, 2]], color=c, s=14)
    ax.set_xlabel("x [m] (north)")
    ax.set_ylabel("y [m] (east)")
    ax.set_zlabel("z [m] (down)")
    ax.invert_zaxis()
    ax.legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=10)
    return save(fig, path, formats)


@figure
def errors_and_effort(runs: Sequence[tuple[str, Any]], tau_max: Sequence[float], path: Path,
                      title: str, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Overlaid per controller: the position and attitude error norms (log scale) and the
    normalised control effort Σ_i (sat(τ_c)_i / τ_max,i)²."""
    fig = new_figure(figsize=(8, 8))
    axes = fig.subplots(3, 1, sharex=True)
    tm = np.asarray(tau_max, dtype=float)
    for k, (label, ds) in enumerate(runs):
        t = ds["time"].values
        e = series(ds, "eta_e")
        u = series(ds, "tau_sat") / tm
        c = COLORS[k % len(COLORS)]
        axes[0].semilogy(t, np.maximum(np.linalg.norm(e[:, :3], axis=1), 1e-9), color=c, lw=1,
                         label=label)
        axes[1].semilogy(t, np.maximum(np.linalg.norm(e[:, 3:], axis=1), 1e-9), color=c, lw=1)
        axes[2].plot(t, np.sum(u * u, axis=1), color=c, lw=0.8)
    axes[0].set_ylabel("‖(x, y, z)_e‖ [m]")
    axes[1].set_ylabel("‖(θ, ψ)_e‖ [rad]")
    axes[2].set_ylabel("Σ (sat τ_c / τ_max)²")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    fig.suptitle(title, fontsize=10)
    return save(fig, path, formats)


def metric_chart(table: pd.DataFrame, column: str, label: str, controllers: Sequence[str],
                 scenarios: Sequence[str], path: Path, log: bool = False,
                 formats: Sequence[str] = ("png",)) -> list[Path]:
    """One panel per scenario: a box per controller over its runs (a bar marker when the
    scenario has one run per controller). NaN (never settled, failed) values are left out and
    counted in the tick label."""
    n = len(scenarios)
    fig = new_figure(figsize=(max(6.0, 2.2 * n + 1), 3.6))
    axes = np.atleast_1d(fig.subplots(1, n, sharey=True))
    for ax, scen in zip(axes, scenarios):
        sub = table[table["scenario"] == scen]
        data, ticks = [], []
        for c in controllers:
            v = sub.loc[sub["controller_label"] == c, column].to_numpy(dtype=float)
            fin = v[np.isfinite(v)]
            data.append(fin if fin.size else np.array([np.nan]))
            ticks.append(c + (f"\n({v.size - fin.size} NaN)" if fin.size < v.size else ""))
        pos = np.arange(len(controllers))
        if max(len(d) for d in data) > 1:
            ax.boxplot([d[np.isfinite(d)] for d in data], positions=pos, widths=0.6,
                       showfliers=True)
        else:
            ax.bar(pos, [d[0] for d in data], color=[COLORS[i % len(COLORS)]
                                                     for i in range(len(controllers))])
        ax.set_xticks(pos, ticks, rotation=60, fontsize=7)
        ax.set_title(scen, fontsize=9)
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel(label, fontsize=8)
    fig.tight_layout()
    return save(fig, path, formats, dpi=110)
