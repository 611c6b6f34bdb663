"""Simulation results as :class:`xarray.Dataset` (dims ``run``, ``time``, ``dof``), NetCDF and CSV.

Variables (η frame unless noted; units in each variable's ``units`` attribute):
``eta`` η, ``nu`` ν (body), ``eta_d`` reference, ``eta_e`` = η − η_d, ``tau_c`` commanded input
(body), ``tau_sat`` = sat(τ_c) (body), ``tau_act`` = (I−K)sat(τ_c) − τ_a + d actually acting on the
hull (body), ``F_r`` the observer's estimate, ``f_l`` the true lumped disturbance, ``d`` the
external disturbance, plus whatever the controller logs (e.g. ``S``, ``chi``). Per run: ``status``
(0 ok, 1 non-finite, 2 pitch limit), ``fail_time`` [s] (NaN if ok) and ``fail_quantity``.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr

from ._pytree import DOF_NAMES
from .sim import FAIL_LABELS, FAIL_NONE, SimConfig, failure_quantity, state_labels

_UNITS = {
    "eta": "m, m, m, rad, rad (NED position, pitch, yaw)",
    "nu": "m/s, m/s, m/s, rad/s, rad/s (body frame)",
    "eta_d": "m, m, m, rad, rad", "eta_e": "m, m, m, rad, rad",
    "tau_c": "N, N, N, N·m, N·m (body frame)", "tau_sat": "N, N, N, N·m, N·m (body frame)",
    "tau_act": "N, N, N, N·m, N·m (body frame)", "F_r": "N, N, N, N·m, N·m (body frame)",
    "f_l": "N, N, N, N·m, N·m (body frame)", "d": "N, N, N, N·m, N·m (body frame)",
}


def _version() -> str:
    from . import __version__

    return __version__


def to_dataset(raw: dict[str, Any], cfg: SimConfig, scenarios: Sequence[Any],
               names: Sequence[str]) -> xr.Dataset:
    """Build the Dataset from the simulator's raw (batched) output."""
    times = cfg.times
    logs = raw["logs"]
    codes = np.asarray(raw["fail_code"], dtype=np.int64)
    fail_t = np.where(codes != FAIL_NONE, np.asarray(raw["fail_step"]) * cfg.dt, np.nan)
    data_vars: dict[str, Any] = {}
    for key, arr in logs.items():
        a = np.asarray(arr)
        if a.dtype != np.float64:
            raise TypeError(f"result {key} is {a.dtype}, expected float64 (is x64 enabled?)")
        a = a.copy()
        bad = codes != FAIL_NONE
        if np.any(bad):  # mask everything logged after a failure
            mask = times[None, :] > fail_t[:, None]
            a[mask & bad[:, None]] = np.nan
        dims = ("run", "time", "dof") if a.ndim == 3 else ("run", "time")
        data_vars[key] = (dims, a, {"units": _UNITS.get(key, "")})
    # one structure per batch: the state labels are the same for every run
    labels = state_labels(scenarios[0]) if np.any(codes != FAIL_NONE) else []
    quantities = ["" if codes[i] == FAIL_NONE else
                  failure_quantity(int(codes[i]), int(raw["fail_index"][i]), cfg, labels)
                  for i in range(len(scenarios))]
    data_vars["status"] = (("run",), codes, {"meaning": json.dumps(FAIL_LABELS)})
    data_vars["fail_time"] = (("run",), fail_t, {"units": "s"})
    data_vars["fail_quantity"] = (("run",), np.array(quantities, dtype=object))
    ds = xr.Dataset(
        data_vars,
        coords={"run": list(names), "time": ("time", times, {"units": "s"}),
                "dof": list(DOF_NAMES)},
        attrs={
            "ptauv_version": _version(),
            "dt": cfg.dt, "t_final": cfg.t_final, "log_interval": cfg.log_interval,
            "control_period": -1.0 if cfg.control_period is None else cfg.control_period,
            "pitch_limit_deg": cfg.pitch_limit_deg,
            "integrator": "classical RK4, fixed step",
            "controller": type(scenarios[0].controller).name,
            "observer": type(scenarios[0].observer).name,
            "scenarios": json.dumps([s.to_dict() for s in scenarios]),
        },
    )
    return ds


def to_netcdf(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a result to NetCDF (netCDF4 engine); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = ds.copy()
    if "fail_quantity" in out:
        out["fail_quantity"] = out["fail_quantity"].astype(str)
    out.to_netcdf(path, engine="netcdf4")
    return path


def load(path: str | Path) -> xr.Dataset:
    """Read a result written by :func:`to_netcdf`."""
    return xr.load_dataset(path, engine="netcdf4")


def to_csv(ds: xr.Dataset, path: str | Path) -> Path:
    """Write the time series of a result as CSV: one row per (run,) time, one column per
    variable and DOF (``eta_e_x`` …)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    single = "run" not in ds.dims
    runs = [None] if single else list(ds["run"].values)
    rows = []
    for r in runs:
        sub = ds if r is None else ds.sel(run=r)
        cols = {"time": sub["time"].values}
        for name, var in sub.data_vars.items():
            if "time" not in var.dims:
                continue
            if "dof" in var.dims:
                for j, dof in enumerate(sub["dof"].values):
                    cols[f"{name}_{dof}"] = var.transpose("time", "dof").values[:, j]
            else:
                cols[name] = var.values
        df = pd.DataFrame(cols)
        if r is not None:
            df.insert(0, "run", r)
        rows.append(df)
    pd.concat(rows).to_csv(path, index=False, float_format="%.12e")
    return path
