"""Sweep storage: one Parquet file per chunk, written atomically, a manifest, and the final
table. An interrupted sweep loses at most the chunks in flight; the final table is the
concatenation of the chunks in (cell, sample) order, identical to an uninterrupted run's."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from .sampling import Sweep
from .spec import SweepError

CHUNK_DIR = "chunks"
MANIFEST = "sweep.json"


def chunk_path(out: Path, cell: int, start: int) -> Path:
    return out / CHUNK_DIR / f"chunk-c{cell:02d}-s{start:07d}.parquet"


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Write through a temporary file in the same directory, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    write(tmp)
    os.replace(tmp, path)


def prepare_out(sweep: Sweep, out: Path, resume: bool) -> None:
    """Check that ``out`` is empty of sweeps, or holds this sweep (then ``resume`` is needed to
    continue it), and write the manifest."""
    man = out / MANIFEST
    fp = sweep.fingerprint()
    if man.is_file():
        old = json.loads(man.read_text())
        if old.get("fingerprint") != fp:
            raise SweepError(f"{out} holds results of a different sweep (fingerprint "
                             f"{old.get('fingerprint')} ≠ {fp}); use another --out")
        if not resume and any((out / CHUNK_DIR).glob("chunk-*.parquet")):
            raise SweepError(f"{out} already holds results of this sweep; pass --resume to "
                             "complete it, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    doc = {"name": sweep.spec.name, "fingerprint": fp, "source": sweep.source,
           "n_cells": len(sweep.cells), "runs_per_cell": sweep.spec.runs,
           "n_chunks": len(sweep.chunks()), "spec": sweep.spec.model_dump(),
           "cells": [c.values for c in sweep.cells]}
    atomic_write(man, lambda p: p.write_text(json.dumps(doc, indent=2)))


def write_chunk(out: Path, cell: int, start: int, df: pd.DataFrame) -> None:
    atomic_write(chunk_path(out, cell, start), lambda p: df.to_parquet(p, index=False))


def done_chunks(sweep: Sweep, out: Path) -> list[tuple[int, int, int]]:
    return [c for c in sweep.chunks() if chunk_path(out, c[0], c[1]).is_file()]


def read_table(sweep: Sweep, out: Path) -> pd.DataFrame:
    """All chunks, in order, as one table."""
    frames = [pd.read_parquet(chunk_path(out, c, s)) for c, s, _ in sweep.chunks()]
    return pd.concat(frames, ignore_index=True)
