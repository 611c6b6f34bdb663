"""ptauv command-line interface (typer).

Exit codes (``docs/errors.md``): 0 done; 1 a simulation diverged (its outputs are written and the
failure recorded); 2 an input was refused (one message naming the file, the field, the value and
what is allowed; nothing written); 3 an internal error (the traceback is saved to
``DIR/error.log``, or to a temporary file when there is no directory yet; ``--debug`` re-raises
it); 130 interrupted. The command (not the library) switches on JAX's persistent compilation
cache, so a second invocation does not compile the closed loop again.
"""

from __future__ import annotations

from . import commands, studies  # noqa: F401  (they register their commands on the app)
from .common import app

__all__ = ["app", "console", "leave", "main"]


def main(args: list[str] | None = None) -> int | str | None:
    """Run the ``ptauv`` command with ``args`` (default: the process's arguments) and return
    its exit status (0 done, 1 diverged, 2 refused, 3 internal error, … — ``docs/errors.md``;
    a string is a message Python would print with status 1). Returns to the caller: a script or
    a notebook may call it; only :func:`console` ends the process."""
    try:
        app(args=args)
    except SystemExit as exc:
        return exc.code
    return 0


def console() -> None:
    """The console entry point (the ``ptauv`` script, ``python -m ptauv``): :func:`main`, then
    :func:`leave` with its status — the process ends early, after its output is flushed and its
    exit handlers (helper processes' included) have run."""
    leave(main())


def leave(code: int | str | None) -> None:
    """End the process with ``code`` as ``sys.exit`` would, but without the interpreter's
    teardown of every module (0.4–0.5 s after a command that ran JAX, a fifth of a short
    ``ptauv run``; ``benchmarks/RESULTS.md``): the exit handlers (``atexit``: JAX's, logging's,
    multiprocessing's) run first, then the standard streams are flushed and the process exits.
    Falls back to ``sys.exit`` when another non-daemon thread is still alive (the interpreter
    would wait for it), where ``atexit._run_exitfuncs`` is missing, or with
    ``PTAUV_FAST_EXIT=0``."""
    import atexit
    import os
    import sys
    import threading

    others = [t for t in threading.enumerate()
              if t is not threading.main_thread() and t.is_alive() and not t.daemon]
    run_exitfuncs = getattr(atexit, "_run_exitfuncs", None)
    if others or run_exitfuncs is None or os.environ.get("PTAUV_FAST_EXIT", "").strip() == "0":
        sys.exit(code)
    if code is None:
        status = 0
    elif isinstance(code, int):
        status = code & 0xFF
    else:  # sys.exit("message"): printed to stderr, status 1
        print(code, file=sys.stderr)
        status = 1
    run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001  (a closed pipe: as Python's own exit, status 120)
            status = status or 120
    os._exit(status)


if __name__ == "__main__":  # pragma: no cover
    console()
