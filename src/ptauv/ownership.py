"""What ptauv wrote into an output directory, proven rather than guessed from names.

Every output directory a command opens (:func:`ptauv.outputs.open_dir`) keeps a manifest,
``DIR/.ptauv-manifest.jsonl``, beside its marker: one JSON line per thing ptauv wrote there —
a file with its size, SHA-256 and modification time, a directory, or the name of a temporary
file it is about to write — appended as it goes (a chunk, the sweep manifest, a scenario file:
at once; figures and result files: when the command ends, by :func:`record_new`), so that an
interrupted command's files are accounted for up to its last finished write. A later line for
the same path replaces the earlier one; a torn last line (a kill while appending) is ignored.

A file is **ptauv's** when the manifest names its path (relative to the directory, reached
without following a symbolic link) with the same size and SHA-256; a directory, when it is
named as one; a temporary file, when its name was announced. Everything else — a symbolic link,
a file the manifest does not name or whose content changed, a FIFO, a directory ptauv did not
create, anything in a directory written by a ptauv without manifests — is **foreign**: it stops
every command with exit 2 before anything is touched (:func:`first_foreign`), and ``--overwrite``
removes exactly the files that are ptauv's (:func:`remove_owned`), never another. A manifest
that arrived in someone's archive proves only the files whose bytes it describes.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import stat
import threading
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

MANIFEST = ".ptauv-manifest.jsonl"
BOOKKEEPING = ".ptauv-"
"""Files whose names start with this are ptauv's bookkeeping (marker, lock, manifest): never
outputs, never foreign; ``--overwrite`` removes them only from a folder ptauv made that holds
nothing else."""
SLACK_NS = 2_000_000_000
"""How much older than the command's start a new file may look and still be adopted by
:func:`record_new` (file-system timestamps are coarser than the clock)."""


@dataclass(frozen=True)
class Entry:
    """One line of the manifest: ``kind`` is ``file``, ``dir`` or ``tmp``."""

    kind: str
    size: int = -1
    sha256: str = ""
    mtime_ns: int = 0


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (read in 1 MiB blocks, without following a link)."""
    h = hashlib.sha256()
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    with os.fdopen(fd, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read(root: Path) -> dict[str, Entry] | None:
    """The manifest of ``root`` (path → its last entry), or None when there is none."""
    path = Path(root) / MANIFEST
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except FileNotFoundError:
        return None
    except OSError:
        return None
    out: dict[str, Entry] = {}
    for line in text.splitlines():
        try:
            d = json.loads(line)
            out[str(d["path"])] = Entry(str(d["kind"]), int(d.get("size", -1)),
                                        str(d.get("sha256", "")), int(d.get("mtime_ns", 0)))
        except (ValueError, KeyError, TypeError):
            continue  # a torn or foreign line proves nothing
    return out


def _append(root: Path, lines: Iterable[dict]) -> None:
    text = "".join(json.dumps(d, separators=(",", ":")) + "\n" for d in lines)
    if not text:
        return
    fd = os.open(Path(root) / MANIFEST, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        os.write(fd, text.encode())
    finally:
        os.close(fd)


def reset(root: Path) -> None:
    """Start an empty manifest in ``root`` (after ``--overwrite`` removed what it named)."""
    path = Path(root) / MANIFEST
    tmp = path.with_name(MANIFEST + f".tmp-{os.getpid()}")
    tmp.write_text("")
    os.replace(tmp, path)


def _rel(root: Path, path: Path) -> str:
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(root))).as_posix()


def _file_line(rel: str, path: Path, st: os.stat_result) -> dict:
    return {"path": rel, "kind": "file", "size": st.st_size, "sha256": sha256(path),
            "mtime_ns": st.st_mtime_ns}


def _dir_lines(root: Path, rel: str, known: dict[str, Entry] | None) -> list[dict]:
    """Lines for the directories above ``rel`` inside ``root`` not yet recorded."""
    lines = []
    parts = rel.split("/")[:-1]
    for i in range(1, len(parts) + 1):
        d = "/".join(parts[:i])
        if known is None or d not in known:
            lines.append({"path": d, "kind": "dir"})
            if known is not None:
                known[d] = Entry("dir")
    return lines


