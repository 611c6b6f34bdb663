"""The shipped presets as files: names, texts and a one-line summary read from the TOML alone.

Light on purpose (standard library only): ``ptauv scenarios`` lists the presets without importing
JAX. :func:`summary` resolves ``base`` chains between presets for the few keys it reports and
returns ``None`` whenever a value would need the full loader's rules (a base that is a file, a
controller kind not shipped with ptauv whose ``aux`` is not given, no ``description``); the
caller then loads the preset (:func:`ptauv.scenario.load_scenario`). A test checks every shipped
preset's summary against the full load.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from typing import Any

DEFAULT_AUX = {"smc": "paper", "backstepping": "paper", "pd": "none", "pid": "none",
               "linear": "none", "bl_smc": "none", "nftsmc": "none", "stsmc": "none",
               "none": "none"}
"""The default ``aux`` of each shipped controller kind (a test checks it against the
registry)."""


def preset_names() -> list[str]:
    """Names of the presets shipped with ptauv."""
    files = resources.files("ptauv") / "presets"
    return sorted(p.name[:-5] for p in files.iterdir() if p.name.endswith(".toml"))


def preset_path(name: str) -> Any:
    """The resource of preset ``name`` (it may not exist)."""
    return resources.files("ptauv") / "presets" / f"{name}.toml"


def summary(name: str, _depth: int = 0) -> dict[str, str] | None:
    """``{"controller", "observer", "aux", "description"}`` of preset ``name`` from its TOML
    (following ``base`` presets), or ``None`` when only the full loader can tell."""
    path = preset_path(name)
    if _depth > 16 or not path.is_file():
        return None
    try:
        d = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError:
        return None
    ctrl, obs = d.get("controller", {}), d.get("observer", {})
    if not isinstance(ctrl, dict) or not isinstance(obs, dict) or "description" not in d:
        return None
    base = d.get("base")
    if base is not None:
        parent = summary(base, _depth + 1) if isinstance(base, str) else None
        if parent is None:
            return None
    else:
        parent = {"controller": "smc", "observer": "paper", "aux": "paper"}  # Scenario()'s
    kind = ctrl.get("kind", parent["controller"])
    if "aux" in ctrl:
        aux = ctrl["aux"]
    elif kind == parent["controller"]:
        aux = parent["aux"]
    elif kind in DEFAULT_AUX:
        aux = DEFAULT_AUX[kind]
    else:
        return None  # another kind's default aux: the registry knows it
    out = {"controller": kind, "observer": obs.get("kind", parent["observer"]), "aux": aux,
           "description": d["description"]}
    return out if all(isinstance(v, str) for v in out.values()) else None
