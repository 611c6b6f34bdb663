"""Thruster layouts: the allocation matrix, attainability (λ*) and failure analysis.

A thruster j sits at r_j (body frame, m, from the origin of the body frame: the centre of
gravity here) and pushes along the unit vector d_j with a thrust f_j ∈ [f_min,j, f_max,j] (N;
asymmetric limits allowed: propellers are weaker in reverse). Its column of the 6×n
configuration matrix is [d_j; r_j × d_j] (surge, sway, heave forces [N]; roll, pitch, yaw
moments [N·m] per N of thrust). A 6-DOF vehicle uses it as the allocation matrix B (6×n); the
5-DOF model has no roll, so its B (5×n) is the other five rows.

**Roll on the 5-DOF model.** A layout whose roll row is not identically zero is *refused* for
the 5-DOF vehicle: that model cannot represent the roll moment such a layout produces, and an
allocator that merely held it at zero would hide that every command changes a state the plant
does not have (decision recorded in docs/thrusters.md); use a 6-DOF vehicle (``rigid6``). A
layout may instead give B directly (``matrix``, 5 or 6 rows), for tests and for vehicles
described by their allocation matrix.

**Attainability** (λ*, the per-DOF intercepts, the failure table):
:mod:`ptauv.model.attainability`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np

ROWS6 = ("surge", "sway", "heave", "roll", "pitch", "yaw")
ROWS5 = (0, 1, 2, 4, 5)
"""The rows of the 6×n configuration matrix kept by the 5-DOF model (roll dropped)."""
ROW_SYMBOLS = {5: ("X", "Y", "Z", "M", "N"), 6: ("X", "Y", "Z", "K", "M", "N")}
"""The force/moment symbols of B's rows for a 5-DOF and a 6-DOF vehicle."""
ROW_NAMES = {5: ("surge X", "sway Y", "heave Z", "pitch M", "yaw N"),
             6: ("surge X", "sway Y", "heave Z", "roll K", "pitch M", "yaw N")}


class ThrusterError(ValueError):
    """An invalid thruster layout (the message names the thruster and the field)."""


@dataclasses.dataclass(frozen=True)
class Thruster:
    """One thruster: position r [m, body frame], unit direction d, thrust limits [N], optional
    first-order time constant [s] and rate limit [N/s]."""

    name: str
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    f_min: float
    f_max: float
    time_constant: float | None = None
    rate_limit: float | None = None

    def column6(self) -> np.ndarray:
        """[d; r × d]: body force and moment per newton of thrust."""
        r = np.asarray(self.position, dtype=float)
        d = np.asarray(self.direction, dtype=float)
        return np.concatenate([d, np.cross(r, d)])


