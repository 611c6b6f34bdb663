"""Result Datasets as arrays and files, without JAX: :func:`series` (a run's variable as a
(time, component) array), NetCDF (:func:`to_netcdf`, :func:`load`) and CSV (:func:`to_csv`,
:func:`write_csv`). The Dataset's layout is :mod:`ptauv.sim.results`'; these functions only read
it, so processes that plot or write results (:mod:`ptauv.background`) need no JAX.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import xarray as xr


def series(ds: xr.Dataset, var: str) -> np.ndarray:
    """A single run's variable as a (time, components) array whatever its component axis."""
    da = ds[var]
    comp = [d for d in da.dims if d not in ("time", "run")]
    return da.transpose("time", *comp).values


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
    variable and component (``eta_e_x``, ``nu_u`` …)."""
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
            comp = [d for d in var.dims if d != "time"]
            if comp:
                vals = var.transpose("time", comp[0]).values
                for j, label in enumerate(sub[comp[0]].values):
                    cols[f"{name}_{label}"] = vals[:, j]
            else:
                cols[name] = var.values
        df = pd.DataFrame(cols)
        if r is not None:
            df.insert(0, "run", r)
        rows.append(df)
    write_csv(pd.concat(rows), path)
    return path


CSV_FLOAT_FORMAT = "%.12e"
"""How :func:`to_csv` writes floats (13 significant digits; NaN as an empty field)."""


def _csv_field(x: Any) -> str:
    """One non-float field as pandas' CSV writer (csv module, minimal quoting) writes it."""
    t = "" if x is None or (isinstance(x, float) and np.isnan(x)) else str(x)
    if any(c in t for c in ',"\r\n'):
        t = '"' + t.replace('"', '""') + '"'
    return t


def write_csv(df: pd.DataFrame, path: str | Path, float_format: str = CSV_FLOAT_FORMAT) -> Path:
    """``df.to_csv(path, index=False, float_format=float_format)``, byte for byte (NaN as an
    empty field, minimal quoting, ``\\n`` line ends), about 3.5× faster: a whole row is formatted
    by one ``%`` on a tuple instead of one Python call per value (pandas took 2.2 s of a 100 s
    run's 10,001 rows × 61 columns)."""
    path = Path(path)
    specs, cols, is_float = [], [], []
    nan_rows = np.zeros(len(df), dtype=bool)
    for name in df.columns:
        v = df[name].to_numpy()
        is_float.append(v.dtype.kind == "f")
        if is_float[-1]:
            specs.append(float_format)
            cols.append(v.astype(np.float64).tolist())
            nan_rows |= np.isnan(v)
        else:
            specs.append("%s")
            cols.append([_csv_field(x) for x in v.tolist()])
    row_fmt = ",".join(specs)
    lines = [",".join(_csv_field(str(c)) for c in df.columns)]
    for nan, row in zip(nan_rows, zip(*cols)):
        if nan:  # pandas writes NaN as an empty field, '%' as "nan"
            lines.append(",".join("" if fl and x != x else f % x
                                  for f, fl, x in zip(specs, is_float, row)))
        else:
            lines.append(row_fmt % row)
    with open(path, "w", newline="") as f:
        f.write("\n".join(lines) + "\n")
    return path


def write_result_files(ds: xr.Dataset, directory: Path | str, name: str) -> list[Path]:
    """``directory/NAME.nc`` (:func:`to_netcdf`) and ``directory/NAME.csv`` (:func:`to_csv`)."""
    directory = Path(directory)
    return [to_netcdf(ds, directory / f"{name}.nc"), to_csv(ds, directory / f"{name}.csv")]