def record(root: Path, paths: Iterable[Path]) -> None:
    """Append the files at ``paths`` (inside ``root``, just written by ptauv) and the
    directories above them to ``root``'s manifest."""
    known = read(root) or {}
    lines: list[dict] = []
    for p in paths:
        rel = _rel(root, p)
        st = os.lstat(p)
        lines += _dir_lines(root, rel, known)
        if stat.S_ISDIR(st.st_mode):
            if rel not in known:
                lines.append({"path": rel, "kind": "dir"})
        elif stat.S_ISREG(st.st_mode):
            lines.append(_file_line(rel, Path(p), st))
    _append(root, lines)


def announce(root: Path, path: Path) -> None:
    """Record that ptauv is about to write the temporary file ``path`` (a kill may leave it)."""
    rel = _rel(root, path)
    _append(root, [*_dir_lines(root, rel, read(root) or {}), {"path": rel, "kind": "tmp"}])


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
        yield _rel(root, Path(e.path)), e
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
        rel = _rel(root, Path(e.path))
        if e.is_dir(follow_symlinks=False):
            sub = Path(e.path)
            if _nested_root(e):
                _remove_in(sub, sub, read(sub) or {})
                left = list(os.scandir(sub))
                if all(b.name.startswith(BOOKKEEPING) and b.is_file(follow_symlinks=False)
                       for b in left):  # only its bookkeeping is left: that goes too
                    for b in left:
                        os.unlink(b.path)
                inner = True
            else:
                inner = _remove_in(root, sub, known)
                if known.get(rel, Entry("")).kind == "dir":  # ptauv's folder: its bookkeeping
                    left = list(os.scandir(sub))
                    if all(b.name.startswith(BOOKKEEPING) and b.is_file(follow_symlinks=False)
                           for b in left):
                        for b in left:
                            os.unlink(b.path)
            if inner or known.get(rel, Entry("")).kind == "dir":
                with contextlib.suppress(OSError):
                    sub.rmdir()
                removed = True
        elif _owned(rel, e, known) is True:
            os.unlink(e.path)
            removed = True
    return removed


def record_new(root: Path, since_ns: int, names: Iterable[str] | None = None) -> None:
    """Adopt into ``root``'s manifest what ptauv wrote there since ``since_ns`` (the command's
    start, while it held the directory's lock): every file not recorded, or recorded with
    another size or modification time, modified since then, and every new directory — under
    the top-level ``names`` the command writes (all, if None). Older unrecorded files are not
    adopted (they stay foreign)."""
    known = read(root) or {}
    allowed = None if names is None else set(names)
    lines: list[dict] = []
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
            if entry is None or entry.kind != "dir":
                lines.append({"path": rel, "kind": "dir"})
                known[rel] = Entry("dir")
        elif stat.S_ISREG(st.st_mode):
            if entry is not None and entry.kind == "file" and entry.size == st.st_size \
                    and entry.mtime_ns == st.st_mtime_ns:
                continue
            with contextlib.suppress(OSError):
                lines.append(_file_line(rel, Path(e.path), st))
    _append(root, lines)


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


def announce_tmp(path: Path) -> None:
    """Record that ptauv is about to write the temporary file ``path`` (inside an opened
    directory; a no-op elsewhere)."""
    with _MUTEX:
        root = root_of(path)
        if root is not None:
            announce(root, Path(path))


def pending(*paths: Path) -> Path:
    """Announce the files ptauv is about to write at ``paths`` (inside an opened directory; a
    no-op elsewhere), so that a kill while it writes them leaves files still provably ptauv's
    (to be replaced by ``--resume`` or ``--overwrite``); they are recorded with their hashes
    when the command settles. Returns the first path, for ``pending(p).write_text(…)``."""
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
