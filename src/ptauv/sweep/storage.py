"""Sweep storage: one Parquet file per chunk, written atomically, a manifest, and the final
table. An interrupted sweep loses at most the chunks in flight; the final table is the
concatenation of the chunks in (cell, sample) order, identical to an uninterrupted run's."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from ..outputs import check_dir, open_dir
from .sampling import Sweep
from .spec import SweepError

CHUNK_DIR = "chunks"
MANIFEST = "sweep.json"
FINGERPRINT_KEY = b"ptauv_sweep_fingerprint"
"""Parquet schema-metadata key holding the fingerprint of the sweep that wrote a chunk."""


def chunk_path(out: Path, cell: int, start: int) -> Path:
    return out / CHUNK_DIR / f"chunk-c{cell:02d}-s{start:07d}.parquet"


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write through a temporary file in the same directory, then rename."""
    from .. import ownership
    from ..phases import reached

    # the folder itself only (its parent, the output directory, was made by open_dir): a
    # vanished output directory is an error here, never silently made again
    path.parent.mkdir(exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    ownership.pending(tmp)  # a kill may leave it: still ptauv's
    try:
        write(tmp)
        reached("file.tmp", path.name)
        os.replace(tmp, path)
    except BaseException:  # a full disk, a vanished folder, Ctrl-C: nothing half-written kept
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    ownership.wrote(path)  # at once: an interrupted sweep's chunks stay provably ptauv's


def chunk_fingerprint(path: Path) -> str | None:
    """The fingerprint stored in a chunk file, or None when the file is unreadable (a corrupted
    or truncated chunk) or carries none (not written by this ptauv)."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
    except Exception:  # noqa: BLE001  (pyarrow raises several types for a broken file)
        return None
    fp = meta.get(FINGERPRINT_KEY)
    return fp.decode() if fp else None


def prepare_out(sweep: Sweep, out: Path, resume: bool, overwrite: bool = False,
                log: Callable[[str], None] = print, lock: bool = True) -> None:
    """Check ``out`` before anything runs, then write the manifest.

    ``out`` must be new or empty, or hold this sweep's results (then ``resume`` continues them:
    every chunk must carry this sweep's fingerprint; unreadable chunks are recomputed), or hold
    ptauv outputs and ``overwrite`` is given (they are removed first). Chunks of another or an
    unknown sweep, and other commands' outputs, are refused, whether or not ``sweep.json`` is
    there (:mod:`ptauv.outputs`). ``lock``: take the directory's lock (a sweep inside a
    comparison is covered by the comparison's)."""
    fp = sweep.fingerprint()
    check_dir(out, "sweep", overwrite=overwrite, resume=True)
    if overwrite:
        open_dir(out, "sweep", overwrite=True, lock=lock)
    man = out / MANIFEST
    if man.is_file():
        try:
            old = json.loads(man.read_text())
        except (OSError, ValueError):
            raise SweepError(f"{man} is unreadable; remove it (the chunks are checked on their "
                             "own) or use another --out") from None
        if old.get("fingerprint") != fp:
            version = old.get("ptauv_version", "0.1.0 or older")
            raise SweepError(f"{out} holds results of a different sweep (fingerprint "
                             f"{old.get('fingerprint')} written by ptauv {version}, this sweep "
                             f"is {fp} with ptauv {_version()}); use another --out, or "
                             "--overwrite to replace them")
    chunks = sorted((out / CHUNK_DIR).glob("chunk-*.parquet")) if out.is_dir() else []
    if chunks:
        bad = []
        for path in chunks:
            got = chunk_fingerprint(path)
            if got is None:
                if not _readable(path):
                    continue  # corrupted: recomputed below if resuming
                bad.append(f"{path.name} (no fingerprint)")
            elif got != fp:
                bad.append(f"{path.name} (sweep {got})")
        if bad:
            raise SweepError(f"{out / CHUNK_DIR} holds chunks of another or an unknown sweep: "
                             f"{', '.join(bad[:3])}{' …' if len(bad) > 3 else ''}; this sweep is "
                             f"{fp}. Use another --out, or --overwrite to replace them")
        if not resume:
            raise SweepError(f"{out} already holds results of this sweep; pass --resume to "
                             "complete it, --overwrite to start again, or choose another --out")
        for path in chunks:
            if not _readable(path):
                log(f"chunk {path.name} is unreadable (corrupted or truncated): it will be "
                    "recomputed")
                path.unlink()
    open_dir(out, "sweep", resume=True, lock=lock)
    doc = {"name": sweep.spec.name, "fingerprint": fp, "ptauv_version": _version(),
           "source": sweep.source, "n_cells": len(sweep.cells),
           "runs_per_cell": sweep.spec.runs, "n_chunks": sweep.n_chunks,
           "spec": sweep.spec.model_dump(), "cells": [c.values for c in sweep.cells]}
    atomic_write(man, lambda p: p.write_text(json.dumps(doc, indent=2)))


def _version() -> str:
    from .. import __version__

    return __version__


def _readable(path: Path) -> bool:
    import pyarrow.parquet as pq

    try:
        pq.read_metadata(path)
    except Exception:  # noqa: BLE001
        return False
    return True


def write_chunk(out: Path, cell: int, start: int, df: pd.DataFrame, fingerprint: str) -> None:
    """Write a chunk atomically, its sweep's fingerprint in the Parquet schema metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[FINGERPRINT_KEY] = fingerprint.encode()
    table = table.replace_schema_metadata(meta)
    atomic_write(chunk_path(out, cell, start), lambda p: pq.write_table(table, p))


def done_chunks(sweep: Sweep, out: Path) -> list[tuple[int, int, int]]:
    """Chunks on disk that belong to this sweep (checked by fingerprint)."""
    fp = sweep.fingerprint()
    return [c for c in sweep.chunks() if chunk_path(out, c[0], c[1]).is_file()
            and chunk_fingerprint(chunk_path(out, c[0], c[1])) == fp]


def read_table(sweep: Sweep, out: Path) -> pd.DataFrame:
    """All chunks, in order, as one table."""
    frames = [pd.read_parquet(chunk_path(out, c, s)) for c, s, _ in sweep.chunks()]
    return pd.concat(frames, ignore_index=True)
