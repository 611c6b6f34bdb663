"""Simulation results as an :class:`xarray.Dataset`, NetCDF and CSV (CF-style metadata).

Dimensions: ``run`` (batches), ``time`` [s], ``dof`` (η frame: the vehicle's DOFs, x, y, z,
theta, psi for the paper's 5-DOF vehicle, x, y, z, phi, theta, psi for a 6-DOF one) and ``body``
(body-frame velocity components u, v, w, q, r; with roll u, v, w, p, q, r). Variables: ``eta``
η, ``nu`` ν (body), ``eta_d`` reference, ``eta_e`` = η − η_d, ``tau_c`` commanded input (body),
``tau_sat`` = sat(τ_c) (body), ``tau_act`` = (I−K)sat(τ_c) − τ_a + d acting on the hull (body),
``F_r`` the observer's estimate, ``f_l`` the true lumped disturbance, ``d`` the external
disturbance, plus the controller's own internals (described by the controller's ``logged``).
Forces are body frame along surge, sway, heave, (roll,) pitch, yaw and share the ``dof`` labels;
the attribute ``vehicle`` names the vehicle kind. Per run: ``status`` (0 ok, 1 non-finite, 2
pitch limit), ``fail_time`` [s] (NaN if ok) and ``fail_quantity``.

Every variable has CF ``long_name`` and ``units``; because the component axis mixes lengths and
angles (or forces and moments), ``units`` lists the units of the components in order
(e.g. ``"m, m, m, rad, rad"``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np
import xarray as xr

from ..blocks import stack, unstack
from ..frames import units_for
from ..result_io import CSV_FLOAT_FORMAT, load, series, to_csv, to_netcdf, write_csv  # noqa: F401
from .config import SimConfig
from .engine import run, run_batch
from .failures import failure_quantity, state_labels
from .metrics import DEFAULT_TOL, metrics_from_arrays
from .scenario import Scenario
from .state import FAIL_LABELS, FAIL_NONE, SimResult

_F = "N, N, N, N·m, N·m"
LOOP_VARIABLES: dict[str, tuple[str, str, str]] = {
    "eta": ("position (NED) and attitude eta", "m, m, m, rad, rad", "dof"),
    "nu": ("body-frame velocity nu", "m/s, m/s, m/s, rad/s, rad/s", "body"),
    "eta_d": ("reference eta_d", "m, m, m, rad, rad", "dof"),
    "eta_e": ("tracking error eta - eta_d", "m, m, m, rad, rad", "dof"),
    "tau_c": ("commanded input tau_c (body frame)", _F, "dof"),
    "tau_sat": ("applied input sat(tau_c) (body frame); with thrusters tau_alloc", _F, "dof"),
    "tau_act": ("input acting on the hull (I-K) sat(tau_c) - tau_a + d (body frame)", _F, "dof"),
    "F_r": ("observer estimate F_r of the lumped disturbance (body frame)", _F, "dof"),
    "f_l": ("true lumped disturbance f_l = -K sat(tau_c) - tau_a + d (body frame)", _F, "dof"),
    "d": ("external disturbance d (body frame)", _F, "dof"),
    "tau_box": ("command clipped to the per-DOF box, sat(tau_c), given to the allocator", _F,
                "dof"),
    "tau_alloc": ("allocated body force tau_alloc = B_alloc f_cmd (body frame)", _F, "dof"),
    "tau_fault": ("what the thruster faults do: B f_actual - tau_alloc (body frame)", _F, "dof"),
    "nu_r": ("body-frame velocity relative to the water nu_r (with a current; nu is over "
             "ground)", "m/s, m/s, m/s, rad/s, rad/s", "body"),
    "current": ("ocean current V_c (NED: north, east, down)", "m/s, m/s, m/s", "ned"),
    "eta_meas": ("measured eta (what the controller and observer see)", "m, m, m, rad, rad",
                 "dof"),
    "nu_meas": ("measured body-frame velocity over ground", "m/s, m/s, m/s, rad/s, rad/s",
                "body"),
    "f_cmd": ("commanded thrust per thruster", "N", "thruster"),
    "f_actual": ("thrust delivered per thruster (faults and dynamics applied)", "N",
                 "thruster"),
}
"""Every loop-level logged variable: (long_name, units, component axis)."""


class SimulationDiverged(RuntimeError):
    """A run went non-finite or past the pitch limit. Carries the time, quantity and state."""

    def __init__(self, t: float, quantity: str, reason: str, state: dict[str, np.ndarray],
                 run: int | None = None) -> None:
        self.t, self.quantity, self.reason, self.state, self.run = t, quantity, reason, state, run
        where = "" if run is None else f"run {run}: "
        eta = np.array2string(np.asarray(state.get("eta")), precision=4, separator=", ")
        nu = np.array2string(np.asarray(state.get("nu")), precision=4, separator=", ")
        super().__init__(f"{where}simulation stopped at t = {t:.6g} s: {reason} in {quantity} "
                         f"(last finite state η = {eta}, ν = {nu})")


def _version() -> str:
    from .. import __version__

    return __version__


def failure_records(res: SimResult, cfg: SimConfig, scenario: Scenario
                    ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Per run of a batched result: status code, the time it stopped [s] (NaN: ok) and the
    quantity that stopped it ("" if ok). ``scenario``: any run of the batch (one structure per
    batch, so the state labels are the same for every run)."""
    codes = np.asarray(res.fail_code, dtype=np.int64).reshape(-1)
    fail_t = np.where(codes != FAIL_NONE, np.asarray(res.fail_step).reshape(-1) * cfg.dt, np.nan)
    labels = state_labels(scenario) if np.any(codes != FAIL_NONE) else []
    index = np.asarray(res.fail_index).reshape(-1)
    pi = type(scenario.vehicle).pitch_index
    quantities = ["" if c == FAIL_NONE else failure_quantity(int(c), int(i), cfg, labels, pi)
                  for c, i in zip(codes, index)]
    return codes, fail_t, quantities


