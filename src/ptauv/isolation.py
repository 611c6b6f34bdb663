"""Processes ptauv starts import nothing from the working folder.

A scenario may come from a stranger: unpacking someone's archive and running ``ptauv run`` in
it must not execute a ``socket.py``, ``pickle.py``, ``signal.py`` or ``copyreg.py`` that came
with it. Python puts a potentially unsafe entry first on ``sys.path`` of every process started
as ``python -c`` or ``python -m`` (the working folder, ``''``), and multiprocessing's *spawn*
and *forkserver* starts do exactly that, then hand the child the **parent's** ``sys.path``
after start-up — so a working-folder entry the parent has (``python -m ptauv``, a notebook,
``PYTHONPATH=.``) would travel with it even under ``-P``.

Every process ptauv starts therefore goes through this module:

- :func:`children` — while it is active (ptauv enters it around its helper pools and its Dask
  ``LocalCluster``, for their whole life): ``PYTHONSAFEPATH=1`` in the environment the children
  inherit (Python ≥ 3.11 then adds no unsafe entry at their start, nor at their own children's),
  ``PYTHONPATH`` without empty entries, ``.`` or the working folder, ``-P`` on multiprocessing's
  spawn command line, and the ``sys.path`` multiprocessing hands to a spawned or forkserver
  child cleaned by :func:`child_path`. Outside it nothing is changed: importing ptauv as a
  library patches nothing.
- :func:`child_environ` and :data:`SAFE_FLAGS` — for a child started with :mod:`subprocess`
  (``ptauv worker``).

What is kept: every other entry of the parent's path, and the folder of the parent's own
``__main__`` script when Python itself put it first (``python my_study.py``: the user's own
script, which its children re-run as ``__mp_main__`` and may need). A plugin the user allowed is
imported by its path (:func:`ptauv.registry.load_plugins`), never through ``sys.path``, so it
needs no path entry. The decision and what it does not cover (the ``python -m`` parent itself,
which Python's own rule already exposes: ``python -P -m ptauv``) are in ``docs/errors.md``.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

SAFE_ENV = "PYTHONSAFEPATH"
"""Python's own switch (3.11+): no potentially unsafe path is prepended to ``sys.path``."""
SAFE_FLAGS = ("-P",)
"""The interpreter flag with the same effect, for a ``python -m …`` child."""

_LOCK = threading.Lock()
_DEPTH = 0
_SAVED: dict[str, Any] = {}


def _same(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.abspath(a) == os.path.abspath(b)


def _script_dir() -> str | None:
    """The folder of this process's ``__main__`` script when Python put it first on the path
    (``python FILE``), else None (``-c``, ``-m``, an interactive or embedded interpreter)."""
    main = sys.modules.get("__main__")
    if main is None or getattr(main, "__spec__", None) is not None:
        return None
    file = getattr(main, "__file__", None)
    return os.path.dirname(os.path.abspath(file)) if file else None


def unsafe(entry: str, cwd: str | None = None) -> bool:
    """Whether a path entry reaches the working folder ``cwd`` (default: this process's): the
    empty entry and ``.`` (which mean it), or any spelling of its absolute path."""
    if entry in ("", "."):
        return True
    try:
        return _same(entry, cwd if cwd is not None else os.getcwd())
    except OSError:  # (the working folder was removed)
        return False


def child_path(path: Sequence[str] | None = None, cwd: str | None = None) -> list[str]:
    """``path`` (default ``sys.path``) without the entries that reach the working folder
    (:func:`unsafe`), except the folder of this process's own ``__main__`` script."""
    keep = _script_dir()
    out = []
    for entry in sys.path if path is None else path:
        if unsafe(entry, cwd) and not (keep and entry and _same(entry, keep)):
            continue
        out.append(entry)
    return out


def _clean_pythonpath(value: str, cwd: str | None = None) -> str:
    return os.pathsep.join(e for e in value.split(os.pathsep) if not unsafe(e, cwd))


def child_environ(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment for a child process: ``base`` (default ``os.environ``) with
    ``PYTHONSAFEPATH=1`` and a ``PYTHONPATH`` that does not reach the working folder."""
    env = dict(os.environ if base is None else base)
    env[SAFE_ENV] = "1"
    if "PYTHONPATH" in env:
        cleaned = _clean_pythonpath(env["PYTHONPATH"])
        if cleaned:
            env["PYTHONPATH"] = cleaned
        else:
            del env["PYTHONPATH"]
    return env


def _patched_preparation(original: Any) -> Any:
    def get_preparation_data(name: str) -> dict[str, Any]:
        data = original(name)
        if "sys_path" in data:
            data["sys_path"] = child_path(data["sys_path"])
        return data

    get_preparation_data.__wrapped__ = original  # type: ignore[attr-defined]
    return get_preparation_data


def _patched_command_line(original: Any) -> Any:
    def get_command_line(**kwds: Any) -> list[str]:
        cmd = list(original(**kwds))
        if "-c" in cmd and "-P" not in cmd[1:cmd.index("-c")]:  # (not a frozen executable)
            cmd.insert(1, "-P")
        return cmd

    get_command_line.__wrapped__ = original  # type: ignore[attr-defined]
    return get_command_line


def active() -> bool:
    """Whether :func:`children` is in force in this process."""
    return _DEPTH > 0


@contextlib.contextmanager
def children() -> Iterator[None]:
    """While the block runs, every process this one starts imports nothing from the working
    folder (the module docstring's rules). Re-entrant and thread-safe; on leaving the last
    block, the environment and multiprocessing's functions are restored exactly."""
    global _DEPTH
    import multiprocessing.spawn as spawn

    with _LOCK:
        if _DEPTH == 0:
            _SAVED.clear()
            _SAVED["env"] = {k: os.environ.get(k) for k in (SAFE_ENV, "PYTHONPATH")}
            _SAVED["prep"] = spawn.get_preparation_data
            _SAVED["cmd"] = spawn.get_command_line
            new = child_environ()
            for k in (SAFE_ENV, "PYTHONPATH"):
                if k in new:
                    os.environ[k] = new[k]
                else:
                    os.environ.pop(k, None)
            spawn.get_preparation_data = _patched_preparation(_SAVED["prep"])
            spawn.get_command_line = _patched_command_line(_SAVED["cmd"])
        _DEPTH += 1
    try:
        yield
    finally:
        with _LOCK:
            _DEPTH -= 1
            if _DEPTH == 0:
                spawn.get_preparation_data = _SAVED["prep"]
                spawn.get_command_line = _SAVED["cmd"]
                for k, v in _SAVED["env"].items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
                _SAVED.clear()
