"""Output directories: what each command writes (declared once, here), and the one policy every
command applies, in the same order, before it computes anything.

Policy (:func:`check_dir` then :func:`open_dir`):

1. ``--out`` must be a directory that can be created and written (a file, a read-only or
   impossible place are refused: "cannot be created");
2. it must be new or empty, or hold only ptauv's outputs — proven by the directory's manifest
   (:mod:`ptauv.ownership`: size and SHA-256 of every file ptauv wrote), never guessed from
   names; anything else is refused even with ``--overwrite``: nothing is mixed or deleted;
3. outputs already there are refused unless ``--overwrite`` (which first removes exactly the
   files the manifest proves ptauv's), or ``--resume`` for the commands that continue their own
   results (sweep, compare) — never into another command's outputs (:func:`owner`);
4. one process at a time: a kernel lock (``fcntl.flock`` on ``DIR/.ptauv-lock``, released by the
   kernel when its holder exits, even by ``kill -9``); a second process is refused naming the
   process that holds it;
5. ``provenance.json`` is written last (:mod:`ptauv.provenance`): its absence marks an
   incomplete directory.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

from . import ownership
from .provenance import (  # noqa: F401  (re-exported: one import for commands)
    PROVENANCE,
    BudgetError,
    check_budget,
    human,
    log_bytes,
    logged_instants,
    now,
    write_provenance,
)

ERROR_LOG = "error.log"
MARKER = ".ptauv-command"
"""A file naming the command whose outputs a directory holds."""
LOCK = ".ptauv-lock"
"""The lock file of a directory being written (holds the writer's pid)."""

COMMON = (PROVENANCE, ERROR_LOG)
COMMAND_OUTPUTS: dict[str, tuple[str, ...]] = {
    "run": ("results", "figures", "metrics.json"),
    "reproduce": ("results", "figures", "metrics.json", "report.md", "case1", "case2"),
    "robustness": ("compare", "figures", "robustness.md", "robustness.csv"),
    "bluerov2": ("compare", "report.md", "bluerov2.csv"),
    "sweep": ("chunks", "trajectories", "runs.parquet", "runs.csv", "summary.md", "sweep.json",
              "only", "figures", "report.html"),
    "compare": ("runs", "scenarios", "table.md", "table.csv", "compare.parquet",
                "compare.json", "figures", "report.md", "report.html"),
    "falsify": ("worst.toml", "worst", "history.csv", "falsify.json", "report.md", "figures",
                "report.html"),
    "tune": ("preset.toml", "history.csv", "tune.json", "table.md", "table.csv", "report.md",
             "figures"),
}
"""Every top-level name each command writes into its ``--out`` (besides :data:`COMMON`)."""
RESUMABLE = ("sweep", "compare")
SIGNATURES = (("sweep.json", "sweep"), ("compare.json", "compare"), ("falsify.json", "falsify"),
              ("tune.json", "tune"), ("robustness.md", "robustness"), ("bluerov2.csv", "bluerov2"),
              ("report.md", "reproduce"),
              ("metrics.json", "run"))
"""How the owner of a directory written before the marker existed is recognised."""
DAMAGED_OK = ("chunk-*.parquet",)
"""ptauv's files that ``--resume`` may find damaged (changed since written) and recomputes."""
PTAUV_NAMES = frozenset(n for names in COMMAND_OUTPUTS.values() for n in names) | set(COMMON)
"""Every top-level name ptauv writes into an output directory (what a command may adopt at its
end: :func:`ptauv.ownership.record_new`)."""

def md_table(head: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """The lines of a Markdown table: the header, its separator and one line per row (the
    reports write their tables with it; report.html shows the same cells)."""
    return (["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
            + ["| " + " | ".join(r) + " |" for r in rows])


_HELD: dict[Path, int] = {}
"""Directories this process holds the lock of → the lock file's descriptor."""


class OutputError(ValueError):
    """An output location that cannot be used (a file, not writable, not empty, too small,
    another command's outputs, or locked by another process)."""


def owner(out: Path) -> str | None:
    """The command whose outputs ``out`` holds (its marker, or recognised by a file only that
    command writes), or None."""
    marker = Path(out) / MARKER
    if marker.is_file():
        with contextlib.suppress(OSError):
            name = marker.read_text().strip()
            if name in COMMAND_OUTPUTS:
                return name
    for name, command in SIGNATURES:
        if (Path(out) / name).exists():
            return command
    return None


def has_outputs(out: Path) -> bool:
    """Whether ``out`` is a directory holding anything but ptauv's own bookkeeping (marker,
    lock)."""
    out = Path(out)
    return out.is_dir() and any(not p.name.startswith(".ptauv-") for p in out.iterdir())


def _creatable(out: Path) -> None:
    """Refuse a place where the directory cannot be created (probing with a temporary
    directory next to where it would go, removed at once)."""
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {out}: {parent} is a file, so {out} cannot be created")
    try:
        probe = tempfile.mkdtemp(prefix=".ptauv-probe-", dir=parent)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be created: {parent} is not writable "
                          f"({exc.strerror or exc})") from None


def check_dir(out: Path, command: str, *, overwrite: bool = False, resume: bool = False,
              extra: Iterable[str] = ()) -> None:
    """Refuse an unusable ``--out`` for ``command`` before anything is computed or written
    (the module docstring's rules 1–4); ``resume``: this command's outputs may be continued;
    ``extra``: more names the command writes there."""
    if command not in COMMAND_OUTPUTS:
        raise ValueError(f"unknown command {command!r}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file, not a directory; choose a directory")
    if not out.exists():
        _creatable(out)
        return
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out} is not writable")
    _check_lock(out)
    entries = [p for p in out.iterdir() if not p.name.startswith(".ptauv-")]
    if not entries:
        return
    root = ownership.root_of(out) or out  # a comparison's sweep: the comparison's manifest
    foreign = ownership.first_foreign(root, out, damaged_ok=DAMAGED_OK if resume else ())
    if foreign is not None:
        raise OutputError(f"--out {out} holds files ptauv did not write (first: {foreign}); "
                          "ptauv never deletes or mixes with them, with or without "
                          "--overwrite: move them away, or choose a new or empty directory")
    if overwrite:
        return
    who = owner(out)
    if who is not None and who != command:
        raise OutputError(f"--out {out} holds the outputs of `ptauv {who}`, not of `ptauv "
                          f"{command}`; pass --overwrite to replace them, or choose another "
                          "directory")
    if not (resume and command in RESUMABLE):
        raise OutputError(f"--out {out} already holds ptauv outputs; pass --overwrite to "
                          "replace them" + (", --resume to continue them" if command in
                                            RESUMABLE else "") + ", or choose another directory")


def _check_lock(out: Path) -> None:
    """Refuse a directory another process is writing (its lock held)."""
    import fcntl

    path = Path(out) / LOCK
    if Path(out).resolve() in _HELD or not path.is_file():
        return
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        fcntl.flock(fd, fcntl.LOCK_UN)
    except BlockingIOError:
        pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        raise OutputError(f"--out {out} is being written by another ptauv process (pid "
                          f"{pid}); wait for it to finish, or choose another directory") from None
    finally:
        os.close(fd)


def _lock(out: Path) -> None:
    import fcntl

    key = Path(out).resolve()
    if key in _HELD:
        return
    fd = os.open(Path(out) / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise OutputError(f"--out {out} is being written by another ptauv process (pid "
                          f"{pid}); wait for it to finish, or choose another directory") from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _HELD[key] = fd


def release(out: Path) -> None:
    """Release this process's lock on ``out`` (the kernel does it at exit anyway)."""
    ownership.closed(out)  # what this command wrote is in the manifest before others may write
    fd = _HELD.pop(Path(out).resolve(), None)
    if fd is not None:
        with contextlib.suppress(OSError):
            os.close(fd)


def open_dir(out: Path, command: str, *, overwrite: bool = False, resume: bool = False,
             extra: Iterable[str] = (), lock: bool = True) -> Path:
    """:func:`check_dir`, then create ``out``, take its lock (``lock``; nested directories of a
    command's own are covered by the top-level one), with ``overwrite`` remove ptauv's previous
    outputs there, and mark it as ``command``'s. Returns ``out``."""
    out = Path(out)
    check_dir(out, command, overwrite=overwrite, resume=resume, extra=extra)
    try:
        out.mkdir(parents=True, exist_ok=True)
        if lock:
            _lock(out)
        root = ownership.root_of(out)
        nested = root is not None and root != Path(os.path.abspath(out))
        if not nested:
            if overwrite:  # exactly what the manifest proves ptauv's (checked just above)
                ownership.remove_owned(out)
            ownership.opened(out, set(COMMAND_OUTPUTS[command]) | set(COMMON) | set(extra))
        (out / MARKER).write_text(command + "\n")
        if nested:  # (a comparison's sweep, a falsification's worst run: the parent's files)
            ownership.wrote(out / MARKER)
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be used: {exc.strerror or exc}") from None
    return out


@contextlib.contextmanager
def output_dir(out: Path, command: str, **kw: object) -> Iterator[Path]:
    """:func:`open_dir` as a context: the lock is released when the block ends — after the
    files helper processes write (:mod:`ptauv.background`) are written (on an error too, their
    errors then dropped; on Ctrl-C what has not started is dropped)."""
    from . import background

    path = open_dir(out, command, **kw)  # type: ignore[arg-type]
    try:
        yield path
        background.wait()
    except KeyboardInterrupt:
        background.settle(cancel=True)
        raise
    except BaseException:
        background.settle()
        raise
    finally:
        release(path)