def _thruster_coord(scn: Scenario) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if scn.current is not None:
        out["ned"] = ("ned", ["north", "east", "down"], {"long_name": "NED component"})
    th = scn.thrusters
    if th is None:
        return out
    names = list(th.names) or [f"T{j + 1}" for j in range(th.n)]
    out["thruster"] = ("thruster", names, {"long_name": "thruster"})
    return out


def _dof_long_name(veh: type) -> str:
    angles = {"phi": "roll phi", "theta": "pitch theta", "psi": "yaw psi"}
    att = ", ".join(angles[n] for n in veh.dof_names[3:])
    moments = {"phi": "roll", "theta": "pitch", "psi": "yaw"}
    return (f"eta-frame degree of freedom (x, y, z NED; {att}); forces: body-frame surge, sway, "
            f"heave, {', '.join(moments[n] for n in veh.dof_names[3:])}")


def to_dataset(res: SimResult, cfg: SimConfig, scenarios: Sequence[Scenario],
               names: Sequence[str]) -> xr.Dataset:
    """Build the Dataset from a batched :class:`SimResult` (NumPy or JAX arrays, leading run
    axis) of ``scenarios`` named ``names``."""
    times = cfg.times
    codes, fail_t, quantities = failure_records(res, cfg, scenarios[0])
    ctrl_logged = type(scenarios[0].controller).logged
    veh = type(scenarios[0].vehicle)
    data_vars: dict[str, Any] = {}
    bad = codes != FAIL_NONE
    for key, arr in res.logs.items():
        a = np.asarray(arr)
        if a.dtype != np.float64:
            raise TypeError(f"result {key} is {a.dtype}, expected float64 (is x64 enabled?)")
        if np.any(bad):  # mask everything logged after a failure
            a = a.copy()
            mask = times[None, :] > fail_t[:, None]
            a[mask & bad[:, None]] = np.nan
        if key in LOOP_VARIABLES:
            long_name, units, dim = LOOP_VARIABLES[key]
        elif key in ctrl_logged:
            long_name, units, dim = ctrl_logged[key]
        else:
            long_name, units, dim = key, "", "dof"
        dims = ("run", "time", dim) if a.ndim == 3 else ("run", "time")
        data_vars[key] = (dims, a, {"long_name": long_name, "units": units_for(units, veh)})
    data_vars["status"] = (("run",), codes, {"long_name": "run status",
                                             "flag_values": np.array(list(FAIL_LABELS)),
                                             "flag_meanings": "ok non_finite_state pitch_limit",
                                             "meaning": json.dumps(FAIL_LABELS)})
    data_vars["fail_time"] = (("run",), fail_t, {"long_name": "time the run stopped (NaN: ok)",
                                                 "units": "s"})
    data_vars["fail_quantity"] = (("run",), np.array(quantities, dtype=object),
                                  {"long_name": "state component that stopped the run"})
    ds = xr.Dataset(
        data_vars,
        coords={"run": ("run", list(names), {"long_name": "run name"}),
                "time": ("time", times, {"units": "s", "long_name": "time",
                                         "standard_name": "time"}),
                "dof": ("dof", list(veh.dof_names), {"long_name": _dof_long_name(veh)}),
                "body": ("body", list(veh.body_names), {"long_name": "body-frame velocity "
                                                        "component"}),
                **_thruster_coord(scenarios[0])},
        attrs={
            "Conventions": "CF-1.8",
            "title": "ptauv closed-loop simulation",
            "source": f"ptauv {_version()}",
            "ptauv_version": _version(),
            "dt": cfg.dt, "t_final": cfg.t_final, "log_interval": cfg.log_interval,
            "control_period": -1.0 if cfg.control_period is None else cfg.control_period,
            "pitch_limit_deg": cfg.pitch_limit_deg,
            "precision": cfg.precision,
            "integrator": "classical RK4, fixed step",
            "vehicle": veh.kind,
            "controller": type(scenarios[0].controller).kind,
            "observer": type(scenarios[0].observer).kind,
            "scenarios": json.dumps([s.to_dict() for s in scenarios]),
        },
    )
    return ds


