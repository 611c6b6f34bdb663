"""One chunk of a sweep, simulated as one vmapped batch (runs in a Dask worker or in-process)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from ..blocks import unstack
from .sampling import Sweep

METRIC_COLUMNS = (("max_abs_tau_commanded", "max_tau_c"), ("max_abs_tau_applied", "max_tau_sat"),
                  ("saturation_fraction", "sat_frac"), ("observer_error_max_after_Tc0", "obs_err"),
                  ("final_abs_error", "final_err"), ("rms_error_after_settling", "rms_after"),
                  ("max_abs_error_after_settling", "max_after"), ("iae", "iae"), ("ise", "ise"),
                  ("itae", "itae"), ("control_energy", "energy"), ("total_variation_tau_c", "tv"))
"""Per-DOF metric keys → table column prefixes (``{prefix}_{dof}``)."""
SCALAR_COLUMNS = ("iae_position", "iae_attitude", "ise_position", "ise_attitude",
                  "itae_position", "itae_attitude", "control_energy_total",
                  "total_variation_normalised", "peak_tau_c_normalised",
                  "saturation_fraction_any")
"""Scalar metric keys, each a table column of the same name."""


def _nan(v: Any) -> float:
    return np.nan if v is None else v


def _row(sweep: Sweep, cell: int, sample: int, scn: Any, m: dict[str, Any], status: int,
         fail_time: float, fail_quantity: str, eta_d0: np.ndarray) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": sweep.run_id(cell, sample), "cell": cell, "sample": sample}
    for k, v in sweep.cells[cell].values.items():
        row[f"grid_{k}"] = v
    row["controller"] = scn.controller.kind
    row["observer"] = scn.observer.kind
    row["aux"] = scn.controller.aux
    row["status"] = status
    row["fail_time"] = fail_time
    row["fail_quantity"] = fail_quantity
    bound = m["bound_s"]
    row["bound_s"] = _nan(bound)
    row["settling_overall_s"] = _nan(m["settling_time_overall_s"])
    row["ratio_overall"] = row["settling_overall_s"] / row["bound_s"]
    row["within_bound"] = m["settled_within_bound"]  # None: the controller has no bound
    row["settled"] = m["settling_time_overall_s"] is not None
    for key in SCALAR_COLUMNS:
        row[key] = _nan(m[key])
    row["peak_thrust_max"] = _nan(m.get("peak_thrust_max"))  # NaN: no thruster layer
    row["allocation_short_fraction"] = _nan(m.get("allocation_short_fraction"))
    eta0 = np.asarray(scn.eta0)
    e0 = eta0 - eta_d0
    row["init_pos_error"] = float(np.linalg.norm(e0[:3]))
    row["init_att_error"] = float(np.linalg.norm(e0[3:]))
    row["vehicle"] = type(scn.vehicle).kind
    fault = scn.actuator.fault
    row["fault_k_max"] = float(np.max(fault.k))
    row["fault_tau_a_max"] = float(np.max(np.abs(fault.tau_a)))
    amp = np.broadcast_to(np.asarray(scn.disturbance.amplitudes(), dtype=float), eta0.shape)
    row["dist_amp_max"] = float(np.max(np.abs(amp)))
    for j, dof in enumerate(type(scn.vehicle).dof_names):
        row[f"settling_{dof}_s"] = _nan(m["settling_time_s"][j])
        row[f"ratio_{dof}"] = row[f"settling_{dof}_s"] / row["bound_s"]
        for key, col in METRIC_COLUMNS:
            row[f"{col}_{dof}"] = _nan(m[key][j])
        row[f"tau_max_{dof}"] = m["tau_max"][j]
        row[f"eta0_{dof}"] = float(eta0[j])
        row[f"k_{dof}"] = float(fault.k[j])
        row[f"tau_a_{dof}"] = float(fault.tau_a[j])
        row[f"onset_{dof}"] = float(fault.onset[j])
        row[f"ramp_{dof}"] = float(fault.ramp[j])
        row[f"dist_amp_{dof}"] = float(amp[j])
    return row


def run_chunk(sweep: Sweep, cell: int, start: int, stop: int,
              keep: Sequence[str] = ()) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Simulate samples [start, stop) of one cell as one vmapped batch.

    The batch is padded to :attr:`Sweep.batch_size` runs (repeating the last) so every chunk of
    a cell has one shape and compiles once. The metrics are accumulated inside the compiled loop
    (:mod:`ptauv.sim.online`), so a chunk holds no trajectories unless one of its runs is in
    ``keep``; then the chunk also logs them, and their decimated trajectories are returned as
    xarray Datasets. Returns the per-run metrics table and those Datasets.
    """
    import jax

    from .. import jax_config
    from ..sim.engine import run_batch
    from ..sim.online import finish_batch, metric_inputs
    from ..sim.results import failure_records, to_dataset

    jax_config.assert_x64()
    spec = sweep.cells[cell].spec
    cfg = spec.config
    n = stop - start
    names = [sweep.run_id(cell, s) for s in range(start, stop)]
    wanted = [rid for rid in keep if rid in names]
    batch = sweep.batch(cell, range(start, stop), pad_to=sweep.batch_size)
    scns_all = unstack(batch, sweep.batch_size)
    mi = metric_inputs(scns_all, spec.metrics.tol)
    res = jax.tree_util.tree_map(np.asarray,
                                 jax.device_get(run_batch(batch, cfg, mi, logs=bool(wanted))))
    for key, arr in [*res.logs.items(), *((jax.tree_util.keystr(p), a) for p, a
                                            in jax.tree_util.tree_leaves_with_path(res.metrics))]:
        if np.issubdtype(arr.dtype, np.floating) and arr.dtype != np.float64:
            raise TypeError(f"worker returned {key} as {arr.dtype}: float64 (x64) is required")
    scns = scns_all[:n]
    sub = jax.tree_util.tree_map(lambda a: a[:n], res)
    codes, fail_t, quantities = failure_records(sub, cfg, scns[0])
    metrics = finish_batch(sub, cfg.times, scns, spec.metrics.tol)
    eta_d0 = np.asarray(sub.metrics.eta_d0)
    rows = [_row(sweep, cell, start + i, scn, m, int(codes[i]), float(fail_t[i]), quantities[i],
                 eta_d0[i]) for i, (scn, m) in enumerate(zip(scns, metrics))]
    df = pd.DataFrame(rows)
    if "within_bound" in df and df["within_bound"].isna().any():
        df["within_bound"] = df["within_bound"].astype("boolean")
    kept = {}
    if wanted:
        ds = to_dataset(sub._replace(metrics=None), cfg, scns, names)
        kept = {rid: ds.sel(run=rid) for rid in wanted}
    return df, kept
