"""What every ``ptauv`` command shares: the Typer app, the consoles (no Rich markup: user text is
printed as written), the error guard (exit codes, ``docs/errors.md``) and common options."""

from __future__ import annotations

import contextlib
import os
import tempfile
import traceback
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

app = typer.Typer(help="Predefined-time fault-tolerant AUV trajectory tracking (ptauv).",
                  no_args_is_help=True, add_completion=False)
console = Console()
err_console = Console(stderr=True)
_STATE = {"debug": False}

OutOpt = Annotated[Path, typer.Option("--out", "-o", help="output directory")]
TFinalOpt = Annotated[float | None, typer.Option(
    "--t-final", help="override the horizon [s] (validated as simulation.t_final in the file)")]
AllowPluginsOpt = Annotated[bool, typer.Option(
    "--allow-plugins", help="import every plugin the input files name (plugins run code: "
    "without consent they are refused)")]
PluginOpt = Annotated[list[Path] | None, typer.Option(
    "--plugin", help="allow this plugin file, if the input files name it (repeatable)")]
OverwriteOpt = Annotated[bool, typer.Option(
    "--overwrite", help="replace ptauv's outputs already in --out (otherwise a non-empty --out "
    "is refused)")]


@app.callback()
def _main(debug: Annotated[bool, typer.Option(
        "--debug", help="re-raise internal errors with their traceback")] = False) -> None:
    """Predefined-time fault-tolerant AUV trajectory tracking (ptauv)."""
    _STATE["debug"] = debug
    from ..blas_kernels import pin_blas_kernels

    pin_blas_kernels()  # before NumPy loads OpenBLAS: the same kernels on every AVX2 CPU


def setup_jax(study: bool = False) -> None:
    """The command's JAX settings, before anything compiles: the fast compiler flags (``study``:
    the study commands', :data:`ptauv.jax_config.STUDY_LOOP_BYTES`) and the
    persistent compilation cache (``docs/api.md``), and xarray's lazy Dask probe
    (:mod:`ptauv.dask_probe`). Called on entering :func:`guard` (every
    command that computes), not by the app's callback, so ``ptauv COMMAND --help`` does not
    import JAX."""
    from .. import dask_probe
    from ..jax_config import enable_compilation_cache, use_fast_compile_flags

    use_fast_compile_flags(study)
    enable_compilation_cache()
    dask_probe.install()  # xarray's Dask-array check without importing dask.array (~1 s)


def say(text: str) -> None:
    """Print a status line exactly as written (no Rich markup: user strings may hold [...])."""
    console.print(text, markup=False, highlight=False, soft_wrap=True)


def fail(msg: str, code: int = 2) -> None:
    from rich.text import Text

    err_console.print(Text.assemble(("error:", "bold red"), " ", msg), highlight=False,
                      soft_wrap=True)
    raise typer.Exit(code=code)


def _anticipated() -> tuple[type[BaseException], ...]:
    from ..model.thrusters import ThrusterError
    from ..outputs import BudgetError, OutputError
    from ..registry import RegistryError
    from ..scenario import ScenarioError
    from ..sweep.spec import SweepError
    from ..toml_io import FileError

    return (ScenarioError, SweepError, OutputError, BudgetError, RegistryError, ThrusterError,
            FileError)  # FalsifyError, CompareError and TuneError are SweepErrors


@contextlib.contextmanager
def guard(out: Path | None, jax: bool = True, helpers: int = 0,
          study: bool = False) -> Iterator[None]:
    """Map anticipated input errors to exit 2 and anything unexpected to exit 3 (traceback
    saved), so no traceback reaches a user. Sets up JAX first (:func:`setup_jax`), unless
    ``jax=False`` (a command that computes nothing in JAX and must not pay its import).
    ``helpers``: start that many helper processes first (fewer or none as
    ``PTAUV_BACKGROUND`` says, :func:`ptauv.background.workers_from_env`), which draw the
    block's figures and write its result files while it computes; the block ends when they
    have finished, and an error of theirs is handled as the block's own. ``study``: the study
    commands' compiler flags (:func:`setup_jax`)."""
    try:
        from ..background import background, workers_from_env

        try:
            n = workers_from_env(helpers)  # (checks PTAUV_BACKGROUND for every command)
        except ValueError as exc:
            fail(str(exc))
        n = n if helpers else 0
        with background(n):
            if jax:
                setup_jax(study)
            yield
    except typer.Exit:
        raise
    except KeyboardInterrupt:
        err_console.print("interrupted")
        raise typer.Exit(code=130) from None
    except _anticipated() as exc:
        fail(str(exc))
    except Exception as exc:
        code, text = write_failure(exc, out) if isinstance(exc, OSError) else (None, "")
        if code is not None and not _STATE["debug"]:
            fail(text, code=code)
        if type(exc).__name__ == "KilledWorker" and not _STATE["debug"]:
            fail(f"the Dask workers kept dying while computing a chunk ({exc}); the chunks "
                 "finished so far are saved: rerun with --resume once the workers are healthy "
                 "(a worker's memory, `ptauv worker`'s log)", code=EXIT_WORKERS_LOST)
        if _STATE["debug"]:
            raise
        text = traceback.format_exc()
        log = None
        if out is not None:  # only into a directory ptauv writes, never over a foreign file
            from ..ownership import write_owned

            with contextlib.suppress(OSError):
                log = write_owned(Path(out), "error.log", text)
        if log is None or not log.is_file():
            fd, name = tempfile.mkstemp(prefix="ptauv-error-", suffix=".log")
            with open(fd, "w") as f:
                f.write(text)
            log = Path(name)
        fail(f"internal error ({type(exc).__name__}: {exc}); this is a bug in ptauv, please "
              f"report it with the traceback saved to {log} (or rerun with --debug)", code=3)
    finally:
        if out is not None:  # the command is over: what it wrote goes into the manifest
            from ..outputs import release

            with contextlib.suppress(OSError):
                release(Path(out))