def _diverged(res: SimResult, cfg: SimConfig, i: int, quantity: str,
              run_index: int | None) -> SimulationDiverged:
    code = int(np.asarray(res.fail_code)[i])
    t = float(np.asarray(res.fail_step)[i]) * cfg.dt
    state = {"eta": np.asarray(res.final.eta[i]), "nu": np.asarray(res.final.nu[i])}
    return SimulationDiverged(t, quantity, FAIL_LABELS[code], state, run_index)


def simulate(scn: Scenario, cfg: SimConfig | None = None, *, raise_on_failure: bool = True,
             name: str = "run") -> xr.Dataset:
    """Simulate one scenario; returns an :class:`xarray.Dataset` (dims ``time``, ``dof``,
    ``body``).

    Raises :class:`SimulationDiverged` (time, quantity, last finite state) if the run went
    non-finite or past the pitch limit, unless ``raise_on_failure=False``, in which case the
    Dataset is returned with ``status`` set and values after the failure masked as NaN.
    """
    cfg = cfg or SimConfig()
    res = jax.device_get(run(scn, cfg))
    res = jax.tree_util.tree_map(lambda a: np.asarray(a)[None], res)
    ds = to_dataset(res, cfg, [scn], [name])
    if raise_on_failure and int(res.fail_code[0]) != FAIL_NONE:
        raise _diverged(res, cfg, 0, str(ds["fail_quantity"].values[0]), None)
    return ds.isel(run=0)


def simulate_batch(scenarios: Sequence[Scenario] | Scenario, cfg: SimConfig | None = None,
                   *, names: Sequence[str] | None = None) -> xr.Dataset:
    """Simulate a batch under ``jax.vmap``; returns an :class:`xarray.Dataset` with a ``run`` dim.

    ``scenarios`` is a list of identically-structured scenarios (or one scenario whose leaves
    already carry a leading batch axis). Failing runs are flagged in ``status``/``fail_time``/
    ``fail_quantity`` and masked after their failure; the other runs are unaffected.
    """
    cfg = cfg or SimConfig()
    if isinstance(scenarios, Scenario):
        batched = scenarios
        items = unstack(batched, int(np.asarray(batched.eta0).shape[0]))
    else:
        items = list(scenarios)
        batched = stack(items)
    res = jax.tree_util.tree_map(np.asarray, jax.device_get(run_batch(batched, cfg)))
    names = list(names) if names is not None else [f"run{i}" for i in range(len(items))]
    return to_dataset(res, cfg, items, names)


def run_metrics(ds: Any, bound_s: float | None, tau_max: Sequence[float],
                tol: Sequence[float] = DEFAULT_TOL, observer_t0: float = 0.0) -> dict[str, Any]:
    """The SPEC section 9 metrics of a single-run Dataset (see :func:`metrics_from_arrays`)."""
    get = lambda v: series(ds, v)
    thrust = ((get("f_cmd"), get("tau_box"), get("tau_alloc")) if "f_cmd" in ds else None)
    return metrics_from_arrays(ds["time"].values, get("eta_e"), get("tau_c"), get("tau_sat"),
                               get("F_r"), get("f_l"), bound_s, tau_max, tol, observer_t0,
                               thrust)