@dataclasses.dataclass(frozen=True)
class ThrusterLayout:
    """A thruster layout: its allocation matrix ``B`` (5×n: surge, sway, heave, pitch, yaw rows
    for the 5-DOF vehicle; 6×n with roll for a 6-DOF one) and the thrust limits. Build it with
    :meth:`from_thrusters` or :meth:`from_matrix`."""

    B: np.ndarray
    f_min: np.ndarray
    f_max: np.ndarray
    names: tuple[str, ...]
    thrusters: tuple[Thruster, ...] = ()
    tau_max: tuple[float, ...] | None = None
    """The per-DOF box [N, N·m] the layout is analysed against by default (a layout file's
    ``tau_max``; None: the paper's τ_max, 5-DOF only)."""

    @property
    def n(self) -> int:
        return self.B.shape[1]

    @property
    def n_dof(self) -> int:
        """The DOFs of B's rows (5 or 6)."""
        return self.B.shape[0]

    @classmethod
    def from_thrusters(cls, thrusters: Sequence[Thruster], roll_tol: float = 1e-9,
                       n_dof: int = 5) -> ThrusterLayout:
        """From positions and directions, for a vehicle of ``n_dof`` DOFs (5: the roll row is
        dropped, and refused when not zero, see the module doc; 6: the full configuration
        matrix)."""
        if n_dof not in (5, 6):
            raise ThrusterError(f"a layout is for a vehicle of 5 or 6 DOFs, not {n_dof}")
        if not thrusters:
            raise ThrusterError("a layout needs at least one thruster")
        names = [t.name for t in thrusters]
        dup = first_duplicate(names)
        if dup is not None:
            j, name = dup
            raise ThrusterError(f"thruster {j} ({name}): the name {name!r} is also thruster "
                                f"{names.index(name)}'s; names identify thrusters (the "
                                "failure table, thrusters.names, faults): give each its own")
        cols = []
        for j, t in enumerate(thrusters):
            d = np.asarray(t.direction, dtype=float)
            r = np.asarray(t.position, dtype=float)
            if d.shape != (3,) or r.shape != (3,) or not (np.all(np.isfinite(d))
                                                         and np.all(np.isfinite(r))):
                raise ThrusterError(f"thruster {j} ({t.name}): position and direction are "
                                    "3 finite numbers each")
            norm = float(np.linalg.norm(d))
            if abs(norm - 1.0) > 1e-6:
                raise ThrusterError(f"thruster {j} ({t.name}): direction = {list(t.direction)} "
                                    f"has norm {norm:.6g}; allowed a unit vector")
            _check_limits(j, t.name, t.f_min, t.f_max)
            for field in ("time_constant", "rate_limit"):
                v = getattr(t, field)
                if v is not None and not (np.isfinite(v) and v > 0):
                    raise ThrusterError(f"thruster {j} ({t.name}): {field} = {v!r}; allowed "
                                        "> 0 (or absent)")
            cols.append(t.column6())
        check_dynamics([t.time_constant for t in thrusters], [t.name for t in thrusters])
        M6 = np.stack(cols, axis=1)
        bad = [f"{thrusters[j].name} ({M6[3, j]:+.4g} N·m/N)" for j in range(M6.shape[1])
               if abs(M6[3, j]) > roll_tol]
        if bad and n_dof == 5:
            raise ThrusterError(
                "the layout produces a roll moment, but the vehicle has 5 DOFs (surge, sway, "
                f"heave, pitch, yaw: no roll) and cannot represent it: {', '.join(bad)}; place "
                "lateral thrusters at z = 0 and vertical ones at y = 0, "
                "give the 5×n allocation matrix directly (matrix = [...]), or use a 6-DOF "
                "vehicle ([vehicle] kind = \"rigid6\")")
        B = M6 if n_dof == 6 else M6[list(ROWS5)]
        return cls(B, np.array([t.f_min for t in thrusters], dtype=float),
                   np.array([t.f_max for t in thrusters], dtype=float),
                   tuple(t.name for t in thrusters), tuple(thrusters))

    @classmethod
    def from_matrix(cls, B: Any, f_min: Sequence[float], f_max: Sequence[float],
                    names: Sequence[str] | None = None, n_dof: int = 5) -> ThrusterLayout:
        """From an ``n_dof``×n allocation matrix (rows surge, sway, heave, pitch, yaw; with
        roll before pitch for 6 DOFs)."""
        rows = ", ".join(r.split()[0] for r in ROW_NAMES.get(n_dof, ROW_NAMES[5]))
        if isinstance(B, (list, tuple)) and any(
                not isinstance(r, (list, tuple)) or len(r) != len(B[0]) for r in B):
            lens = [len(r) if isinstance(r, (list, tuple)) else "not a list" for r in B]
            raise ThrusterError(f"matrix: {n_dof} rows of the same length (one column per "
                                f"thruster) are needed; the rows have {lens} values")
        B = np.asarray(B, dtype=float)
        if B.ndim != 2 or B.shape[0] != n_dof or B.shape[1] < 1 or not np.all(np.isfinite(B)):
            raise ThrusterError(f"matrix: a {n_dof}×n array of finite numbers (rows {rows}; one "
                                f"per DOF of the vehicle) is needed, got shape {B.shape}")
        n = B.shape[1]
        lo, hi = np.asarray(f_min, dtype=float), np.asarray(f_max, dtype=float)
        if lo.shape != (n,) or hi.shape != (n,):
            raise ThrusterError(f"f_min and f_max: {n} values each (one per column of matrix)")
        names = tuple(names) if names is not None else tuple(f"T{j + 1}" for j in range(n))
        dup = first_duplicate(names)
        if dup is not None:
            raise ThrusterError(f"names: {dup[1]!r} is given twice; each thruster (column of "
                                "matrix) needs a name of its own")
        for j in range(n):
            _check_limits(j, names[j], lo[j], hi[j])
        return cls(B, lo, hi, names)

    def failed(self, which: Sequence[int]) -> ThrusterLayout:
        """The layout with thrusters ``which`` dead (limits [0, 0])."""
        lo, hi = self.f_min.copy(), self.f_max.copy()
        lo[list(which)] = 0.0
        hi[list(which)] = 0.0
        return dataclasses.replace(self, f_min=lo, f_max=hi)

    def rank(self) -> int:
        """Rank of B over the thrusters that can push (limits not both zero)."""
        live = ~((self.f_min == 0) & (self.f_max == 0))
        return int(np.linalg.matrix_rank(self.B[:, live])) if live.any() else 0


