"""The manifest of an output directory: ``DIR/.ptauv-manifest.jsonl``, one JSON line per thing
ptauv wrote there — a file with its size, SHA-256 and modification time, a directory, or the name
of a temporary file it is about to write — appended as it goes; a later line for the same path
replaces the earlier one and a torn last line (a kill while appending) is ignored. How the
manifest is used to judge a directory: :mod:`ptauv.ownership`."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

MANIFEST = ".ptauv-manifest.jsonl"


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


_PARSED: dict[str, tuple[int, int, dict[str, Entry]]] = {}
"""Manifests read so far (path → inode, bytes parsed, entries): the file only grows between two
reads (appends), so each read parses only the lines added since; a sweep of many chunks does not
read its manifest again at every chunk."""


def read(root: Path) -> dict[str, Entry] | None:
    """The manifest of ``root`` (path → its last entry), or None when there is none. The
    mapping returned is shared: do not change it."""
    path = os.path.abspath(Path(root) / MANIFEST)
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        _PARSED.pop(path, None)
        return None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        ino, done, entries = _PARSED.get(path, (-1, 0, {}))
        if ino != st.st_ino or st.st_size < done:  # replaced (reset) or truncated: again
            done, entries = 0, {}
        f.seek(done)
        data = f.read()
    end = data.rfind(b"\n") + 1  # a torn last line (a kill while appending) waits
    for line in data[:end].decode("utf-8", errors="replace").splitlines():
        try:
            d = json.loads(line)
            entries[str(d["path"])] = Entry(str(d["kind"]), int(d.get("size", -1)),
                                            str(d.get("sha256", "")), int(d.get("mtime_ns", 0)))
        except (ValueError, KeyError, TypeError):
            continue  # a torn or foreign line proves nothing
    _PARSED[path] = (st.st_ino, done + end, entries)
    return entries


def append(root: Path, lines: Iterable[dict]) -> None:
    """Append manifest ``lines`` to ``root``'s manifest (one write, O_APPEND)."""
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


def relative(root: Path, path: Path) -> str:
    """``path`` relative to ``root``, with forward slashes."""
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(root))).as_posix()


def file_line(rel: str, path: Path, st: os.stat_result) -> dict:
    """The manifest line of the file at ``path`` (``rel`` inside its directory)."""
    return {"path": rel, "kind": "file", "size": st.st_size, "sha256": sha256(path),
            "mtime_ns": st.st_mtime_ns}


def _dir_lines(rel: str, known: dict[str, Entry], added: set[str]) -> list[dict]:
    """Lines for the directories above ``rel`` not yet recorded (in ``known`` or ``added``,
    which collects them)."""
    lines = []
    parts = rel.split("/")[:-1]
    for i in range(1, len(parts) + 1):
        d = "/".join(parts[:i])
        if d not in known and d not in added:
            lines.append({"path": d, "kind": "dir"})
            added.add(d)
    return lines


def record(root: Path, paths: Iterable[Path]) -> None:
    """Append the files at ``paths`` (inside ``root``, just written by ptauv) and the
    directories above them to ``root``'s manifest."""
    known = read(root) or {}
    lines: list[dict] = []
    added: set[str] = set()
    for p in paths:
        rel = relative(root, p)
        st = os.lstat(p)
        lines += _dir_lines(rel, known, added)
        if stat.S_ISDIR(st.st_mode):
            if rel not in known and rel not in added:
                lines.append({"path": rel, "kind": "dir"})
                added.add(rel)
        elif stat.S_ISREG(st.st_mode):
            lines.append(file_line(rel, Path(p), st))
    append(root, lines)


def announce(root: Path, path: Path) -> None:
    """Record that ptauv is about to write the temporary file ``path`` (a kill may leave it)."""
    rel = relative(root, path)
    append(root, [*_dir_lines(rel, read(root) or {}, set()), {"path": rel, "kind": "tmp"}])
