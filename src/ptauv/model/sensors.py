"""Measurements (``[sensors]``): what the controller and the observer see instead of the state.

A :class:`SensorSet` is the set of registered measurement channels (registry kind ``sensor``,
one module each in ``ptauv/model/sensor_channels/``) and a noise seed. A channel measures some
components of the vehicle's measurement vector (η then ν over ground: [x, y, z, θ, ψ, u, v, w,
q, r] for the paper's 5-DOF vehicle (:data:`ptauv.frames.MEASUREMENT_NAMES`), [x, y, z, φ, θ, ψ,
u, v, w, p, q, r] for a 6-DOF one) at a rate [Hz], with Gaussian white noise (σ per
component) and a constant bias. Sample j of a channel is taken at the first integration step k
with k ≥ j·n_c (n_c = the channel's period in whole steps, at least 1): the true value at that
step plus bias plus σ·w, w ~ N(0, I) drawn from ``fold_in(fold_in(key(seed), channel.key), j)``,
and held until the next sample. A component no enabled channel measures is seen exactly, at
every step. The metrics use the true state.

The default set (``SensorSet()``: every registered channel with its defaults) is the one the
issue proposes for a small AUV: acoustic (USBL/LBL) position 1 Hz, σ = 0.3 m; pressure depth
10 Hz, σ = 0.02 m; AHRS attitude 100 Hz, σ = 0.2°; DVL velocity 5 Hz, σ = 0.01 m/s; gyro 100 Hz,
σ = 0.1 °/s; no bias. On a 6-DOF vehicle two more channels measure roll φ (AHRS, 100 Hz,
σ = 0.2°) and roll rate p (gyro, 100 Hz, σ = 0.1 °/s); the 5-DOF vehicle has neither component
and ignores them. These are representative orders of magnitude for such sensors (USBL fixes
of decimetres to a metre, centimetre-level pressure depth, AHRS attitude of a few tenths of a
degree, DVL velocity of millimetres to a centimetre per second, MEMS gyro noise of a tenth of a
degree per second), not a particular product's datasheet.

In files the channels' fields are flat keys ``CHANNEL_FIELD`` (``position_rate``,
``attitude_sigma``, …) beside ``seed``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from ..blocks import Option, Param, ParameterError, option, param, pytree_block, spec_of, to_plain
from ..frames import BODY6_NAMES, DOF6_NAMES, MEASUREMENT_NAMES


@dataclasses.dataclass(frozen=True)
class SensorChannel:
    """Base class of measurement channels (registry kind ``sensor``).

    Class attributes: ``measures`` (the components it measures, names from the 6-DOF
    measurement vector [x, y, z, φ, θ, ψ, u, v, w, p, q, r], contiguous and in that order) and
    ``key`` (its index in the noise key, unique among channels: the built-ins use 0–4, and 64,
    65 for roll and roll rate; a plugin takes another). Fields: ``rate`` [Hz], ``sigma`` and
    ``bias`` (one value per measured component; a scalar for one component) and ``enabled``.
    Enabled channels must measure disjoint components."""

    kind: ClassVar[str]
    measures: ClassVar[tuple[str, ...]]
    key: ClassVar[int]
    enabled: bool = option(True, doc="the channel measures (false: its components are seen "
                           "exactly)")

    @classmethod
    def span(cls, names: tuple[str, ...] = MEASUREMENT_NAMES) -> tuple[int, int] | None:
        """(first, one past the last) index of its components in the measurement vector
        ``names`` (the vehicle's: η then ν), or None when the vehicle has not all of them (a roll
        channel on the 5-DOF vehicle)."""
        if not all(n in names for n in cls.measures):
            return None
        idx = [names.index(n) for n in cls.measures]
        return idx[0], idx[-1] + 1

    def to_dict(self) -> dict[str, Any]:
        return to_plain(self)


def _channels() -> tuple[Any, ...]:
    from .. import registry

    classes = sorted((cls for _, cls in registry.items("sensor")), key=lambda c: c.key)
    return tuple(cls() for cls in classes)


def _check_channels(channels: tuple[Any, ...]) -> None:
    keys = [type(c).key for c in channels]
    if len(set(keys)) != len(keys):
        raise ParameterError("sensors", [type(c).kind for c in channels], "channels with "
                             "distinct noise keys (SensorChannel.key)")
    owner: dict[str, str] = {}
    for c in channels:
        cls = type(c)
        full = DOF6_NAMES + BODY6_NAMES
        a, b = cls.span(full)
        if list(cls.measures) != list(full[a:b]):
            raise ParameterError(f"sensors ({cls.kind})", list(cls.measures), "contiguous "
                                 f"components of {list(full)} in that order")
        if not c.enabled:
            continue
        for n in cls.measures:
            if n in owner:
                raise ParameterError(f"sensors.{cls.kind}_enabled", True, f"false while "
                                     f"channel {owner[n]} measures {n}",
                                     "two enabled channels cannot measure the same component")
            owner[n] = cls.kind


@pytree_block
class SensorSet:
    """The measurement channels (every registered one, ordered by key) and the noise seed (see
    the module docstring)."""

    channels: tuple[Any, ...] = dataclasses.field(default_factory=_channels,
                                                  metadata={"ptauv_blocks": True})
    seed: Any = param(0.0, ge=0, lt=2**32, integer=True, doc="noise key; sweeps derive it "
                      "from [seed, sample]")

    def _validate(self) -> None:
        _check_channels(self.channels)

    def _enabled(self, names: tuple[str, ...]) -> list[tuple[int, Any, tuple[int, int]]]:
        """(key, channel, span) of the enabled channels the vehicle has (``names``)."""
        out = []
        for c in self.channels:
            span = type(c).span(names)
            if c.enabled and span is not None:
                out.append((type(c).key, c, span))
        return out

    def _per_component(self, name: str, names: tuple[str, ...]) -> Array:
        out = jnp.zeros(len(names))
        for _, c, (a, b) in self._enabled(names):
            out = out.at[a:b].set(jnp.atleast_1d(jnp.asarray(getattr(c, name))))
        return out

    def sigma(self, names: tuple[str, ...] = MEASUREMENT_NAMES) -> Array:
        """σ of the measured components ``names`` (the vehicle's η then ν; 0: seen exactly)."""
        return self._per_component("sigma", names)

    def bias(self, names: tuple[str, ...] = MEASUREMENT_NAMES) -> Array:
        """The bias of the measured components (0 where none is measured)."""
        return self._per_component("bias", names)

    def sigma_eta(self, names: tuple[str, ...] = MEASUREMENT_NAMES) -> Array:
        """σ of the measured η components (for the settling tolerance)."""
        return self.sigma(names)[: len(names) // 2]

    def sample(self, held: Array, true: Array, k: Array, dt: float,
               names: tuple[str, ...] = MEASUREMENT_NAMES) -> Array:
        """The measurement vector at step k: channels due at k re-sampled from ``true`` (the
        vehicle's η then ν, components ``names``; + bias + noise), the others held; components
        no enabled channel measures are ``true``."""
        key = jax.random.key(jnp.asarray(self.seed).astype(jnp.uint32))
        sig, bias = self.sigma(names), self.bias(names)
        out = true
        for c_key, c, (a, b) in self._enabled(names):
            n = jnp.maximum(jnp.round(1.0 / (jnp.asarray(c.rate) * dt)), 1.0).astype(int)
            due = (k % n) == 0
            w = jax.random.normal(jax.random.fold_in(jax.random.fold_in(key, c_key), k // n),
                                  (b - a,), dtype=true.dtype)
            new = true[a:b] + bias[a:b] + sig[a:b] * w
            out = out.at[a:b].set(jnp.where(due, new, held[a:b]))
        return out

    # -- the flat file table ------------------------------------------------------------------
    @classmethod
    def file_fields(cls) -> list[tuple[str, Param | Option]]:
        """The ``[sensors]`` keys: ``CHANNEL_FIELD`` for every registered channel, and
        ``seed``."""
        out: list[tuple[str, Param | Option]] = []
        for c in _channels():
            for f in dataclasses.fields(c):
                spec = spec_of(f)
                if spec is not None:
                    name = f"{type(c).kind}_{f.name}"
                    out.append((name, dataclasses.replace(spec, name=name)))
        out.append(("seed", spec_of(next(f for f in dataclasses.fields(cls)
                                         if f.name == "seed"))))
        return out

    @classmethod
    def from_file(cls, values: dict[str, Any]) -> SensorSet:
        """The set of a validated ``[sensors]`` table (absent keys: the channels' defaults)."""
        channels = []
        for c in _channels():
            keys = {f"{type(c).kind}_{f.name}": f.name for f in dataclasses.fields(c)
                    if spec_of(f) is not None}  # exact keys: "roll_" also begins "roll_rate_…"
            mine = {keys[k]: v for k, v in values.items() if k in keys}
            channels.append(type(c)(**mine))
        return cls(channels=tuple(channels), seed=values.get("seed", 0.0))

    def to_file(self) -> dict[str, Any]:
        """The flat ``[sensors]`` table of this set."""
        out: dict[str, Any] = {}
        for c in self.channels:
            for k, v in to_plain(c).items():
                if k != "kind":
                    out[f"{type(c).kind}_{k}"] = v
        out["seed"] = int(to_plain(self.seed))
        return out

    def to_dict(self) -> dict[str, Any]:
        return self.to_file()


def default_sigma() -> dict[str, Any]:
    """``CHANNEL_sigma`` → the default σ of every registered channel (NumPy)."""
    return {f"{type(c).kind}_sigma": np.asarray(c.sigma).tolist() for c in _channels()}