MAX_THRUST = 1e7
"""The largest thrust magnitude accepted [N] (ten times the largest ship thrusters): beyond it
the attainability programme loses its precision and reports λ* = ∞."""


def first_duplicate(names: Sequence[str]) -> tuple[int, str] | None:
    """(index, name) of the first name given a second time, or None: names identify thrusters
    (the failure table, ``thrusters.names``, faults), so a layout refuses duplicates."""
    seen: set[str] = set()
    for j, name in enumerate(names):
        if name in seen:
            return j, name
        seen.add(name)
    return None


def _check_limits(j: int, name: str, lo: float, hi: float) -> None:
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi \
            or max(abs(lo), abs(hi)) > MAX_THRUST:
        raise ThrusterError(f"thruster {j} ({name}): f_min = {lo!r}, f_max = {hi!r}; allowed "
                            f"finite limits with f_min ≤ f_max, |f| ≤ {MAX_THRUST:g} N")


def check_dynamics(time_constants: Sequence[float | None], names: Sequence[str]) -> None:
    """Thrust dynamics are modelled for every thruster or for none: a time constant on some
    thrusters only is refused, naming the first without one (layout files and ``[thrusters]``
    tables share this rule)."""
    given = [tc is not None and tc > 0 for tc in time_constants]
    if any(given) and not all(given):
        j = given.index(False)
        raise ThrusterError(f"thruster {j} ({names[j]}): time_constant is absent while "
                            f"{sum(given)} thruster(s) have one; give every thruster a time "
                            "constant (thrust dynamics), or none")


# ---------------------------------------------------------------------------------------------
# the thruster layer inside the closed loop (JAX)
# ---------------------------------------------------------------------------------------------
from ..blocks import option, param, pytree_block  # noqa: E402


