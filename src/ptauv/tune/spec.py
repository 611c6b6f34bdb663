"""The tuning file (``ptauv tune``) and the gains it tunes: the study header, the scenarios
drawn by the sweep machinery, the cost weights; the tunable gains are the blocks' own
(:meth:`ptauv.control.base.Controller.gains`: parameters declared ``tune=True``, kept in their
declared range by construction), so a plugin controller's gains are tunable with no edit here.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError

from .. import registry
from ..control.base import Gain
from ..schema import Strict
from ..study import (
    BasedStudy,
    format_errors,
    gradient_precision_error,
    load_file_plugins,
    read_spec_file,
)
from ..sweep.spec import SweepError


class TuneError(SweepError):
    """An invalid tuning file, or a controller that cannot be tuned."""


class CostSection(Strict):
    """Weights of the cost (ITAE has weight 1)."""

    energy: float = Field(0.1, ge=0, allow_inf_nan=False, description="λ")
    saturation: float = Field(10.0, ge=0, allow_inf_nan=False, description="μ")
    chattering: float = Field(0.01, ge=0, allow_inf_nan=False, description="ν")
    saturation_width: float = Field(0.05, gt=0, le=1, allow_inf_nan=False,
                                    description="width w of the smooth saturation indicator")


class TuneFile(BasedStudy):
    """The validated content of a tuning file (``sample``: the sweep's ``[sample.*]`` tables)."""

    name: str = Field("tune", min_length=1, pattern=r"^[A-Za-z0-9_.\-]+$")
    train: int = Field(8, ge=1, le=4096, description="training scenarios (sweep samples "
                       "0 … train − 1)")
    held_out: int = Field(8, ge=1, le=4096, description="held-out scenarios (the next samples)")
    steps: int = Field(30, ge=1, le=10_000, description="Adam iterations")
    learning_rate: float = Field(0.05, gt=0, le=1, allow_inf_nan=False)
    tune: list[str] | None = Field(
        None, description="the gains to tune (default: all of the controller's and, with an "
        "implementable observer, the observer's as observer.NAME)")
    cost: CostSection = CostSection()
    sample: dict[str, Any] = {}


OBSERVER = "observer."
"""The prefix of an observer's gains in a tuning file (``observer.k1``)."""


def tunable(controller: Any, observer: Any) -> dict[str, Gain]:
    """Every gain ``ptauv tune`` can tune for this pair, by its name in tuning files: the
    controller's :meth:`~ptauv.control.base.Controller.gains`, then, with an implementable
    observer, its gains as ``observer.NAME`` (an oracle's gains have no effect)."""
    out = dict(type(controller).gains())
    if observer is not None and not observer.oracle:
        out.update({OBSERVER + n: g for n, g in type(observer).gains().items()})
    return out


def gains_of(controller: Any, names: tuple[str, ...], theta: Any,
             observer: Any = None) -> dict[str, Any]:
    """The block fields for parameters θ (the gains ``names`` in order, each taking its
    ``size`` entries): controller fields by name, observer fields as ``observer.NAME``."""
    gains = tunable(controller, observer)
    out: dict[str, Any] = {}
    i = 0
    for n in names:
        g = gains[n]
        th, i = theta[i:i + g.size], i + g.size
        if n.startswith(OBSERVER):
            out.update({OBSERVER + k: v for k, v in g.values(th, observer).items()})
        else:
            out.update(g.values(th, controller))
    return out


def theta0(controller: Any, names: tuple[str, ...], observer: Any = None) -> np.ndarray:
    """θ of the given blocks' current gains (the starting point)."""
    gains = tunable(controller, observer)
    return np.concatenate([gains[n].theta(observer if n.startswith(OBSERVER) else controller)
                           for n in names]) if names else np.zeros(0)


def split_fields(g: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(controller fields, observer fields) of :func:`gains_of`'s result."""
    ctrl = {k: v for k, v in g.items() if not k.startswith(OBSERVER)}
    obs = {k[len(OBSERVER):]: v for k, v in g.items() if k.startswith(OBSERVER)}
    return ctrl, obs


@dataclasses.dataclass(frozen=True)
class Tuning:
    """A loaded tuning file: its spec, the sweep that draws its scenarios, the gains tuned."""

    spec: TuneFile
    sweep: Any
    names: tuple[str, ...]
    source: str


@registry.with_consent
def tune_from_dict(raw: dict[str, Any], source: str = "<dict>",
                   where: Path | None = None) -> Tuning:
    """Validate a tuning mapping: the file, the sweep of its scenarios, the gains."""
    from ..sweep.sampling import sweep_from_dict

    load_file_plugins(raw, where, TuneError)
    try:
        spec = TuneFile.model_validate(raw)
    except ValidationError as exc:
        raise TuneError(format_errors(exc, source, "tuning file")) from None
    sweep_raw = {"base": spec.base, "plugins": spec.plugins, "seed": spec.seed,
                 "runs": spec.train + spec.held_out, "log_interval": spec.log_interval,
                 "sample": spec.sample, "name": spec.name}
    if spec.t_final is not None:
        sweep_raw["t_final"] = spec.t_final
    try:
        sweep = sweep_from_dict(sweep_raw, source, where)
    except SweepError as exc:
        raise TuneError(str(exc)) from None
    ctrl = sweep.base.scenario.controller
    obs = sweep.base.scenario.observer
    errors = []
    if (line := gradient_precision_error(sweep.base.config, "tuner")) is not None:
        errors.append(line)
    allowed = tuple(tunable(ctrl, obs))
    if not allowed:
        errors.append(f"  base: controller kind = {ctrl.kind!r} cannot be tuned: it declares no "
                      "tunable gain (tune=True on a parameter, docs/architecture.md)")
        names: tuple[str, ...] = ()
    else:
        names = tuple(spec.tune) if spec.tune is not None else allowed
        bad = [n for n in names if n not in allowed]
        if bad:
            why = (f" (the oracle observer {obs.kind!r} has no tunable gains: they have no "
                   "effect)" if obs.oracle and any(n.startswith(OBSERVER) for n in bad)
                   else "")
            errors.append(f"  tune = {list(spec.tune or [])}: {', '.join(bad)} not a gain of "
                          f"the {ctrl.kind} controller / {obs.kind} observer{why}; allowed: "
                          f"{', '.join(allowed)}")
        if not names:
            errors.append("  tune = []: nothing to tune")
        gains = tunable(ctrl, obs)
        for n in names:
            if n not in gains:
                continue
            owner = obs if n.startswith(OBSERVER) else ctrl
            try:
                gains[n].theta(owner)
            except (ValueError, ZeroDivisionError, OverflowError):
                field = n.removeprefix(OBSERVER)
                value = getattr(owner, field, None)
                shown = "" if value is None else f" = {np.asarray(value).tolist()!r}"
                errors.append(f"  base: {'observer' if owner is obs else 'controller'}.{field}"
                              f"{shown}: ptauv tune keeps {n} strictly inside "
                              f"{gains[n].interval} (its parametrisation cannot start at the "
                              f"boundary); start from a value inside, or leave {n} out of "
                              "`tune`")
    if sweep.base.scenario.thrusters is not None:
        errors.append("  base: scenarios with [thrusters] cannot be tuned yet (the allocator has "
                      "no reverse-mode derivative)")
    if errors:
        raise TuneError(f"invalid tuning file {source}:\n" + "\n".join(errors))
    return Tuning(spec, sweep, names, source)


@registry.with_consent
def load_tune(path: str | Path) -> Tuning:
    """Load and validate a tuning file (its ``base`` may be relative to it)."""
    path = Path(path)
    return tune_from_dict(read_spec_file(path, "tuning", TuneError), str(path), path.parent)