EXIT_WRITE_FAILED = 4
"""An output file could not be written: the disk (or a quota, or a file-size limit) is full."""
EXIT_OUT_LOST = 5
"""The output directory vanished, or stopped being writable, while the command wrote it."""
EXIT_WORKERS_LOST = 6
"""Dask workers died while computing (and kept dying on a retry)."""
_FULL = ("ENOSPC", "EFBIG", "EDQUOT")
_READ_ONLY = ("EROFS", "EACCES", "EPERM")
"""Errors that say by themselves that the output directory is no longer writable."""
_LOST = ("ENOENT", "ENOTDIR", "ESTALE")
"""Errors that mean the output directory vanished, when it is indeed gone."""


def write_failure(exc: OSError, out: Path | None) -> tuple[int | None, str]:
    """(exit code, message) for an ``OSError`` raised while a command wrote its outputs: a
    full disk (:data:`EXIT_WRITE_FAILED`), an output directory that vanished or became
    read-only (:data:`EXIT_OUT_LOST`); (None, "") for any other (an internal error)."""
    import errno as errno_

    name = errno_.errorcode.get(exc.errno or -1, "")
    where = exc.filename or "an output file"
    why = f"{exc.strerror or exc} ({name})" if name else str(exc)
    resume = "; rerun with --resume to complete it (sweep, compare)"
    if name in _FULL:
        return EXIT_WRITE_FAILED, (f"cannot write {where}: {why}. Nothing half-written is "
                                   f"kept; free space (or raise the limit), then run the command "
                                   f"again{resume}")
    inside = out is not None and (exc.filename is None or os.path.abspath(
        str(exc.filename)).startswith(os.path.abspath(out)))
    gone = out is not None and (not Path(out).is_dir() or not os.access(out, os.W_OK | os.X_OK))
    if inside and (name in _READ_ONLY or (name in _LOST and gone)):
        return EXIT_OUT_LOST, (f"the output directory {out} vanished or is no longer writable "
                               f"(writing {where}: {why}); what it holds is incomplete (no "
                               "provenance.json): restore it, then run the command again"
                               f"{resume}")
    return None, ""


def consent(allow: bool, plugins: list[Path] | None) -> contextlib.AbstractContextManager:
    """The user's consent to the input files' plugins (``--allow-plugins``, ``--plugin``)."""
    from ..registry import allow_plugins

    return allow_plugins(True if allow else [str(p) for p in plugins] if plugins else False)


def pin() -> None:
    """Single runs go faster on one core (see :func:`ptauv.jax_config.pin_to_one_core`)."""
    from ..jax_config import pin_to_one_core

    pin_to_one_core()


def plan_run(spec: object, out: Path) -> None:
    """Print what a run will compute and write; refuse what would not fit."""
    from ..outputs import check_budget, human, log_bytes, logged_instants

    cfg = spec.config  # type: ignore[attr-defined]
    n_logs = logged_instants(cfg)
    memory = 3 * log_bytes(cfg)  # the compiled horizon's logs (≤ 2× above 128 instants) + the cut
    disk = log_bytes(cfg) * (8 + 19) / 8 + 2e6  # NetCDF (8 B per value) + CSV (19 B)
    say(f"plan: {cfg.n_steps:,} RK4 steps, {n_logs:,} logged instants, about "
         f"{human(disk)} of results")
    check_budget(f"this run ({cfg.n_steps:,} steps logged every {cfg.log_interval} s)", memory,
                 disk, out)


