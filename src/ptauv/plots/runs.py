"""Matplotlib figures of runs (PNG and/or SVG).

Figures are built with :class:`matplotlib.figure.Figure` directly, never through pyplot: no
backend is selected and no global state changes, so this works headless and inside notebooks.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..background import figure, written
from ..result_io import series

if TYPE_CHECKING:
    from matplotlib.figure import Figure

POS_LABELS = ("$x_e$ [m]", "$y_e$ [m]", "$z_e$ [m]")
ATT_LABELS = (r"$\theta_e$ [rad]", r"$\psi_e$ [rad]")
DOF_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")
_COLOR = {"x": "tab:blue", "y": "tab:orange", "z": "tab:green", "phi": "tab:brown",
          "theta": "tab:red", "psi": "tab:purple"}
_TEX = {"x": "x", "y": "y", "z": "z", "phi": r"\phi", "theta": r"\theta", "psi": r"\psi"}
_FORCE = {"x": ("$X$", "N"), "y": ("$Y$", "N"), "z": ("$Z$", "N"), "phi": ("$K$", "N·m"),
          "theta": ("$M$", "N·m"), "psi": ("$N$", "N·m")}


def _dofs(ds: Any) -> list[str]:
    """The run's DOF names (its ``dof`` coordinate: the 5-DOF or 6-DOF vehicle's)."""
    return [str(d) for d in ds["dof"].values]
STYLES = ("-", "--", ":", "-.")


FORMATS: tuple[str, ...] = ("png", "svg")
"""Formats written by default."""


def new_figure(**kw: Any) -> Figure:
    """A figure not attached to pyplot (garbage-collected when dropped)."""
    from matplotlib.figure import Figure  # (here: a command whose figures a helper process
    # draws, ptauv.background, never imports matplotlib)

    return Figure(**kw)


def save(fig: Figure, path: Path, formats: Sequence[str] = FORMATS, dpi: int = 130
         ) -> list[Path]:
    """Write ``fig`` as ``path`` with each suffix in ``formats``; returns the paths (PNG first
    when written)."""
    out = written(path, formats)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    for p in out:
        fig.savefig(p, dpi=dpi, bbox_inches="tight")
    return out


def _vlines(ax: Any, marks: Sequence[tuple[float, str]], x_max: float | None = None) -> None:
    """Dashed vertical lines with labels at ``marks``; marks beyond ``x_max`` (the shown time
    span) are left out, so their labels cannot stretch the saved figure."""
    for x, label in marks:
        if np.isfinite(x) and (x_max is None or x <= x_max):
            ax.axvline(x, color="k", lw=0.9, ls="--", alpha=0.7)
            ax.text(x, 0.98, f" {label}", transform=ax.get_xaxis_transform(), va="top",
                    ha="left", fontsize=8)


@figure
def plot_errors(runs: Sequence[tuple[str, Any]], path: Path, title: str,
                marks: Sequence[tuple[float, str]] = (), t_max: float | None = None,
                formats: Sequence[str] = FORMATS) -> list[Path]:
    """Position (x, y, z) and attitude ((φ,) θ, ψ) tracking errors of one or more runs, overlaid
    (one line style per run), with vertical lines at ``marks`` (e.g. T_c)."""
    fig = new_figure(figsize=(8, 6.5))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for k, (label, ds) in enumerate(runs):
        t = ds["time"].values
        e = series(ds, "eta_e")
        ls = STYLES[k % len(STYLES)]
        suffix = f" ({label})" if len(runs) > 1 else ""
        for j, d in enumerate(_dofs(ds)):
            unit = "m" if j < 3 else "rad"
            (a1 if j < 3 else a2).plot(t, e[:, j], ls, color=_COLOR[d], lw=1.3,
                                       label=f"${_TEX[d]}_e$ [{unit}]" + suffix)
    x_max = t_max if t_max is not None else max(float(ds["time"].values[-1]) for _, ds in runs)
    for ax, lab in ((a1, "(a) position error [m]"), (a2, "(b) attitude error [rad]")):
        ax.axhline(0, color="0.6", lw=0.6)
        _vlines(ax, marks, x_max)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2 if len(runs) > 1 else 1, loc="upper right")
    a2.set_xlabel("t [s]")
    if t_max is not None:
        a2.set_xlim(0, t_max)
    fig.suptitle(title, fontsize=10)
    return save(fig, path, formats)


@figure
def plot_control(ds: Any, tau_max: Sequence[float], path: Path, title: str,
                 t_max: float | None = None, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Commanded τ_c (dashed) and applied sat(τ_c) (solid): forces and moments, with ±τ_max."""
    t = ds["time"].values
    tc = series(ds, "tau_c")
    ts = series(ds, "tau_sat")
    fig = new_figure(figsize=(8, 6.5))
    a1, a2 = fig.subplots(2, 1, sharex=True)
    for j, d in enumerate(_dofs(ds)):
        ax = a1 if j < 3 else a2
        name, col = _FORCE[d][0], _COLOR[d]
        ax.plot(t, tc[:, j], "--", color=col, lw=1.0, label=f"{name} commanded")
        ax.plot(t, ts[:, j], "-", color=col, lw=1.4, label=f"{name} applied sat")
        for sgn in (1, -1):
            ax.axhline(sgn * tau_max[j], color=col, lw=0.8, ls=":",
                       label=r"$\pm\tau_{max}$" + f" {name}" if sgn > 0 else None)
    a1.set_ylabel("(a) force [N]")
    a2.set_ylabel("(b) moment [N·m]")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=3, loc="upper right")
    lim = 1.6 * max(tau_max)
    peak = np.nanmax(np.abs(tc))
    if peak > lim:  # keep the limits readable; say what was clipped from view
        a1.set_ylim(-lim, lim)
        a1.text(0.01, 0.02, f"commanded peak {peak:.0f} (off scale)", transform=a1.transAxes,
                fontsize=8)
    a2.set_xlabel("t [s]")
    if t_max is not None:
        a2.set_xlim(0, t_max)
    fig.suptitle(title, fontsize=10)
    return save(fig, path, formats)


@figure
def plot_observer(runs: Sequence[tuple[str, Any]], path: Path, title: str,
                  marks: Sequence[tuple[float, str]] = (), t_max: float | None = None,
                  formats: Sequence[str] = FORMATS) -> list[Path]:
    """The observer's F_r against the true lumped disturbance f_l, one panel per DOF."""
    dofs = _dofs(runs[0][1])
    fig = new_figure(figsize=(8, 9 * len(dofs) / 5))
    axes = fig.subplots(len(dofs), 1, sharex=True)
    names = [f"{_FORCE[d][0].strip('$')} [{_FORCE[d][1]}]" for d in dofs]
    t0 = runs[0][1]["time"].values
    f_l = series(runs[0][1], "f_l")
    for j, ax in enumerate(axes):
        ax.plot(t0, f_l[:, j], color="k", lw=2.0, alpha=0.5, label="true $f_l$")
        for k, (label, ds) in enumerate(runs):
            F = series(ds, "F_r")
            ax.plot(ds["time"].values, F[:, j], STYLES[k % len(STYLES)], lw=1.0,
                    label=f"$F_r$ {label}")
        _vlines(ax, marks, t_max if t_max is not None else float(t0[-1]))
        ax.set_ylabel(names[j], fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    if t_max is not None:
        axes[-1].set_xlim(0, t_max)
    fig.suptitle(title, fontsize=10)
    return save(fig, path, formats)
