"""What ptauv wrote into an output directory, proven rather than guessed from names.

Every output directory a command opens (:func:`ptauv.outputs.open_dir`) keeps a manifest
(:mod:`ptauv.manifest`) beside its marker, appended as ptauv writes: a chunk, the sweep
manifest, a scenario file at once; every other result file announced before it is written
(:func:`pending`) and recorded with its hash when the command settles (:func:`settle`, also on
an error or Ctrl-C), so that an interrupted command's files stay accounted for.

A file is **ptauv's** when the manifest names its path (relative to the directory, reached
without following a symbolic link) with the same size and SHA-256, or announced it as about to
be written. Everything else — a symbolic link, a file the manifest does not name or whose
content changed, a FIFO, anything in a directory written by a ptauv without manifests — is
**foreign**: it stops every command with exit 2 before anything is touched
(:func:`first_foreign`), and ``--overwrite`` removes exactly the files that are ptauv's
(:func:`remove_owned`), never another. Directories are judged by what they hold (an empty one is
no file: neither foreign nor removed). A manifest that arrived in someone's archive proves only
the files whose bytes it describes.
"""

from __future__ import annotations

import contextlib
import os
import stat
import threading
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

from .manifest import (  # noqa: F401  (re-exported: the writers' and the tests' one import)
    MANIFEST,
    Entry,
    announce,
    append,
    file_line,
    read,
    record,
    relative,
    reset,
    sha256,
)

BOOKKEEPING = ".ptauv-"
"""Files whose names start with this are ptauv's bookkeeping (marker, lock, manifest): never
outputs, never foreign; ``--overwrite`` removes them only from a folder ptauv made that holds
nothing else."""
SLACK_NS = 2_000_000_000
"""How much older than the command's start a new file may look and still be adopted by
:func:`record_new` (file-system timestamps are coarser than the clock)."""


def _entries(root: Path, d: Path) -> list[os.DirEntry]:
    """The entries of ``d`` in name order, ptauv's bookkeeping left out (the marker, lock and
    manifest of ``root``, and of a comparison's sweep directories inside it)."""
    try:
        entries = sorted(os.scandir(d), key=lambda e: e.name)
    except OSError:
        return []
    return [e for e in entries if not (e.name.startswith(BOOKKEEPING)
                                       and e.is_file(follow_symlinks=False))]


def _nested_root(e: os.DirEntry) -> bool:
    """A directory (not a link) holding a manifest of its own: another command's output
    directory inside this one (``sweep --only``'s ``only/ID``), judged by its own manifest."""
    return e.is_dir(follow_symlinks=False) and os.path.isfile(os.path.join(e.path, MANIFEST))


def walk(root: Path, top: Path | None = None) -> Iterator[tuple[str, os.DirEntry]]:
    """Every entry under ``top`` (default ``root``), depth first in name order, as (path
    relative to ``root``, entry), without following symbolic links and without entering a
    nested output directory (:func:`_nested_root`); ``root``'s bookkeeping left out."""
    for e in _entries(root, Path(root) if top is None else Path(top)):
        yield relative(root, Path(e.path)), e
        if e.is_dir(follow_symlinks=False) and not _nested_root(e):
            yield from walk(root, Path(e.path))


def _owned(rel: str, e: os.DirEntry, known: dict[str, Entry]) -> bool | None:
    """True: ptauv's; False: foreign; None: ptauv's path with other content (damaged)."""
    entry = known.get(rel)
    if entry is None or e.is_symlink():
        return False
    if entry.kind == "tmp":
        return e.is_file(follow_symlinks=False)
    if entry.kind == "dir":
        return e.is_dir(follow_symlinks=False)
    if not e.is_file(follow_symlinks=False):
        return False
    st = e.stat(follow_symlinks=False)
    if st.st_size != entry.size:
        return None
    try:  # the hash, always: a copied timestamp proves nothing
        return True if sha256(Path(e.path)) == entry.sha256 else None
    except OSError:
        return False


