"""The simulation engine (SPEC section 9): classical fixed-step RK4 over the whole closed-loop
state in ``jax.lax.scan``, batches under ``jax.vmap``, online metrics, failure detection; one
compilation per structure (the types and static options of the scenario's blocks, and the
:class:`~ptauv.sim.config.SimConfig`).

A run stops (freezes its state) at the first step whose state is non-finite or whose pitch reaches
``pitch_limit_deg``; the :class:`~ptauv.sim.state.SimResult` records the step, the reason and the
component. This module returns plain arrays; :mod:`ptauv.sim.results` turns them into an xarray
Dataset.
"""

from __future__ import annotations

import math
from functools import partial, wraps
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array
from jax.flatten_util import ravel_pytree

from ..control import pt
from ..control.discrete import DiscreteState
from ..integrate import rk4_step
from ..model import trig
from ..pytrees import ensure_registered
from . import blocking, online, precision, run_axis
from .blocking import batch_axes
from .config import SimConfig
from .dynamics import closed_loop, initial_state, measured, true_measurement
from .horizon import MIN_COMPILED_LOGS, compiled_config  # noqa: F401 (API)
from .sampled import discrete_controller
from .scenario import Scenario
from .state import FAIL_NONE, FAIL_NONFINITE, FAIL_PITCH, Carry, SimResult


