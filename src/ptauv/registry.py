"""One registry per kind of block, keyed by the name used in scenario files.

Kinds: ``controller``, ``observer``, ``aux`` (auxiliary anti-saturation systems), ``sensor``
(measurement channels), ``reference`` and ``disturbance``. Scenario loading, sweep grids, the
tuner and the CLI take their allowed values from here, so a registered block is usable everywhere
with no other change::

    import ptauv
    from ptauv.blocks import param, pytree_block

    @ptauv.register("controller", "my_pd")   # outermost: it checks the finished block class
    @pytree_block
    class MyPD(ptauv.Controller):
        kp: Any = param((4.0,) * 5, units="1/s²", ge=0, tune=True)
        ...

**Where blocks come from.** The built-in blocks are found, not listed: on the first look-up of a
kind, every module of that kind's package (:data:`BUILTIN`, e.g. ``ptauv/control/controllers/``)
is imported, so a new in-tree controller is one new file there (no ``__init__`` to edit).
Third-party blocks load from the entry-point group ``ptauv.blocks`` (each entry point names a
module to import; installing the package was the user's consent) or from plugin files and
modules named by an input file (``plugins = [...]``), which are imported only with the user's
explicit consent (:func:`allow_plugins`; ``--allow-plugins`` / ``--plugin PATH`` on the command
line): a file received from someone else runs no code when it is shown or run.
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import importlib
import importlib.metadata
import importlib.util
import pkgutil
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T", bound=type)

KINDS: tuple[str, ...] = ("vehicle", "controller", "observer", "aux", "sensor", "reference",
                          "disturbance")
ENTRY_POINT_GROUP = "ptauv.blocks"

BUILTIN: dict[str, tuple[str, ...]] = {
    "vehicle": ("ptauv.model.params", "ptauv.model.rigid_body"),
    "controller": ("ptauv.control.controllers",),
    "observer": ("ptauv.control.observers",),
    "aux": ("ptauv.control.auxiliary",),
    "sensor": ("ptauv.model.sensor_channels",),
    "reference": ("ptauv.model.references",),
    "disturbance": ("ptauv.model.disturbances",),
}
"""Where each kind's built-in blocks live: a package (every module in it is imported) or a
module."""

BASES: dict[str, tuple[str, str]] = {
    "vehicle": ("ptauv.model.vehicle", "Vehicle"),
    "controller": ("ptauv.control.base", "Controller"),
    "observer": ("ptauv.control.base", "Observer"),
    "aux": ("ptauv.control.base", "AuxSystem"),
    "sensor": ("ptauv.model.sensors", "SensorChannel"),
    "reference": ("ptauv.model.references", "Reference"),
    "disturbance": ("ptauv.model.disturbances", "Disturbance"),
}
"""The base class a block of each kind must derive from (module, name)."""


class RegistryError(ValueError):
    """An unknown block name, a refused or clashing registration, or a plugin that cannot be
    loaded."""


_REGISTRIES: dict[str, dict[str, type]] = {k: {} for k in KINDS}
_discovered: set[str] = set()
_entry_points_loaded = False


def _base(kind: str) -> type:
    module, name = BASES[kind]
    return getattr(importlib.import_module(module), name)


def register(kind: str, name: str) -> Any:
    """Class decorator: register a block class under ``name`` for ``kind`` and set its ``kind``
    and ``block_kind`` class attributes (the name files use).

    The class must be a finished block (``@pytree_block`` applied below this decorator) derived
    from the kind's base class (:data:`BASES`); otherwise :class:`RegistryError` is raised and
    nothing is registered. Re-registering the same class (same module or file and qualified
    name, e.g. a plugin imported twice) replaces the entry; another class under a taken name is
    refused."""
    if kind not in _REGISTRIES:
        raise RegistryError(f"unknown block kind '{kind}': one of {list(KINDS)}")
    if not isinstance(name, str) or not name.isidentifier():
        raise RegistryError(f"register({kind!r}, {name!r}): a block name is an identifier "
                            "(letters, digits and _; it is what files write as `kind`)")

    def deco(cls: T) -> T:
        where = f"{getattr(cls, '__module__', '?')}.{getattr(cls, '__qualname__', cls)}"
        if not isinstance(cls, type):
            raise RegistryError(f"register({kind!r}, {name!r}) decorates a class, not {cls!r}")
        reg = _REGISTRIES[kind]
        old = reg.get(name)
        if old is not None and not _same_class(old, cls):
            raise RegistryError(f"{kind} '{name}' is already registered by "
                                f"{old.__module__}.{old.__qualname__}; nothing registered")
        base = _base(kind)
        if not issubclass(cls, base):
            raise RegistryError(f"{where}: a {kind} block derives from "
                                f"{base.__module__}.{base.__qualname__}; nothing registered")
        if not (getattr(cls, "_ptauv_block", False) and dataclasses.is_dataclass(cls)):
            raise RegistryError(f"{where} is not a block: apply @ptauv.blocks.pytree_block "
                                f"below @register({kind!r}, {name!r}) (the decorator nearest "
                                "the class runs first); nothing registered")
        cls.kind = name
        cls.block_kind = kind
        reg[name] = cls
        return cls

    return deco


def _same_class(old: type, new: type) -> bool:
    if (old.__module__, old.__qualname__) == (new.__module__, new.__qualname__):
        return True
    same_file = (getattr(sys.modules.get(old.__module__), "__file__", None)
                 == getattr(sys.modules.get(new.__module__), "__file__", "?"))
    return same_file and old.__qualname__ == new.__qualname__


def discover(kind: str) -> None:
    """Import the built-in modules of ``kind`` (:data:`BUILTIN`) once, and the installed
    ``ptauv.blocks`` entry points."""
    if kind not in _discovered:
        _discovered.add(kind)
        for spec in BUILTIN.get(kind, ()):
            mod = importlib.import_module(spec)
            for info in pkgutil.iter_modules(getattr(mod, "__path__", [])):
                if not info.name.startswith("_"):
                    importlib.import_module(f"{spec}.{info.name}")
    _load_entry_points()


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


def _check_kind(kind: str) -> None:
    if kind not in _REGISTRIES:
        raise RegistryError(f"unknown block kind '{kind}': one of {list(KINDS)}")


def names(kind: str) -> tuple[str, ...]:
    """Registered names of ``kind``, built-ins first (in file order), then plugins in
    registration order."""
    _check_kind(kind)
    discover(kind)
    return tuple(_REGISTRIES[kind])


def get(kind: str, name: str) -> type:
    """The block class registered as ``name``; a clear error listing the names otherwise."""
    _check_kind(kind)
    discover(kind)
    try:
        return _REGISTRIES[kind][name]
    except (KeyError, TypeError):
        raise RegistryError(f"unknown {kind} {name!r}: registered {kind}s are "
                            f"{', '.join(_REGISTRIES[kind])}") from None


def create(kind: str, name: str, **values: Any) -> Any:
    """An instance of the block registered as ``name`` (its defaults, or ``values``)."""
    return get(kind, name)(**values)


def default(kind: str, name: str) -> Any:
    """A ``default_factory`` building the registered block ``name`` with its defaults (how a
    core aggregate names its default blocks without importing them)."""
    return lambda: create(kind, name)


def items(kind: str) -> tuple[tuple[str, type], ...]:
    """(name, class) of every registered block of ``kind``."""
    _check_kind(kind)
    discover(kind)
    return tuple(_REGISTRIES[kind].items())


def implementable_observers() -> tuple[str, ...]:
    """The registered observers that are not oracles (plugins included), for messages."""
    return tuple(n for n, cls in items("observer") if not cls.oracle)


# ---------------------------------------------------------------------------------------------
# plugins named by input files: loaded only with the user's consent
# ---------------------------------------------------------------------------------------------
class PluginRefused(RegistryError):
    """An input file names a plugin the user has not allowed (the message says how to)."""


@dataclasses.dataclass(frozen=True)
class Consent:
    """Which plugins named by input files may be imported: ``all`` of them (``--allow-plugins``),
    or the listed files (absolute paths, ``--plugin PATH``) and module names."""

    all: bool = False
    names: frozenset[str] = frozenset()

    def allows(self, spec: str) -> bool:
        return self.all or spec in self.names


_CONSENT: contextvars.ContextVar[Consent] = contextvars.ContextVar(
    "ptauv_plugin_consent", default=Consent())  # noqa: B039  (Consent is frozen)
_LOADED: dict[str, str] = {}
"""Plugin files imported by this process → their SHA-256 (for provenance and workers)."""


def _resolve_name(spec: str, where: Path | None) -> str:
    return str((Path(spec) if Path(spec).is_absolute() or where is None else where / spec)
               .resolve()) if is_file_spec(spec) else spec


@contextlib.contextmanager
def allow_plugins(allow: bool | Iterable[str] = True, where: Path | None = None
                  ) -> Iterator[None]:
    """Consent, for the ``with`` block, to importing plugins named by input files: ``True``
    (all of them), or the given ``.py`` files (relative to ``where``, default the current
    directory) and module names, added to any consent already given. ``False``: no change.
    Installed packages' ``ptauv.blocks`` entry points need no consent (installing them was it);
    a plugin already imported runs nothing and needs none either."""
    if allow is False or allow is None:
        yield
        return
    cur = _CONSENT.get()
    if allow is True:
        new = Consent(True, cur.names)
    else:
        new = Consent(cur.all, cur.names | {_resolve_name(str(s), where or Path.cwd())
                                            for s in allow})
    token = _CONSENT.set(new)
    try:
        yield
    finally:
        _CONSENT.reset(token)


def is_file_spec(spec: str) -> bool:
    """Whether a plugin spec names a ``.py`` file (else a module)."""
    return spec.endswith(".py") or "/" in spec or "\\" in spec


def plugin_hashes() -> dict[str, str]:
    """SHA-256 of every plugin file this process imported (absolute path → hex digest)."""
    return dict(_LOADED)


def file_hash(path: str | Path) -> str:
    """SHA-256 (hex) of a file."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _refuse(names: list[str]) -> PluginRefused:
    shown = ", ".join(names)
    return PluginRefused(f"plugins: the input names plugins that run code when they are loaded "
                         f"({shown}); ptauv imports them only with your consent: pass "
                         "--allow-plugins (every plugin the input files name) or --plugin PATH "
                         "for each (from Python: allow_plugins=True, or the list of paths); "
                         "installed packages' ptauv.blocks entry points need no consent")


