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


def _warm(cores: set[int]) -> None:
    """A helper's start (its pool's initializer): every core the command could use (not the
    one it pins itself to later), and the imports and matplotlib's first mathtext parse done
    before work arrives."""
    import atexit
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the command's to handle
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, cores)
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


def _imported(name: str) -> bool:
    """Whether module ``name`` is imported in this process (asked of a helper by the tests)."""
    import sys

    return name in sys.modules


def _resolve(module: str, qualname: str) -> Any:
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def _invoke(module: str, qualname: str, args: tuple, kwargs: dict) -> Any:
    """In a helper: the undecorated function ``module.qualname`` called with the arguments."""
    return _unwrapped(_resolve(module, qualname))(*args, **kwargs)


def _unwrapped(fn: Callable[..., Any]) -> Callable[..., Any]:
    return getattr(fn, "__wrapped__", fn)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while helpers are started: the disposition survives their ``exec``, so
    a Ctrl-C during their start-up (before :func:`_warm`) reaches the command only."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


class _Pool:
    """The helper processes of one :func:`background` block, and what was sent to them
    (kept with each future, so what a dead helper lost is run here instead)."""

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from .isolation import children

        # for the pool's whole life: its helpers import nothing from the working folder
        self._isolated = contextlib.ExitStack()
        self._isolated.enter_context(children())
        try:
            with _sigint_ignored():
                self._exec = ProcessPoolExecutor(max_workers=workers,
                                                 mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_warm, initargs=(_cores(),))
                # start every helper now (one is spawned per submit while none is idle), so
                # their imports overlap the command's
                for _ in range(workers):
                    self._exec.submit(os.getpid)
        except BaseException:
            self._isolated.close()
            raise
        self._futures: list[tuple[Any, Callable[..., Any], tuple, dict]] = []
        self.broken = False

    def submit(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
        try:
            found = _resolve(module, name) is fn if module else False
        except (ImportError, AttributeError):
            found = False
        if not found:  # (a lambda, a closure, a bound method: a helper cannot import it)
            raise TypeError(f"ptauv.background.call: {fn!r} is not a function a helper process "
                            "can import (module-level, or a class's plain function)")
        if not self.broken:
            from concurrent.futures.process import BrokenProcessPool

            try:
                future = self._exec.submit(_invoke, module, name, args, kwargs)
            except (BrokenProcessPool, RuntimeError):  # a helper died: the rest runs here
                self.broken = True
            else:
                self._futures.append((future, fn, args, kwargs))
                return
        _unwrapped(fn)(*args, **kwargs)

    def settle(self, cancel: bool = False) -> BaseException | None:
        """Wait for everything submitted (``cancel``: drop what has not started); a call a
        dead helper lost is run here. Returns the first error, after all have ended."""
        from concurrent.futures.process import BrokenProcessPool

        items, self._futures = self._futures, []
        if cancel:
            items = [it for it in items if not it[0].cancel()]
        first: BaseException | None = None
        for future, fn, args, kwargs in items:
            exc = future.exception()
            if isinstance(exc, BrokenProcessPool) and not cancel:
                self.broken = True
                try:
                    _unwrapped(fn)(*args, **kwargs)
                    exc = None
                except Exception as err:  # noqa: BLE001  (reported as the call's own error)
                    exc = err
            if exc is not None and first is None:
                first = exc
        return first

    def wait(self) -> None:
        """Wait for everything submitted; raise the first error (after all have ended)."""
        first = self.settle()
        if first is not None:
            raise first

    def close(self, cancel: bool = False) -> None:
        """End the helpers (after the calls running now; ``cancel``: the waiting ones are
        dropped)."""
        try:
            self._exec.shutdown(wait=True, cancel_futures=cancel)
        finally:
            self._isolated.close()


def _start(workers: int) -> _Pool | None:
    """A pool of ``workers`` helpers, or None where processes cannot be started here (no
    working semaphores, no ``/dev/shm``: the figures are then drawn in this process)."""
    try:
        return _Pool(workers)
    except (OSError, NotImplementedError, ImportError):
        return None


@contextlib.contextmanager
def background(workers: int) -> Iterator[None]:
    """Run the figure and file calls of the block in ``workers`` helper processes (0, or where
    no process can be started: in this process). Leaving the block waits for all of them; the
    first error of theirs is raised there, unless the block itself raised (its exception goes
    on; on Ctrl-C what has not started is dropped)."""
    pool = _start(workers) if workers > 0 else None
    if pool is None:
        yield
        return
    token = _POOL.set(pool)
    cancel = False
    try:
        yield
        pool.wait()
    except KeyboardInterrupt:
        cancel = True
        raise
    except BaseException:
        # what was submitted is still written (a diverged run's figures); what failed is said,
        # so that no file is silently missing
        report(pool.settle())
        raise
    finally:
        _POOL.reset(token)
        if cancel:
            pool.settle(cancel=True)
        pool.close(cancel)


def report(error: BaseException | None) -> None:
    """Say on standard error that a helper's call failed, where the command is already
    failing for another reason (its own error goes on; this one must not vanish)."""
    if error is not None:
        import sys

        print(f"error: a file could not be written by a helper process ({type(error).__name__}:"
              f" {error}); the command's outputs are incomplete", file=sys.stderr)


def settle(cancel: bool = False) -> None:
    """Wait for the calls sent to helper processes so far (``cancel``: what has not started is
    dropped; none outside :func:`background`), saying what failed (:func:`report`): for a
    command's error path, before its output directory's lock is released
    (``ptauv.outputs.output_dir``)."""
    pool = _POOL.get()
    if pool is not None:
        report(pool.settle(cancel=cancel))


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
        from . import ownership

        bound = sig.bind(*args, **kwargs)
        bound.apply_defaults()
        paths = written(bound.arguments["path"], bound.arguments["formats"])
        if bound.arguments["formats"]:
            ownership.pending(*paths)  # a kill while they are drawn leaves them ptauv's
        pool = _POOL.get()
        if pool is None:
            return fn(*args, **kwargs)
        pool.submit(wrapper, args, kwargs)
        return paths

    return wrapper  # type: ignore[return-value]
