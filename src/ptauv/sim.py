"""The one closed-loop simulator (SPEC section 9).

Classical fixed-step RK4 over the whole closed-loop state (plant η, ν plus the controller's and
the observer's own states), the controller evaluated at every RK4 stage (continuous-time
controller, the paper's setting) or, with ``SimConfig.control_period``, sampled and held
(zero-order hold) over each control period. Time advances in ``jax.lax.scan``; batches run under
``jax.vmap``; one compilation per structure (the types and static options of the scenario's
parts, and the :class:`SimConfig`).

A run stops (freezes its state) at the first step whose state is non-finite or whose pitch reaches
``pitch_limit_deg``; :func:`simulate` then raises :class:`SimulationDiverged` naming the time and
quantity, while :func:`simulate_batch` flags the failing runs and returns the others.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from functools import partial
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from . import _config  # noqa: F401  (x64 + compilation cache)
from ._pytree import DOF_NAMES, ParameterError, pytree_dataclass, stack, to_plain
from .actuators import ActuatorParams, lumped_disturbance, solve_fault_loop
from .controllers.pd import ComputedTorquePD
from .disturbances import SinusoidalDisturbance
from .integrate import rk4_step
from .observers.base import NoObserver
from .params import VehicleParams
from .plant import J_mul, nominal_forces, trig
from .references import Spiral
from .signals import Signals

PAPER_ETA0_IC1 = (0.5, 1.5, -0.05, math.pi / 18, math.pi / 9)
PAPER_ETA0_IC2 = (1.6, 0.7, -0.01, math.pi / 6, math.pi / 6)

FAIL_NONE, FAIL_NONFINITE, FAIL_PITCH = 0, 1, 2

ORACLE_MAX_ITERATIONS = 40
ORACLE_TOLERANCE = 1e-12
"""The oracle observer's algebraic loop, for controllers not affine in F_r, is solved by fixed-point
iteration τ ← command(F_known + f_l(sat τ)) until the relative change is below ORACLE_TOLERANCE
(contraction ≈ max k for the paper's faults) or ORACLE_MAX_ITERATIONS is reached."""
FAIL_LABELS = {FAIL_NONE: "ok", FAIL_NONFINITE: "non-finite state", FAIL_PITCH: "pitch limit"}


@pytree_dataclass
class Scenario:
    """Everything that defines one closed-loop run (all numeric leaves are batchable).

    Attributes:
        vehicle, actuator, disturbance, reference, controller, observer: the blocks.
        eta0: initial η [m, m, m, rad, rad] (NED); nu0: initial ν [m/s, m/s, m/s, rad/s, rad/s].
    """

    vehicle: VehicleParams = VehicleParams()
    actuator: ActuatorParams = ActuatorParams()
    disturbance: Any = SinusoidalDisturbance()
    reference: Any = Spiral()
    controller: Any = ComputedTorquePD()
    observer: Any = NoObserver()
    eta0: Any = PAPER_ETA0_IC1
    nu0: Any = (0.0, 0.0, 0.0, 0.0, 0.0)

    _vector_fields = {"eta0": 5, "nu0": 5}

    def _validate(self) -> None:
        th = np.asarray(self.eta0)[..., 3]
        if np.any(np.abs(th) >= np.pi / 2):
            raise ParameterError("eta0[3]", th, "|θ(0)| < π/2 rad",
                                 "J(η) is singular at cos θ = 0")

    def to_dict(self) -> dict[str, Any]:
        """Plain nested mapping of every parameter, each block tagged with its ``kind``."""
        return to_plain(self)


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Integration settings (static: a change recompiles).

    Attributes:
        dt: RK4 step [s] (> 0). t_final: horizon [s]; must be a whole number of steps.
        log_interval: output decimation [s]; a whole number of steps dividing the horizon.
        control_period: ``None`` for a continuous-time controller (evaluated at each RK4 stage),
            or a sampling period [s] (a whole number of steps) for a zero-order-hold controller.
        pitch_limit_deg: |θ| at which a run is stopped [deg] (0 < limit < 90).
    """

    dt: float = 1e-3
    t_final: float = 100.0
    log_interval: float = 0.1
    control_period: float | None = None
    pitch_limit_deg: float = 85.0

    def __post_init__(self) -> None:
        if not (self.dt > 0 and math.isfinite(self.dt)):
            raise ParameterError("dt", self.dt, "dt > 0 s (finite)")
        if not (self.t_final > 0 and math.isfinite(self.t_final)):
            raise ParameterError("t_final", self.t_final, "t_final > 0 s (finite)")
        if not (0 < self.pitch_limit_deg < 90):
            raise ParameterError("pitch_limit_deg", self.pitch_limit_deg, "0 < limit < 90 deg",
                                 "J(η) is singular at |θ| = 90°")
        self._whole("t_final", self.t_final, self.dt)
        li = self._whole("log_interval", self.log_interval, self.dt)
        if self.n_steps % li:
            raise ParameterError("log_interval", self.log_interval,
                                 f"a divisor of t_final = {self.t_final} s in whole steps of dt")
        if self.control_period is not None:
            self._whole("control_period", self.control_period, self.dt)

    @staticmethod
    def _whole(name: str, value: float, dt: float) -> int:
        if not (value > 0 and math.isfinite(value)):
            raise ParameterError(name, value, f"{name} > 0 s")
        n = round(value / dt)
        if n < 1 or abs(n * dt - value) > 1e-9 * max(1.0, value):
            raise ParameterError(name, value, f"a whole multiple of dt = {dt} s")
        return n

    @property
    def n_steps(self) -> int:
        return round(self.t_final / self.dt)

    @property
    def log_every(self) -> int:
        return round(self.log_interval / self.dt)

    @property
    def control_every(self) -> int:
        return 0 if self.control_period is None else round(self.control_period / self.dt)

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_steps // self.log_every + 1) * self.log_every * self.dt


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


# ---------------------------------------------------------------------------------------------
# closed-loop right-hand side
# ---------------------------------------------------------------------------------------------
def _signals(scn: Scenario, t: Array, eta: Array, nu: Array) -> Signals:
    tr = trig(eta)
    eta_d, deta_d, ddeta_d = scn.reference(t)
    return Signals(t, eta, nu, tr, eta_d, deta_d, ddeta_d, eta - eta_d, J_mul(tr, nu) - deta_d)


def initial_state(scn: Scenario) -> dict[str, Any]:
    """Closed-loop state at t = 0: plant, controller and observer parts."""
    eta = jnp.asarray(scn.eta0, dtype=jnp.float64)
    nu = jnp.asarray(scn.nu0, dtype=jnp.float64)
    sig = _signals(scn, jnp.asarray(0.0), eta, nu)
    return {"eta": eta, "nu": nu,
            "ctrl": scn.controller.init_state(sig, scn.vehicle),
            "obs": scn.observer.init_state(sig, scn.vehicle)}


def closed_loop(scn: Scenario, t: Array, X: dict[str, Any],
                tau_hold: Array | None = None, update: Array | bool = True
                ) -> tuple[dict[str, Any], dict[str, Array]]:
    """d X / dt and the logged signals at (t, X).

    With ``tau_hold`` (sampled controller) the command applied is the held one unless ``update``
    is true, in which case the freshly computed command is applied (and returned as ``tau_c``).
    """
    veh, act = scn.vehicle, scn.actuator
    eta, nu = X["eta"], X["nu"]
    sig = _signals(scn, t, eta, nu)
    d = scn.disturbance(t)
    tau_max = jnp.asarray(act.tau_max)
    F_known = scn.observer.estimate(X["obs"], sig, veh)
    tau_c, outs = scn.controller.command(X["ctrl"], sig, veh, F_known)
    if scn.observer.oracle:
        k, tau_a = act.fault.at(t)
        if scn.controller.affine_in_estimate:
            # τ = τ_pre − f_l(τ) = τ_pre + k sat(τ) + τ_a − d  →  closed form per DOF
            tau_c = solve_fault_loop(tau_c + tau_a - d, k, tau_max)
        else:
            tau_c, outs = _solve_oracle_loop(scn, X, sig, F_known, tau_c, outs, d, t)
    if tau_hold is not None:
        tau_c = jnp.where(update, tau_c, tau_hold)
    tau_sat = act.saturate(tau_c)
    f_l = lumped_disturbance(act, tau_sat, d, t)
    F_r = F_known + f_l if scn.observer.oracle else F_known
    tau_act = tau_sat + f_l
    mvec = veh.mass_vector()
    nud = (tau_act - nominal_forces(veh, sig.tr, nu)) / mvec
    dX = {
        "eta": J_mul(sig.tr, nu),
        "nu": nud,
        "ctrl": scn.controller.state_derivative(X["ctrl"], sig, veh, tau_c, tau_sat, F_r, outs),
        "obs": scn.observer.state_derivative(X["obs"], sig, veh, tau_sat, f_l),
    }
    logged = {"eta_d": sig.eta_d, "eta_e": sig.eta_e, "tau_c": tau_c, "tau_sat": tau_sat,
              "tau_act": tau_act, "F_r": F_r, "f_l": f_l, "d": d, **outs}
    return dX, logged


def _solve_oracle_loop(scn: Scenario, X: dict[str, Any], sig: Signals, F_known: Array,
                       tau0: Array, outs0: dict[str, Array], d: Array, t: Array
                       ) -> tuple[Array, dict[str, Array]]:
    act = scn.actuator

    def body(c: tuple) -> tuple:
        i, tau, _, _ = c
        F_it = F_known + lumped_disturbance(act, act.saturate(tau), d, t)
        tau_new, outs = scn.controller.command(X["ctrl"], sig, scn.vehicle, F_it)
        return i + 1, tau_new, tau, outs

    def cond(c: tuple) -> Array:
        i, tau, prev, _ = c
        change = jnp.max(jnp.abs(tau - prev)) / (1.0 + jnp.max(jnp.abs(tau)))
        return (i < ORACLE_MAX_ITERATIONS) & (change > ORACLE_TOLERANCE)

    c0 = body((0, tau0, tau0, outs0))
    _, tau, _, outs = jax.lax.while_loop(cond, body, c0)
    return tau, outs


def rk4_closed_loop(scn: Scenario, t: Array, X: Any, dt: float,
                    tau_hold: Array | None = None, update: Array | bool = True
                    ) -> tuple[Any, Array]:
    """One RK4 step of the closed loop; returns (X(t+dt), the command applied)."""
    f = partial(closed_loop, scn, tau_hold=tau_hold, update=update)
    rest = None
    if tau_hold is not None:  # stages 2-4 hold the command chosen at stage 1
        rest = lambda o1: partial(closed_loop, scn, tau_hold=o1["tau_c"], update=False)
    Xn, o1 = rk4_step(f, t, X, dt, rest)
    return Xn, o1["tau_c"]


def _flat(X: Any) -> Array:
    leaves = [jnp.ravel(v) for v in jax.tree_util.tree_leaves(X)]
    return jnp.concatenate(leaves)


def state_labels(scn: Scenario) -> list[str]:
    """Human-readable names of the flattened closed-loop state components (for error messages)."""
    X = jax.eval_shape(initial_state, scn)
    labels = []
    for path, leaf in jax.tree_util.tree_flatten_with_path(X)[0]:
        name = "".join(str(getattr(k, "key", getattr(k, "name", getattr(k, "idx", k))))
                       if i == 0 else f".{getattr(k, 'key', getattr(k, 'name', k))}"
                       for i, k in enumerate(path))
        n = int(np.prod(leaf.shape)) if leaf.shape else 1
        if name in ("eta", "nu") and n == 5:
            labels += [f"{name}[{i}] ({DOF_NAMES[i]})" for i in range(5)]
        else:
            labels += [f"{name}[{i}]" for i in range(n)] if leaf.shape else [name]
    return labels


def _run(scn: Scenario, cfg: SimConfig) -> dict[str, Any]:
    """Simulate one scenario (pure; jit/vmap it). Returns logged arrays and the status."""
    dt = cfg.dt
    n_ctrl = cfg.control_every
    sampled = n_ctrl > 0
    pitch_lim = math.radians(cfg.pitch_limit_deg)
    X0 = initial_state(scn)
    tau0 = jnp.zeros(5)

    def step(carry: tuple, _: None) -> tuple[tuple, None]:
        k, X, hold, code, k_fail, i_fail = carry
        t = k * dt
        if sampled:
            Xn, tau_used = rk4_closed_loop(scn, t, X, dt, hold, (k % n_ctrl) == 0)
        else:
            Xn, tau_used = rk4_closed_loop(scn, t, X, dt)
        flat = _flat(Xn)
        finite = jnp.isfinite(flat)
        all_finite = jnp.all(finite)
        pitch_ok = jnp.abs(Xn["eta"][3]) < pitch_lim
        ok = all_finite & pitch_ok
        fresh_fail = (code == FAIL_NONE) & ~ok
        new_code = jnp.where(all_finite, FAIL_PITCH, FAIL_NONFINITE)
        code = jnp.where(fresh_fail, new_code, code)
        k_fail = jnp.where(fresh_fail, k + 1, k_fail)
        i_fail = jnp.where(fresh_fail, jnp.where(all_finite, 3, jnp.argmin(finite)), i_fail)
        keep = code == FAIL_NONE
        X = jax.tree_util.tree_map(lambda a, b: jnp.where(keep, a, b), Xn, X)
        hold = jnp.where(keep, tau_used, hold) if sampled else hold
        return (k + 1, X, hold, code, k_fail, i_fail), None

    def logged_at(k: Array, X: Any, hold: Array) -> dict[str, Array]:
        t = k * dt
        if sampled:
            _, o = closed_loop(scn, t, X, hold, (k % n_ctrl) == 0)
        else:
            _, o = closed_loop(scn, t, X)
        return {"eta": X["eta"], "nu": X["nu"], **o}

    def outer(carry: tuple, _: None) -> tuple[tuple, dict[str, Array]]:
        log = logged_at(carry[0], carry[1], carry[2])
        carry, _ = jax.lax.scan(step, carry, None, length=cfg.log_every)
        return carry, log

    zero_i = jnp.asarray(0, dtype=jnp.int64)
    carry0 = (zero_i, X0, tau0, zero_i, jnp.asarray(-1, dtype=jnp.int64), zero_i)
    n_outer = cfg.n_steps // cfg.log_every
    carry, logs = jax.lax.scan(outer, carry0, None, length=n_outer)
    last = logged_at(carry[0], carry[1], carry[2])
    logs = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b[None]]), logs, last)
    return {"logs": logs, "final": carry[1], "fail_code": carry[3], "fail_step": carry[4],
            "fail_index": carry[5]}


_run_single = jax.jit(_run, static_argnums=1)


@partial(jax.jit, static_argnums=1)
def _run_batch(scn: Scenario, cfg: SimConfig) -> dict[str, Any]:
    return jax.vmap(lambda s: _run(s, cfg))(scn)


def run_raw(scn: Scenario, cfg: SimConfig, batched: bool = False) -> dict[str, Any]:
    """The compiled core: logged arrays as JAX arrays (no xarray). For benchmarks and sweeps."""
    return (_run_batch if batched else _run_single)(scn, cfg)


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------
def simulate(scn: Scenario, cfg: SimConfig | None = None, *, raise_on_failure: bool = True,
             name: str = "run") -> Any:
    """Simulate one scenario; returns an :class:`xarray.Dataset` (see :mod:`ptauv.results`).

    Raises :class:`SimulationDiverged` (time, quantity, last finite state) if the run went
    non-finite or past the pitch limit, unless ``raise_on_failure=False``, in which case the
    Dataset is returned with ``status`` set and values after the failure masked as NaN.
    """
    from .results import to_dataset

    cfg = cfg or SimConfig()
    raw = jax.device_get(_run_single(scn, cfg))
    raw = jax.tree_util.tree_map(lambda a: np.asarray(a)[None], raw)
    ds = to_dataset(raw, cfg, [scn], [name])
    if raise_on_failure and int(raw["fail_code"][0]) != FAIL_NONE:
        raise _diverged(raw, cfg, 0, str(ds["fail_quantity"].values[0]), None)
    return ds.isel(run=0)


def simulate_batch(scenarios: Sequence[Scenario] | Scenario, cfg: SimConfig | None = None,
                   *, names: Sequence[str] | None = None) -> Any:
    """Simulate a batch under ``jax.vmap``; returns an :class:`xarray.Dataset` with a ``run`` dim.

    ``scenarios`` is a list of identically-structured scenarios (or one scenario whose leaves
    already carry a leading batch axis). Failing runs are flagged in ``status``/``fail_time``/
    ``fail_quantity`` and masked after their failure; the other runs are unaffected.
    """
    from .results import to_dataset

    cfg = cfg or SimConfig()
    if isinstance(scenarios, Scenario):
        batched = scenarios
        n = int(np.asarray(batched.eta0).shape[0])
        items = [jax.tree_util.tree_map(lambda a, i=i: np.asarray(a)[i], batched)
                 for i in range(n)]
    else:
        items = list(scenarios)
        batched = stack(items)
    raw = jax.device_get(_run_batch(batched, cfg))
    raw = jax.tree_util.tree_map(np.asarray, raw)
    names = list(names) if names is not None else [f"run{i}" for i in range(len(items))]
    return to_dataset(raw, cfg, items, names)


def failure_quantity(code: int, index: int, cfg: SimConfig, labels: Sequence[str]) -> str:
    """The quantity that stopped a run: the pitch limit, or the first non-finite state
    component named by ``labels`` (from :func:`state_labels`)."""
    if code == FAIL_PITCH:
        return f"eta[3] (theta): |θ| ≥ {cfg.pitch_limit_deg}°"
    return labels[index] if index < len(labels) else f"state[{index}]"


def _diverged(raw: dict[str, Any], cfg: SimConfig, i: int, quantity: str,
              run: int | None) -> SimulationDiverged:
    code = int(raw["fail_code"][i])
    t = float(raw["fail_step"][i]) * cfg.dt
    state = {k: np.asarray(v[i]) for k, v in raw["final"].items() if k in ("eta", "nu")}
    return SimulationDiverged(t, quantity, FAIL_LABELS[code], state, run)