def simulate_pure(scn: Scenario, cfg: SimConfig, mi: online.MetricInputs | None = None,
                  keep_logs: bool = True, axes: tuple[int | None, ...] | None = None,
                  size: int | None = None, remat: bool = False, n_live: Any = None,
                  fast: bool | None = None, minor: bool = False) -> SimResult:
    """Simulate one scenario, or a batch: the pure function behind :func:`run` and
    :func:`run_batch`, for use inside your own ``jax.jit`` / ``jax.grad`` (the tuner and the
    falsifier differentiate through it). ``cfg``, ``keep_logs``, ``axes``, ``size`` and
    ``remat`` must be static.

    ``axes`` (static): ``None`` for one run; for a batch, one entry per leaf of ``scn``
    (``jax.tree_util.tree_leaves`` order): 0 for a leaf with a leading run axis, ``None`` for a
    leaf shared by every run; ``size`` (static): the number of runs. The batch shares the time
    axis: the loop steps all runs together
    and evaluates each run's closed loop under ``jax.vmap``, so whatever depends only on time
    and shared leaves (the reference, the disturbance's sines, the parameter-only constants) is
    computed once per stage for the whole batch. With ``mi`` the metrics are accumulated in the
    loop on the log grid (:mod:`ptauv.sim.online`); ``keep_logs=False`` drops the trajectories.

    The loop carries the closed-loop state as one flat vector per run (``ravel_pytree`` of the
    :class:`~ptauv.sim.state.LoopState`), so each RK4 stage update, the freeze on failure and
    the finiteness check are one operation on it rather than one per state component. The
    closed loop appears in the program exactly twice (the RK4 stage loop's one copy, see
    :func:`ptauv.integrate.rk4_step`, and the logged evaluation) whatever the options: the
    outer loop logs first and then steps, one extra time with the steps switched off, so the
    final sample needs no copy of its own (compile and trace time scale with the number of
    copies).

    ``remat`` (static): wrap each RK4 step in ``jax.checkpoint``, so reverse-mode
    differentiation stores one carry per step and recomputes the stages instead of storing
    every stage's intermediates (:mod:`ptauv.falsify`); the forward program is the same.

    ``n_live`` (traced, optional): the run's true number of steps when ``cfg`` is a longer
    *compiled* horizon (:func:`compiled_config`): the steps from ``n_live`` on are not taken (the
    passes after the last log skip their steps), the metrics stop at the last log, and the logs
    beyond it (the pad) are left for the caller to cut (:func:`run` does). The runs of one
    structure whose horizons round to the same compiled horizon share one program; the steps
    taken, and so every result, are those of ``cfg`` with ``t_final = n_live·dt``.

    ``fast`` (static): a batch's form (:func:`ptauv.sim.blocking.fast_form`; None: from ``size``).
    ``minor`` (static): a fast-form batch of a continuous loop without sensors or currents
    carries its state as ``(state, runs)`` between logs (:mod:`ptauv.sim.run_axis`).
    """
    ensure_registered()  # (blocks defined before JAX: see ptauv.pytrees)
    if precision.reduced(cfg):
        if jax.dtypes.canonicalize_dtype(np.float64) == np.float64:
            raise ValueError("precision = 'float32': call run()/run_batch() (they trace the "
                             "loop with JAX's 64-bit types off); simulate_pure runs float64 "
                             "only")
        precision.check(scn, cfg)  # (static: the structure decides)
    dt = cfg.dt
    n_ctrl = cfg.control_every
    n_steps = cfg.n_steps
    horizon: Any = n_steps if n_live is None else n_live  # steps taken
    sampled = n_ctrl > 0
    pitch_lim = math.radians(cfg.pitch_limit_deg)
    leaves, tdef = jax.tree_util.tree_flatten(scn)
    batched = axes is not None
    if fast is None:  # (run_batch decides for the whole batch, logged or not)
        fast = blocking.fast_form(size, n_steps)
    fast = batched and fast  # else the single run's form
    one = (jax.tree_util.tree_unflatten(tdef, [x if ax is None else x[0]
                                               for x, ax in zip(leaves, axes)])
           if batched else scn)
    shapes = jax.eval_shape(initial_state, one)
    n_dof = type(one.vehicle).n_dof()
    pitch = type(one.vehicle).pitch_index
    _, unravel = ravel_pytree(jax.tree_util.tree_map(lambda a: jnp.zeros(a.shape, a.dtype),
                                                     shapes))

    def per_run(fn: Any, *rest_axes: int | None) -> Any:
        """``fn(scn, *rest)`` for one run → the same over the batch (scn leaves by ``axes``)."""
        if not batched:
            return fn
        g = lambda lv, *rest: fn(jax.tree_util.tree_unflatten(tdef, lv), *rest)
        vg = jax.vmap(g, in_axes=(list(axes), *rest_axes), axis_size=size)
        return lambda s_, *rest: vg(jax.tree_util.tree_leaves(s_), *rest)

    def trig_mode(fn: Any, time_arg: int | None = None) -> Any:
        """``fn`` traced, in a batch's fast form (``blocking.fast_form``), with vectorisable
        float64 sin/cos (``ptauv.model.trig``) and its fractional powers behind conditionals on
        its time argument (``pt.fusion_boundaries``; the same time for every run); else as is."""
        @wraps(fn)  # (its name stays fn's: a single run's program is the one of before)
        def traced_in_mode(*a: Any, **kw: Any) -> Any:
            pred = a[time_arg] == a[time_arg] if fast and time_arg is not None else None
            with trig.float64_polynomials(fast), pt.fusion_boundaries(pred):
                return fn(*a, **kw)
        return traced_in_mode

    @jax.jit  # traced and lowered once however often it is called; XLA inlines it
    @partial(trig_mode, time_arg=1)
    def rhs(s_: Scenario, t: Array, x: Array, **kw: Any) -> tuple[Array, dict[str, Array]]:
        dX, o = closed_loop(s_, t, unravel(x), dt=dt, **kw)
        return ravel_pytree(dX)[0], o

    def advance_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any) -> Array:
        held = hold[0] if sampled else None  # sampled: only the plant moves
        f = lambda t_, x_: rhs(s_, t_, x_, vc=vc, meas=meas, held=held)
        # one run, a small batch: the stages as a loop over one copy of the closed loop
        # (compiles in ~60 % of the time); a batch: written out (faster under vmap, measured)
        return rk4_step(f, k * dt, x, dt, with_aux=False, loop=not fast)[0]

    def logged_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any
                   ) -> dict[str, Array]:
        X = unravel(x)
        _, o = rhs(s_, k * dt, x, vc=vc, meas=meas, held=hold[0] if sampled else None)
        return {"eta": X.eta, "nu": X.nu, **o}

    @trig_mode
    def sample_one(s_: Scenario, held: Array, x: Array, k: Array, vc: Any) -> Array:
        return s_.sensors.sample(held, true_measurement(s_, unravel(x), vc), k, dt,
                                 type(s_.vehicle).measurement_names())

    @partial(trig_mode, time_arg=1)
    def control_one(s_: Scenario, k: Array, x: Array, hold: Any, vc: Any, meas: Any,
                    first: bool = False) -> tuple[Array, Any]:
        """Sampled control at step k: the discrete controller's step() on what it measures;
        its new internal states go into the flat state, its command into the hold."""
        X = unravel(x)
        dc = discrete_controller(s_, cfg)
        y = measured(s_, X, vc, meas)
        ref = s_.vehicle.lift_reference(s_.reference(k * dt), s_.reference)
        if first:
            cmd, st = dc.start(y, ref, k * dt)
        else:
            cmd, st = dc.step(DiscreteState(X.ctrl, X.obs, hold[1]), y, ref, k * dt)
        xn = ravel_pytree(X._replace(ctrl=st.ctrl, obs=st.obs))[0]
        return xn, (cmd, st.pending)

    @trig_mode
    def flat_init(s_: Scenario) -> Array:
        return ravel_pytree(initial_state(s_))[0]

    advance = per_run(advance_one, None, 0, 0, 0, 0)
    minor = (minor and batched and fast and not sampled and one.sensors is None
             and one.current is None and run_axis.available())
    if minor:
        advance = run_axis.rk4_advance(rhs, tdef, leaves, axes, size, dt)
    logged_at = per_run(logged_one, None, 0, 0, 0, 0)
    has_sensors = one.sensors is not None
    sample = per_run(sample_one, 0, 0, None, 0)
    control = per_run(control_one, None, 0, 0, 0, 0)
    has_current = one.current is not None
    next_current = per_run(lambda s_, v, k: s_.current.advance(v, k, dt), 0, None)
    update = online.update if not batched else jax.vmap(
        online.update, in_axes=(0, None, 0, 0, 0, 0))
    flat0 = per_run(flat_init)(scn)
    tau_max = per_run(lambda s_: jnp.asarray(s_.actuator.tau_max))(scn)
    lead = flat0.shape[:-1]  # () or (runs,)

    def select(keep: Array, new: Any, old: Any) -> Any:
        """Per run: ``new`` where ``keep`` (shape ``lead``), else ``old`` (pytrees)."""
        return jax.tree_util.tree_map(
            lambda n, o: jnp.where(keep.reshape(keep.shape + (1,) * (n.ndim - keep.ndim)), n, o),
            new, old)

    def step(c: Carry, _: None) -> tuple[Carry, None]:
        meas = c.meas
        if has_sensors and not sampled:  # sampled: c.meas is already this step's sample
            meas = sample(scn, c.meas, c.X, c.k, c.vc)
        xn = advance(scn, c.k, c.X, c.hold, c.vc, meas)
        all_finite = jnp.isfinite(jnp.max(jnp.abs(xn), axis=0 if minor else -1))  # NaN, inf
        ok = all_finite & (jnp.abs(xn[pitch] if minor else xn[..., pitch]) < pitch_lim)  # η 1st
        # the steps after the horizon (last outer pass) change nothing; with a compiled horizon
        # every step taken is live (n_live is a whole number of passes; the cond skips the rest)
        live = c.k < n_steps if n_live is None else True
        fresh_fail = (c.code == FAIL_NONE) & ~ok & live
        code = jnp.where(fresh_fail, jnp.where(all_finite, FAIL_PITCH, FAIL_NONFINITE), c.code)
        k_fail = jnp.where(fresh_fail, c.k + 1, c.k_fail)
        keep_run = (code == FAIL_NONE) & live
        keep = keep_run[None] if minor else keep_run[..., None]
        x = jnp.where(keep, xn, c.X)
        x_bad = jnp.where(fresh_fail[None] if minor else fresh_fail[..., None], xn, c.X_bad)
        vc = c.vc
        if has_current and one.current.varies:  # exact discrete update, held over the stages
            vc = jnp.where(keep, next_current(scn, c.vc, c.k), c.vc)
        hold = c.hold
        if has_sensors:
            if sampled:  # the measurement of step k + 1, for the control update below
                meas = sample(scn, c.meas, x, c.k + 1, vc)
            meas = jnp.where(keep, meas, c.meas)
        if sampled:  # the discrete controller's step() at each sample (a real conditional)
            due = (c.k + 1) % n_ctrl == 0
            xc, hc = jax.lax.cond(due, lambda: control(scn, c.k + 1, x, hold, vc, meas),
                                  lambda: (x, hold))
            x, hold = select(keep_run, (xc, hc), (x, hold))
        return Carry(c.k + 1, x, hold, code, k_fail, x_bad, vc, meas), None

    def steps(c: Carry) -> Carry:
        t = (lambda c_: c_._replace(X=c_.X.T, X_bad=c_.X_bad.T)) if minor else (lambda c_: c_)
        return t(jax.lax.scan(jax.checkpoint(step) if remat else step, t(c), None,
                              length=cfg.log_every)[0])

    def outer(state: tuple, _: None) -> tuple[tuple, dict[str, Array]]:
        c, acc = state
        k = jnp.minimum(c.k, horizon)  # the last pass logs the final state at t_final
        meas = c.meas
        if has_sensors and not sampled:
            meas = sample(scn, c.meas, c.X, k, c.vc)
        log = logged_at(scn, k, c.X, c.hold, c.vc, meas)
        if mi is not None:
            masked = (c.code != FAIL_NONE) & (k > c.k_fail)  # as the Dataset masks samples
            new = update(acc, k * dt, log, masked, tau_max, mi)
            acc = new if n_live is None else jax.tree_util.tree_map(  # the pad adds nothing
                lambda a, b: jnp.where(c.k <= horizon, a, b), new, acc)
        if n_live is None:
            c = steps(c)
        else:  # a compiled horizon longer than the run's: the passes after it (the pad) take
            # no step, the counter advances as the steps would (the logged evaluation stays
            # outside the conditional: inside one, XLA rounds some logged forces differently)
            c = jax.lax.cond(c.k < horizon, steps,
                             lambda c_: c_._replace(k=c_.k + cfg.log_every), c)
        return (c, acc), (log if keep_logs else {})

    zero_i = jnp.zeros(lead, dtype=int)
    vc0 = per_run(lambda s_: s_.current.initial())(scn) if has_current else ()
    meas0 = jnp.zeros((*lead, 2 * n_dof)) if has_sensors else ()
    k0 = jnp.asarray(0, dtype=int)
    hold0: Any = jnp.zeros((*lead, n_dof))
    if sampled:  # the first sample at t = 0: its measurement, init() and step()
        if has_sensors:
            meas0 = sample(scn, meas0, flat0, k0, vc0)
        first = per_run(partial(control_one, first=True), None, 0, 0, 0, 0)
        flat0, hold0 = first(scn, k0, flat0, (), vc0, meas0)
    carry0 = Carry(k0, flat0, hold0, zero_i, zero_i - 1, flat0, vc0, meas0)
    acc0 = None
    if mi is not None:
        n_thr = 0 if one.thrusters is None else one.thrusters.n
        acc0 = (online.init(n_dof, n_thr=n_thr) if not batched
                else jax.vmap(lambda _: online.init(n_dof, n_thr=n_thr))(zero_i))
    n_outer = n_steps // cfg.log_every
    (carry, acc), logs = jax.lax.scan(outer, (carry0, acc0), None, length=n_outer + 1)
    if batched:  # scan stacks time first: (time, run, …) → (run, time, …)
        logs = jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, 0, 1), logs)
    i_fail = jnp.where(carry.code == FAIL_NONFINITE,
                       jnp.argmin(jnp.isfinite(carry.X_bad), axis=-1),
                       jnp.where(carry.code == FAIL_PITCH, pitch, 0))
    final = jax.vmap(unravel)(carry.X) if batched else unravel(carry.X)
    return SimResult(logs, final, carry.code, carry.k_fail, i_fail, acc)