def first_foreign(root: Path, top: Path | None = None, *,
                  damaged_ok: Iterable[str] = ()) -> str | None:
    """The first entry under ``top`` (default ``root``) that ``root``'s manifest does not
    prove to be ptauv's (its path relative to ``root``, with why), or None. Directories are
    judged by what they hold (an empty one is no file, and nothing is lost by leaving it);
    a nested output directory by its own manifest. ``damaged_ok``: name patterns
    (``fnmatch``) of ptauv's files that may have changed content and are then treated as
    ptauv's (a damaged sweep chunk, recomputed on ``--resume``)."""
    import fnmatch

    root = Path(root)
    known = read(root)
    patterns = tuple(damaged_ok)
    for rel, e in walk(root, top):
        if _nested_root(e):
            inner = first_foreign(Path(e.path), damaged_ok=patterns)
            if inner is not None:
                return f"{rel}/{inner}"
            continue
        if e.is_dir(follow_symlinks=False):
            continue
        if known is None:
            return f"{rel} (there is no manifest of ptauv's files here)"
        verdict = _owned(rel, e, known)
        if verdict is None and any(fnmatch.fnmatch(e.name, p) for p in patterns):
            continue
        if verdict is not True:
            why = ("a symbolic link" if e.is_symlink() else
                   "changed since ptauv wrote it" if verdict is None else
                   "not written by ptauv")
            return f"{rel} ({why})"
    return None


def remove_owned(root: Path) -> None:
    """Remove every file under ``root`` that its manifest proves ptauv's (a nested output
    directory's by its own manifest, with its bookkeeping), then the directories left empty
    by that, deepest first, and start an empty manifest. Call it only after
    :func:`first_foreign` found nothing."""
    _remove_in(Path(root), Path(root), read(root) or {})
    reset(root)


def _remove_in(root: Path, d: Path, known: dict[str, Entry]) -> bool:
    """Remove what is ptauv's in ``d``; True when something was removed there."""
    removed = False
    for e in _entries(root, d):
        rel = relative(root, Path(e.path))
        if e.is_dir(follow_symlinks=False):
            sub = Path(e.path)
            ours = known.get(rel, Entry("")).kind == "dir"
            nested = _nested_root(e)
            if nested:
                _remove_in(sub, sub, read(sub) or {})
            inner = nested or _remove_in(root, sub, known)
            if nested or ours:  # another output directory, or ptauv's folder: its bookkeeping
                _drop_lone_bookkeeping(sub)
            if inner or ours:
                with contextlib.suppress(OSError):
                    sub.rmdir()
                removed = True
        elif _owned(rel, e, known) is True:
            os.unlink(e.path)
            removed = True
    return removed


def _drop_lone_bookkeeping(d: Path) -> None:
    """Remove ptauv's bookkeeping files (marker, lock, manifest) from ``d`` when nothing else
    is left there, so that the folder itself can go."""
    left = list(os.scandir(d))
    if all(b.name.startswith(BOOKKEEPING) and b.is_file(follow_symlinks=False) for b in left):
        for b in left:
            os.unlink(b.path)


def record_new(root: Path, since_ns: int, names: Iterable[str] | None = None) -> None:
    """Adopt into ``root``'s manifest what ptauv wrote there since ``since_ns`` (the command's
    start, while it held the directory's lock): every file not recorded, or recorded with
    another size or modification time, modified since then, and every new directory — under
    the top-level ``names`` the command writes (all, if None). Older unrecorded files are not
    adopted (they stay foreign)."""
    known = read(root) or {}
    allowed = None if names is None else set(names)
    lines: list[dict] = []
    new_dirs: set[str] = set()
    for rel, e in walk(root):
        if allowed is not None and rel.split("/")[0] not in allowed:
            continue
        entry = known.get(rel)
        try:
            st = e.stat(follow_symlinks=False)
        except OSError:
            continue
        if e.is_symlink() or _nested_root(e) or st.st_mtime_ns < since_ns - SLACK_NS:
            continue
        if stat.S_ISDIR(st.st_mode):
            if (entry is None or entry.kind != "dir") and rel not in new_dirs:
                lines.append({"path": rel, "kind": "dir"})
                new_dirs.add(rel)
        elif stat.S_ISREG(st.st_mode):
            if entry is not None and entry.kind == "file" and entry.size == st.st_size \
                    and entry.mtime_ns == st.st_mtime_ns:
                continue
            with contextlib.suppress(OSError):
                lines.append(file_line(rel, Path(e.path), st))
    append(root, lines)


