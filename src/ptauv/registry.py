"""One registry per kind of block, keyed by the name used in scenario files.

Kinds: ``controller``, ``observer``, ``reference``, ``disturbance`` and ``aux`` (auxiliary
anti-saturation systems). Scenario loading, sweep grids and the CLI take their allowed values
from here, so a registered block is usable everywhere with no other change::

    from ptauv import Controller, register

    @register("controller", "my_pd")
    class MyPD(Controller):
        ...

Third-party blocks load from the entry-point group ``ptauv.blocks`` (each entry point names a
module to import; importing it registers its blocks) or from a ``plugins = [...]`` list in a
scenario or sweep file (module names, or paths of ``.py`` files relative to the file). Sweep
workers load the same plugins before they build any scenario.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T", bound=type)

KINDS: tuple[str, ...] = ("controller", "observer", "reference", "disturbance", "aux")
ENTRY_POINT_GROUP = "ptauv.blocks"


class RegistryError(ValueError):
    """An unknown block name, a clashing registration or a plugin that cannot be loaded."""


_REGISTRIES: dict[str, dict[str, type]] = {k: {} for k in KINDS}
_entry_points_loaded = False


def register(kind: str, name: str) -> Any:
    """Class decorator: register a block class under ``name`` for ``kind`` and set its
    ``kind`` class attribute (the name files use). Re-registering the same class (same module
    and qualified name, e.g. a plugin imported twice) replaces the entry; a different class under
    a taken name is refused."""
    if kind not in _REGISTRIES:
        raise RegistryError(f"unknown block kind '{kind}': one of {list(KINDS)}")

    def deco(cls: T) -> T:
        reg = _REGISTRIES[kind]
        old = reg.get(name)
        if old is not None and (old.__module__, old.__qualname__) != (cls.__module__,
                                                                        cls.__qualname__):
            same_file = (getattr(sys.modules.get(old.__module__), "__file__", None)
                         == getattr(sys.modules.get(cls.__module__), "__file__", "?"))
            if not (same_file and old.__qualname__ == cls.__qualname__):
                raise RegistryError(f"{kind} '{name}' is already registered by "
                                    f"{old.__module__}.{old.__qualname__}")
        cls.kind = name
        cls.block_kind = kind
        reg[name] = cls
        return cls

    return deco


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except Exception as exc:  # noqa: BLE001  (a broken plugin must not break ptauv)
            raise RegistryError(f"entry point '{ep.name}' of group {ENTRY_POINT_GROUP} "
                                f"({ep.value}) failed to load: {exc}") from exc


def names(kind: str) -> tuple[str, ...]:
    """Registered names of ``kind``, in registration order."""
    _load_entry_points()
    return tuple(_REGISTRIES[kind])


def get(kind: str, name: str) -> type:
    """The block class registered as ``name``; a clear error listing the names otherwise."""
    _load_entry_points()
    try:
        return _REGISTRIES[kind][name]
    except KeyError:
        raise RegistryError(f"unknown {kind} '{name}': registered {kind}s are "
                            f"{', '.join(_REGISTRIES[kind])}") from None


def items(kind: str) -> Iterable[tuple[str, type]]:
    _load_entry_points()
    return tuple(_REGISTRIES[kind].items())


def load_plugins(plugins: Iterable[str], where: Path | None = None) -> list[str]:
    """Import plugin modules (dotted names, or ``.py`` paths relative to ``where``) so that
    they register their blocks; returns the resolved specs (absolute paths for files), which
    a sweep passes to its workers. A file already imported (e.g. a test module) is not imported
    again."""
    resolved = []
    for spec in plugins:
        if spec.endswith(".py") or "/" in spec or "\\" in spec:
            path = Path(spec)
            if not path.is_absolute() and where is not None:
                path = where / path
            path = path.resolve()
            if not path.is_file():
                raise RegistryError(f"plugins: no plugin file '{spec}' (looked for {path})")
            resolved.append(str(path))
            if any(getattr(m, "__file__", None) and Path(m.__file__).resolve() == path
                   for m in list(sys.modules.values())):
                continue
            mod_name = f"ptauv_plugin_{abs(hash(str(path))):x}"
            loader_spec = importlib.util.spec_from_file_location(mod_name, path)
            if loader_spec is None or loader_spec.loader is None:
                raise RegistryError(f"plugins: cannot import '{path}'")
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[mod_name] = module
            try:
                loader_spec.loader.exec_module(module)
            except Exception as exc:
                del sys.modules[mod_name]
                raise RegistryError(f"plugins: importing '{path}' failed: "
                                    f"{type(exc).__name__}: {exc}") from exc
        else:
            resolved.append(spec)
            try:
                importlib.import_module(spec)
            except ImportError as exc:
                raise RegistryError(f"plugins: cannot import module '{spec}': {exc}") from exc
    return resolved