def load_plugins(plugins: Iterable[str], where: Path | None = None,
                 expected: dict[str, str] | None = None) -> list[str]:
    """Import plugin modules (dotted names, or ``.py`` paths relative to ``where``) so that
    they register their blocks; returns the resolved specs (absolute paths for files), which
    a sweep passes to its workers.

    A plugin not already imported is imported only with consent (:func:`allow_plugins`),
    otherwise :class:`PluginRefused` names every such plugin and how to allow it. ``expected``:
    path → SHA-256 the file must still have (workers check what the client consented to). A
    plugin that fails — a missing file, a bad name, an exception or ``sys.exit`` while it
    imports — is a :class:`RegistryError` naming it."""
    resolved, todo = [], []
    for spec in plugins:
        if not isinstance(spec, str) or not spec.strip():
            raise RegistryError(f"plugins: {spec!r} is neither a .py file nor a module name")
        if is_file_spec(spec):
            path = Path(_resolve_name(spec, where))
            if not path.is_file():
                raise RegistryError(f"plugins: no plugin file '{spec}' (looked for {path})")
            resolved.append(str(path))
            if not any(getattr(m, "__file__", None) and Path(m.__file__).resolve() == path
                       for m in list(sys.modules.values())):
                todo.append(str(path))
        else:
            if not all(part.isidentifier() for part in spec.split(".")):
                raise RegistryError(f"plugins: {spec!r} is neither a .py file nor a module "
                                    "name (dotted identifiers)")
            resolved.append(spec)
            if spec not in sys.modules:
                todo.append(spec)
    consent = _CONSENT.get()
    refused = [s for s in todo if not consent.allows(s)]
    if refused:
        raise _refuse(refused)
    for spec in todo:
        _import_plugin(spec, expected)
    return resolved