@pytree_block
class ThrusterSystem:
    """The thrusters of a scenario (``[thrusters]``): allocation, per-thruster faults and
    optional first-order thrust dynamics. Arrays have one entry per thruster (n) unless noted.

    Allocation: the box-clipped command sat(τ_c) is allocated by
    :func:`ptauv.model.allocation.allocate` on the allocator's matrix and limits — the healthy
    ones, or, with ``fault_aware``, the faulted ones from ``detection_delay`` after each
    thruster's fault onset — giving f_cmd [N] and τ_alloc = B_alloc f_cmd, the body force the
    allocator commands. τ_alloc replaces sat(τ_c) in the auxiliary system, the observer and the
    metrics. The hull gets τ_act = B f_actual + d, with f_actual the faulted thrust.

    Faults, per thruster, active from ``onset`` and ramped over ``ramp`` [s]: a loss of
    effectiveness ``loss`` ∈ [0, 1] (1 = the thruster is dead), an additive ``bias`` [N], and
    ``stuck`` (1: the thrust stays at ``stuck_value`` [N] whatever the command).
    """

    B: Any = param(0.0, doc="allocation matrix, one row per DOF of the vehicle (surge, "
                   "sway, heave, (roll,) pitch, yaw) and one column per thruster [N or N·m "
                   "per N]")
    f_min: Any = param(0.0, units="N", doc="lowest thrust per thruster")
    f_max: Any = param(0.0, units="N", doc="highest thrust per thruster")
    priority: Any = param((1.0, 1.0, 1.0, 1.0, 1.0), gt=0, doc="DOF priorities Q of the "
                          "allocation's first stage (larger: that DOF's error weighs more)",
                          dof=True)
    weight: Any = param(1.0, gt=0, doc="thrust weights W of the second stage")
    time_constant: Any = param(0.0, units="s", ge=0, doc="first-order time constant "
                               "per thruster (0: instantaneous)")
    rate_limit: Any = param(0.0, units="N/s", ge=0, doc="thrust rate limit (0: none)")
    loss: Any = param(0.0, ge=0, le=1, doc="loss of effectiveness (1: dead)")
    bias: Any = param(0.0, units="N", doc="additive thrust bias")
    stuck: Any = param(0.0, ge=0, le=1, doc="1: stuck at stuck_value from the onset")
    stuck_value: Any = param(0.0, units="N", doc="thrust of a stuck thruster")
    onset: Any = param(0.0, units="s", ge=0, doc="fault onset per thruster")
    ramp: Any = param(0.0, units="s", ge=0, doc="fault ramp duration (0: a step)")
    detection_delay: Any = param(0.0, units="s", ge=0, doc="time from a fault's onset to the "
                                 "fault-aware allocator using it")
    fault_aware: bool = option(False, doc="allocate with the faulted effectiveness and limits "
                               "after the detection delay")
    dynamics: bool = option(False, doc="integrate first-order thrust dynamics (the time "
                            "constants are all > 0)")
    names: tuple = dataclasses.field(default=(), metadata={"static": True})

    ARRAYS = ("B", "f_min", "f_max", "weight", "time_constant", "rate_limit", "loss", "bias",
              "stuck", "stuck_value", "onset", "ramp")

    def _validate(self) -> None:
        from ..blocks import ParameterError

        for name in self.ARRAYS:  # per-thruster arrays: float64 leaves (one each)
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=np.float64))
        B = np.asarray(self.B)
        if B.ndim < 2 or B.shape[-2] not in (5, 6):
            raise ParameterError("thrusters.B", B.shape, "a 5×n or 6×n matrix (one row per DOF "
                                 "of the vehicle)")
        n = B.shape[-1]
        for name in self.ARRAYS[1:]:
            v = np.asarray(getattr(self, name))
            if v.shape[-1:] != (n,):
                raise ParameterError(f"thrusters.{name}", getattr(self, name),
                                     f"{n} values, one per thruster")
        if np.any(np.asarray(self.f_min) > np.asarray(self.f_max)):
            raise ParameterError("thrusters.f_min", self.f_min, "f_min ≤ f_max per thruster")
        tc = np.asarray(self.time_constant)
        if self.dynamics and np.any(tc <= 0):
            why = "give every thruster a time constant, or none"
            try:
                check_dynamics(list(np.atleast_1d(tc)), list(self.names) or
                               [f"T{j + 1}" for j in range(n)])
            except ThrusterError as exc:
                why = str(exc)
            raise ParameterError("thrusters.time_constant", self.time_constant,
                                 "> 0 for every thruster when thrust dynamics are modelled", why)
        if not self.dynamics and (np.any(tc > 0) or np.any(np.asarray(self.rate_limit) > 0)):
            raise ParameterError("thrusters.dynamics", False, "true when time constants or "
                                 "rate limits are given")

    @property
    def n(self) -> int:
        return int(np.shape(self.B)[-1])

    def level(self, t: Any) -> Any:
        """Fault activation in [0, 1] per thruster at time t [s]."""
        from .actuators import fault_level

        return fault_level(self.onset, self.ramp, t)

    def allocator_view(self, t: Any) -> tuple[Any, Any, Any]:
        """(B_alloc, lo, hi): what the allocator uses at time t — the healthy layout, or with
        ``fault_aware`` each thruster's faulted effectiveness (column scaled by 1 − loss) and,
        once stuck, its fixed thrust, from its onset + detection delay."""
        import jax.numpy as jnp

        B, lo, hi = jnp.asarray(self.B), jnp.asarray(self.f_min), jnp.asarray(self.f_max)
        if not self.fault_aware:
            return B, lo, hi
        known = t >= jnp.asarray(self.onset) + self.detection_delay
        eff = jnp.where(known, 1.0 - jnp.asarray(self.loss), 1.0)
        stuck = known & (jnp.asarray(self.stuck) > 0.5)
        dead = eff <= 0.0
        fixed = jnp.where(stuck, jnp.asarray(self.stuck_value), 0.0)
        lo = jnp.where(stuck | dead, fixed, lo)
        hi = jnp.where(stuck | dead, fixed, hi)
        return B * jnp.where(stuck, 1.0, eff)[None, :], lo, hi

    def command(self, tau_sat: Any, t: Any) -> tuple[Any, Any]:
        """(f_cmd [N], τ_alloc = B_alloc f_cmd [N, N·m]) for the clipped command."""
        import jax.numpy as jnp

        from .allocation import allocate

        B, lo, hi = self.allocator_view(t)
        a = allocate(B, tau_sat, lo, hi, jnp.asarray(self.priority), jnp.asarray(self.weight))
        return a.f, B @ a.f

    def actual(self, f: Any, t: Any) -> Any:
        """The thrust each thruster delivers for commanded (or, with dynamics, developed)
        thrust ``f`` [N] at time t: (1 − s·loss) f + s·bias, or the stuck value."""
        import jax.numpy as jnp

        s = self.level(t)
        healthy = (1.0 - s * jnp.asarray(self.loss)) * f + s * jnp.asarray(self.bias)
        stuck = (jnp.asarray(self.stuck) > 0.5) & (s > 0)
        return jnp.where(stuck, jnp.asarray(self.stuck_value), healthy)

    def rate(self, f_cmd: Any, f: Any) -> Any:
        """d f / dt of the developed thrust [N/s]: (f_cmd − f)/T, limited to ±rate_limit."""
        import jax.numpy as jnp

        r = (f_cmd - f) / jnp.asarray(self.time_constant)
        lim = jnp.asarray(self.rate_limit)
        return jnp.where(lim > 0, jnp.clip(r, -lim, lim), r)

    @classmethod
    def from_layout(cls, layout: ThrusterLayout, **kw: Any) -> ThrusterSystem:
        """From a :class:`ThrusterLayout` (time constants and rate limits from its thrusters;
        faults and weights from ``kw``)."""
        n = layout.n
        tc = np.array([t.time_constant or 0.0 for t in layout.thrusters] or [0.0] * n)
        rl = np.array([t.rate_limit or 0.0 for t in layout.thrusters] or [0.0] * n)
        z = np.zeros(n)
        base = dict(B=layout.B, f_min=layout.f_min, f_max=layout.f_max, weight=np.ones(n),
                    time_constant=tc, rate_limit=rl, loss=z, bias=z, stuck=z, stuck_value=z,
                    onset=z, ramp=z, dynamics=bool(np.any(tc > 0) or np.any(rl > 0)),
                    names=layout.names)
        base.update(kw)
        return cls(**base)
