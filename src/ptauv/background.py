"""Figures and result files written by helper processes while the command goes on.

Drawing a figure (text layout, Agg rasterisation) and formatting a result's CSV are
single-threaded work that holds the GIL; the ``ptauv`` command simulates on one pinned core
(:func:`ptauv.jax_config.pin_to_one_core`), so on a machine with two or more cores the other
core is idle meanwhile. Inside :func:`background`, the calls of a function decorated with
:func:`figure` (and of :func:`call`) are sent to a pool of *spawned* processes that import
only NumPy, pandas, xarray and matplotlib (no JAX): a figure call returns at once the paths it
will write, and :func:`wait` (or the end of the block) waits for every submitted call and
raises the first error. The processes are started when the block begins, so their imports
(about a second) overlap the command's own.

Outside such a block — the library's default, and the ``ptauv`` command with
``PTAUV_BACKGROUND=0`` — every call runs in the calling process, as before. The files are the
same bytes either way (tested): the arguments are pickled (NumPy arrays and xarray Datasets
exactly), and the drawing code is the same function.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import importlib
import inspect
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

ENV = "PTAUV_BACKGROUND"
"""Environment variable: the number of helper processes of the ``ptauv`` command (``0``: none,
everything in the command's process; unset: the command's own choice, where the process may use
two or more cores: one for ``ptauv run``, two for ``ptauv reproduce``)."""


_POOL: contextvars.ContextVar[_Pool | None] = contextvars.ContextVar("ptauv_background",
                                                                    default=None)


def written(path: Path | str, formats: Sequence[str]) -> list[Path]:
    """The files a figure saved as ``path`` in ``formats`` is written to (in that order)."""
    return [Path(path).with_suffix("." + ext) for ext in formats]


def workers_from_env(default: int) -> int:
    """The helper processes to start: ``PTAUV_BACKGROUND`` if set, else ``default`` — and none
    where this process may run on one core only (nothing would run beside it). Raises
    ``ValueError`` (naming the variable and the allowed values) for a value that is not a
    whole number ≥ 0."""
    raw = os.environ.get(ENV)
    n = default
    if raw is not None and raw.strip() != "":
        try:
            n = int(raw.strip())
        except ValueError:
            n = -1
        if n < 0 or n > 64:
            raise ValueError(f"{ENV} = {raw!r}: a whole number of helper processes from 0 to 64 "
                             "(0: draw figures and write files in the command's process)")
    if n and len(_cores()) < 2:
        return 0
    return n


def _cores() -> set[int]:
    try:
        return set(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # (not Linux)
        return set(range(os.cpu_count() or 1))


def _warm(cores: set[int]) -> int:
    """A helper's start: every core the command could use (not the one it pins itself to
    later), and the imports and matplotlib's first mathtext parse done before work arrives."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, cores)
    import atexit
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's to handle
    import netCDF4  # noqa: F401
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from . import dask_probe, result_io  # noqa: F401  (xarray, pandas; the figure modules,
    # light once matplotlib is in, come with the first figure)

    dask_probe.install()  # as the command: xarray's Dask checks without importing Dask's parts
    # at the pool's end, skip the interpreter's teardown of matplotlib, xarray and pandas
    # (~0.4 s the command would wait for): the helper has nothing left to flush
    atexit.register(os._exit, 0)

    fig = Figure(figsize=(1, 1))
    fig.text(0.5, 0.5, r"$\theta_e$ [rad]")
    FigureCanvasAgg(fig).draw()  # the fonts and the mathtext parser, built once
    return os.getpid()


def _resolve(module: str, qualname: str) -> Any:
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _invoke(module: str, qualname: str, args: tuple, kwargs: dict) -> Any:
    """In a helper: the undecorated function ``module.qualname`` called with the arguments."""
    fn = _resolve(module, qualname)
    return getattr(fn, "__wrapped__", fn)(*args, **kwargs)


class _Pool:
    """The helper processes of one :func:`background` block, and what was sent to them."""

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._exec = ProcessPoolExecutor(max_workers=workers,
                                         mp_context=multiprocessing.get_context("spawn"))
        cores = _cores()
        self._futures = [self._exec.submit(_warm, cores) for _ in range(workers)]

    def submit(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
        try:
            found = _resolve(module, name) is fn if module else False
        except (ImportError, AttributeError):
            found = False
        if not found:  # (a lambda, a closure, a bound method: a helper cannot import it)
            raise TypeError(f"ptauv.background.call: {fn!r} is not a function a helper process "
                            "can import (module-level, or a class's plain function)")
        self._futures.append(self._exec.submit(_invoke, module, name, args, kwargs))

    def wait(self) -> None:
        """Wait for everything submitted; raise the first error (after all have ended)."""
        futures, self._futures = self._futures, []
        first: BaseException | None = None
        for f in futures:
            exc = f.exception()
            if exc is not None and first is None:
                first = exc
        if first is not None:
            raise first

    def close(self, cancel: bool = False) -> None:
        """End the helpers (after the calls running now; ``cancel``: the waiting ones are
        dropped)."""
        self._exec.shutdown(wait=True, cancel_futures=cancel)


@contextlib.contextmanager
def background(workers: int) -> Iterator[None]:
    """Run the figure and file calls of the block in ``workers`` helper processes (0: in this
    process; nothing is started). Leaving the block waits for all of them; the first error
    of theirs is raised there, unless the block itself raised (its exception goes on)."""
    if workers <= 0:
        yield
        return
    pool = _Pool(workers)
    token = _POOL.set(pool)
    cancel = False
    try:
        yield
    except KeyboardInterrupt:
        cancel = True
        raise
    except BaseException:
        with contextlib.suppress(Exception):
            pool.wait()  # what was submitted is still written (a diverged run's figures)
        raise
    else:
        pool.wait()
    finally:
        _POOL.reset(token)
        pool.close(cancel)


def wait() -> None:
    """Wait for the calls sent to helper processes so far (none outside :func:`background`),
    raising the first error: call it before reading what they write (e.g. listing the output
    directory for ``provenance.json``)."""
    pool = _POOL.get()
    if pool is not None:
        pool.wait()


def call(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    """``fn(*args, **kwargs)`` in a helper process inside :func:`background`, else here and now.
    ``fn`` must be a module-level function (or a class's plain function, e.g. ``Path.write_text``)
    of a module that does not import JAX, else ``TypeError``; its return value is dropped."""
    pool = _POOL.get()
    if pool is None:
        fn(*args, **kwargs)
    else:
        pool.submit(fn, args, kwargs)


def figure(fn: F) -> F:
    """Decorate a figure function whose parameters include ``path`` and ``formats`` and which
    returns :func:`written` ``(path, formats)`` (through :func:`ptauv.plots.runs.save`): inside
    :func:`background` a call is drawn by a helper process and returns those paths at once."""
    sig = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        pool = _POOL.get()
        if pool is None:
            return fn(*args, **kwargs)
        bound = sig.bind(*args, **kwargs)
        bound.apply_defaults()
        paths = written(bound.arguments["path"], bound.arguments["formats"])
        pool.submit(wrapper, args, kwargs)
        return paths

    return wrapper  # type: ignore[return-value]