def _import_plugin(spec: str, expected: dict[str, str] | None) -> None:
    if not is_file_spec(spec):
        try:
            importlib.import_module(spec)
        except KeyboardInterrupt:
            raise
        except ImportError as exc:
            raise RegistryError(f"plugins: cannot import module '{spec}': {exc}") from None
        except BaseException as exc:  # noqa: BLE001  (SystemExit too: a plugin cannot exit ptauv)
            raise RegistryError(f"plugins: importing module '{spec}' failed: "
                                f"{type(exc).__name__}: {exc}") from None
        return
    path = Path(spec)
    digest = file_hash(path)
    if expected is not None and expected.get(spec) != digest:
        raise RegistryError(f"plugins: '{path}' is not the file the user allowed (its SHA-256 "
                            f"is {digest[:16]}…, expected {str(expected.get(spec))[:16]}…): "
                            "it changed since the job was loaded")
    mod_name = f"ptauv_plugin_{abs(hash(spec)):x}"
    loader_spec = importlib.util.spec_from_file_location(mod_name, path)
    if loader_spec is None or loader_spec.loader is None:
        raise RegistryError(f"plugins: cannot import '{path}'")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[mod_name] = module
    try:
        loader_spec.loader.exec_module(module)
    except KeyboardInterrupt:
        del sys.modules[mod_name]
        raise
    except BaseException as exc:  # noqa: BLE001  (SystemExit too: a plugin cannot exit ptauv)
        del sys.modules[mod_name]
        raise RegistryError(f"plugins: importing '{path}' failed: "
                            f"{type(exc).__name__}: {exc}") from None
    _LOADED[spec] = digest


def with_consent(fn: Any) -> Any:
    """Decorator: the function takes a keyword ``allow_plugins`` (see :func:`allow_plugins`)
    and runs under that consent (the study files' loaders)."""
    import functools

    @functools.wraps(fn)
    def wrapper(*args: Any, allow_plugins: bool | Iterable[str] = False, **kw: Any) -> Any:
        with _allow(allow_plugins):
            return fn(*args, **kw)

    wrapper.__doc__ = (fn.__doc__ or "") + (
        "\n\n    ``allow_plugins``: consent to importing the plugins the file names (``True``, or "
        "the\n    allowed paths); without it they are refused (:func:`ptauv.registry."
        "allow_plugins`).")
    return wrapper


_allow = allow_plugins