def _traced(*trees: Any) -> bool:
    """Whether any leaf is a JAX tracer (``run`` called under ``jit``, ``grad``, ``vmap``):
    then the exact horizon is compiled (the host-side cut cannot see traced values, and a
    shared program buys nothing inside the caller's own)."""
    return any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(trees))


def _cut(logs: Any, n: int, axis: int) -> Any:
    """The first ``n`` log instants along ``axis``, sliced on the host (~0.6 ms for Case 1's
    logs; a jitted slice costs 0.1–0.3 s of compile per log count, measured)."""
    idx = (slice(None),) * axis + (slice(0, n),)
    return jax.tree_util.tree_map(lambda a: jnp.asarray(np.asarray(a)[idx]), logs)


run_compiled = jax.jit(simulate_pure, static_argnums=(1, 3, 6))
"""``jax.jit`` of :func:`simulate_pure` for one run (arguments as it; what :func:`run` calls)."""

_run_batch = jax.jit(simulate_pure, static_argnums=(1, 3, 4, 5, 6),
                     static_argnames=("fast", "minor"))


def run(scn: Scenario, cfg: SimConfig | None = None, metrics: online.MetricInputs | None = None,
        logs: bool = True, remat: bool = False) -> SimResult:
    """Simulate one scenario (compiled once per structure and compiled horizon); returns JAX arrays.

    ``metrics``: accumulate the run metrics in the loop (``SimResult.metrics``; see
    :mod:`ptauv.sim.online`); ``logs=False``: return no trajectories (a different compiled
    program); ``remat``: ``jax.checkpoint`` every RK4 step (for reverse-mode derivatives of long
    runs; the forward program is the same). The program is compiled for the horizon
    :func:`compiled_config` gives (its steps beyond ``cfg.t_final`` are not taken and its logs
    are cut to ``cfg``'s instants: the results are those of ``cfg`` bit for bit, the online
    metrics' float sums to an ulp), so runs whose horizons round alike share a program."""
    cfg = cfg or SimConfig()
    traced = _traced(scn, metrics)
    precision.check_untraced(traced, cfg)
    scn, metrics = precision.prepare(scn, cfg), precision.prepare(metrics, cfg)
    big = cfg if traced else compiled_config(cfg)  # under a transform: exact
    with precision.loop_precision(cfg):
        if big is cfg:
            res = run_compiled(scn, cfg, metrics, bool(logs), None, None, bool(remat))
        else:
            res = run_compiled(scn, big, metrics, bool(logs), None, None, bool(remat),
                               jnp.asarray(cfg.n_steps, dtype=int))
            res = res._replace(logs=_cut(res.logs, cfg.n_steps // cfg.log_every + 1, 0))
    return precision.widen(res, cfg)


def run_batch(batch: Scenario, cfg: SimConfig | None = None,
              metrics: online.MetricInputs | None = None, logs: bool = True,
              share: bool = False, axes: tuple[int | None, ...] | None = None,
              remat: bool = False, block: int | None = None) -> SimResult:
    """Simulate a batch: ``batch`` is a :class:`Scenario` whose leaves carry a leading run axis
    (see :func:`ptauv.blocks.stack`). ``metrics`` (leaves with the same leading run axis) and
    ``logs`` as in :func:`run`; a batch with ``logs=False`` keeps only a few 5-vectors per run
    whatever the horizon.

    Without logs the program is compiled for :func:`compiled_config`'s horizon (shared by the
    horizons that round to it; the steps taken are the run's own), with logs for ``cfg``'s.

    ``share=True`` passes the leaves every run holds in common once (:func:`batch_axes`), so
    the work that depends only on them and on time is done once per batch: about 10 % faster
    for a Case 1 sweep batch, but the runs then agree with single runs to ~1e-9 m in η after
    30 s instead of 1e-14 (``docs/decisions.md``). ``axes`` sets the pattern directly (one
    compiled program each); ``remat`` as in :func:`run`.

    A batch of more than ``block`` runs (default :func:`ptauv.sim.blocking.block_runs`) runs as
    near-equal blocks of at most that many, in the core's caches (:mod:`ptauv.sim.blocking`);
    ``block=0``: as one program. Under a caller's transform the batch is never split. Its form
    (:func:`ptauv.sim.blocking.fast_form`) is the whole batch's, logged or not."""
    cfg = cfg or SimConfig()
    traced = _traced(batch, metrics)
    precision.check_untraced(traced, cfg)
    if block is not None and (isinstance(block, bool) or not isinstance(block, int | np.integer)
                              or block < 0):
        raise ValueError(f"block = {block!r}: a whole number of runs ≥ 0 (0: one program)")
    batch, metrics = precision.prepare(batch, cfg), precision.prepare(metrics, cfg)
    leaves, tdef = jax.tree_util.tree_flatten(batch)
    if axes is None:
        axes = batch_axes(batch) if share else (0,) * len(leaves)
    if len(axes) != len(leaves):
        raise ValueError(f"axes has {len(axes)} entries for {len(leaves)} scenario leaves")
    size = int(np.shape(leaves[0])[0])
    compiled = compiled_config(cfg)
    big = cfg if logs or traced else compiled  # logs: exact
    fast = blocking.fast_form(size, compiled.n_steps)  # logged or not: one form
    minor = fast and run_axis.available()  # (decided here, outside any trace)
    per_block = blocking.block_runs(cfg) if block is None else int(block)

    def one(b: Scenario, m: Any) -> SimResult:  # one compiled call (the whole batch's axes)
        lv = jax.tree_util.tree_leaves(b)
        packed = jax.tree_util.tree_unflatten(tdef, [np.asarray(x)[0] if ax is None else x
                                                     for x, ax in zip(lv, axes)])
        n = int(np.shape(lv[0])[0])
        with precision.loop_precision(cfg):
            if big is cfg:
                res = _run_batch(packed, cfg, m, bool(logs), tuple(axes), n, bool(remat),
                                 fast=fast, minor=minor)
            else:
                res = _run_batch(packed, big, m, False, tuple(axes), n, bool(remat),
                                 jnp.asarray(cfg.n_steps, dtype=int), fast=fast, minor=minor)
        return precision.widen(res, cfg)

    if not traced and 0 < per_block < size:
        return blocking.run_in_blocks(one, batch, metrics, size, per_block)
    return one(batch, metrics)