# -- the directories this process writes -----------------------------------------------------
_OPENED: dict[str, tuple[int, frozenset[str]]] = {}
"""Output directories this process opened (absolute path → start in ns, top-level names its
command writes); nested ones (a comparison's sweeps) belong to the directory above them."""
_MUTEX = threading.Lock()


def root_of(path: Path) -> Path | None:
    """The output directory this process opened that holds ``path`` (or is it), or None."""
    p = os.path.abspath(path)
    best = None
    for root in _OPENED:
        if (p == root or p.startswith(root.rstrip(os.sep) + os.sep)) and \
                (best is None or len(root) > len(best)):
            best = root
    return Path(best) if best is not None else None


def opened(root: Path, names: Iterable[str]) -> None:
    """``root`` is being written by this process from now on (its lock held), by a command
    that writes the top-level ``names``; it gets a manifest if it had none."""
    key = os.path.abspath(root)
    with _MUTEX:
        _OPENED[key] = (time.time_ns(), frozenset(names))
        if read(Path(key)) is None:
            reset(Path(key))


def wrote(*paths: Path) -> None:
    """Record files (or directories) ptauv has just written inside an opened directory (a
    no-op elsewhere)."""
    with _MUTEX:
        for p in paths:
            root = root_of(p)
            if root is not None:
                record(root, [Path(p)])


def pending(*paths: Path) -> Path:
    """Announce the files ptauv is about to write at ``paths`` — result files, or the
    temporary names they are written under — (inside an opened directory; a no-op elsewhere),
    so that a kill while it writes them leaves files still provably ptauv's (to be replaced by
    ``--resume`` or ``--overwrite``); they are recorded with their hashes when the command
    settles. Returns the first path, for ``pending(p).write_text(…)``."""
    with _MUTEX:
        for p in paths:
            root = root_of(p)
            if root is not None:
                announce(root, Path(p))
    return Path(paths[0])


def settle(path: Path) -> None:
    """Adopt what this command wrote into the opened directory holding ``path`` since it was
    opened (:func:`record_new`): before ``provenance.json`` lists the files, and when the
    directory is released (on an error or Ctrl-C too)."""
    with _MUTEX:
        root = root_of(path)
        if root is not None:
            since, names = _OPENED[str(root)]
            record_new(root, since, names)


def closed(root: Path) -> None:
    """:func:`settle`, then forget ``root`` (its lock is being released)."""
    settle(root)
    with _MUTEX:
        _OPENED.pop(os.path.abspath(root), None)


def write_owned(root: Path, rel: str, text: str) -> Path | None:
    """Write ``root/rel`` (e.g. ``error.log``) only where ``root`` is an output directory of
    ptauv's (its marker and manifest there) and ``rel`` is absent or provably ptauv's, then
    record it; returns the path, or None where it was not written."""
    root = Path(root)
    path = root / rel
    known = read(root)
    if known is None or not (root / ".ptauv-command").is_file():
        return None
    if os.path.lexists(path):
        entries = [e for e in os.scandir(root) if e.name == rel]
        if not entries or _owned(rel, entries[0], known) is not True:
            return None
    path.write_text(text)
    record(root, [path])
    return path
