"""Running a comparison: one sweep per scenario (its cells are the controllers), all on one Dask
client, resumable; then the tables, figures and report."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from .spec import CompareError, Comparison

MANIFEST = "compare.json"


def _prepare(cmp: Comparison, out: Path, resume: bool, overwrite: bool) -> None:
    from .. import ownership
    from ..outputs import check_dir, has_outputs, open_dir

    check_dir(out, "compare", overwrite=overwrite, resume=True)
    man = out / MANIFEST
    if not overwrite and has_outputs(out):
        if not man.is_file():
            raise CompareError(f"{out} holds ptauv outputs that are not a comparison; use "
                               "another --out, or --overwrite to replace them")
        try:
            old = json.loads(man.read_text())
        except (OSError, ValueError):
            raise CompareError(f"{man} is unreadable; use another --out or --overwrite") from None
        if old.get("fingerprint") != cmp.fingerprint:
            raise CompareError(f"{out} holds results of a different comparison (fingerprint "
                               f"{old.get('fingerprint')}, this one is {cmp.fingerprint}); use "
                               "another --out, or --overwrite to replace them")
        if not resume:
            raise CompareError(f"{out} already holds results of this comparison; pass --resume "
                               "to complete it, --overwrite to start again, or choose another "
                               "--out")
    open_dir(out, "compare", overwrite=overwrite, resume=True)
    doc = {"name": cmp.spec.name, "fingerprint": cmp.fingerprint, "source": cmp.source,
           "controllers": list(cmp.controllers),
           "scenarios": {s.label: s.runs for s in cmp.scenarios}}
    man.write_text(json.dumps(doc, indent=2))
    ownership.wrote(man)


def plan(cmp: Comparison) -> dict[str, float]:
    """Runs, RK4 steps and the largest memory per chunk of a comparison."""
    from ..sweep.driver import plan as sweep_plan

    plans = [sweep_plan(s.sweep) for s in cmp.scenarios]
    return {"runs": sum(p["runs"] for p in plans), "steps": sum(p["steps"] for p in plans),
            "chunks": sum(p["chunks"] for p in plans),
            "chunk_memory": max(p["chunk_memory"] for p in plans),
            "disk": sum(p["disk"] for p in plans)}


def run_compare(cmp: Comparison, out: str | Path, *, workers: int | None = None,
                scheduler: str | None = None, resume: bool = False, overwrite: bool = False,
                progress: bool = True, figures: bool = True,
                log: Callable[[str], None] = print) -> pd.DataFrame:
    """Run (or resume) every scenario of ``cmp`` into ``out`` and write the outputs:
    ``table.md`` / ``table.csv`` (one row per controller × scenario), ``compare.parquet``
    (every run), ``figures/``, ``report.md``, the expanded scenario of every nominal pair under
    ``scenarios/`` and ``provenance.json`` (last). The per-scenario sweeps live under
    ``runs/LABEL/`` (chunks, resumable as sweeps are). ``workers``/``scheduler`` as for
    :func:`ptauv.sweep.run_sweep`. Returns the per-run table."""
    from ..outputs import check_dir, now
    from ..sweep.cluster import check_workers, dask_client
    from ..sweep.driver import check_plan

    out = Path(out)
    start = now()
    check_dir(out, "compare", overwrite=overwrite, resume=True)
    for s in cmp.scenarios:
        check_plan(s.sweep, out / "runs" / s.label)
    client = close = None
    if workers != 0 or scheduler:  # connected, and the workers checked, before `out` is made
        client, close = dask_client(workers, scheduler)
    try:
        if client is not None:
            check_workers(client)
        return _run(cmp, out, client, start, resume, overwrite, progress, figures, log)
    finally:
        if close is not None:
            close()


def _run(cmp: Comparison, out: Path, client: Any, start: str, resume: bool, overwrite: bool,
         progress: bool, figures: bool, log: Callable[[str], None]) -> pd.DataFrame:
    """:func:`run_compare` once the workers are checked: prepare ``out``, run every scenario's
    sweep, write the outputs."""
    from .. import ownership
    from ..outputs import write_provenance
    from ..phases import reached
    from ..sweep.driver import run_sweep
    from ..sweep.storage import atomic_write, prepare_out
    from .report import write_outputs

    _prepare(cmp, out, resume, overwrite)
    for s in cmp.scenarios:
        prepare_out(s.sweep, out / "runs" / s.label, resume=True, log=log, lock=False)
        for i, c in enumerate(cmp.controllers):
            spec = cmp.pair(s.label, c) if s.nominal else _cell_spec(cmp, s, i)
            path = out / "scenarios" / s.label / f"{c}.toml"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(spec.to_toml())
            ownership.wrote(path)  # at once: a killed comparison's files stay provably ptauv's
    tables = []
    environments: dict[str, Any] = {}

    for s in cmp.scenarios:
        t = run_sweep(s.sweep, out / "runs" / s.label, resume=True, progress=progress,
                      log=log, client=client, workers=0, summary=False, label=s.label,
                      environments=environments)
        if t is None:  # pragma: no cover - only with max_chunks
            raise CompareError(f"scenario {s.label} did not complete")
        t = t.copy()
        t.insert(0, "scenario", s.label)
        t.insert(1, "controller_label", [cmp.controllers[c] for c in t["cell"]])
        tables.append(t)
    table = pd.concat(tables, ignore_index=True)
    reached("table.write", out.name)
    atomic_write(out / "compare.parquet", lambda p: table.to_parquet(p, index=False))
    write_outputs(cmp, table, out, figures=figures, log=log)
    write_provenance(out, start=start, inputs=[cmp.source] if Path(cmp.source).is_file() else [],
                     seeds={"seed": cmp.spec.seed}, extra={"compare_fingerprint": cmp.fingerprint,
                                                           "workers": environments})
    log(f"wrote {out / 'table.md'}, {out / 'report.md'} and {out / 'compare.parquet'} "
        f"({len(table)} runs)")
    return table


def _cell_spec(cmp: Comparison, s: Any, cell: int) -> Any:
    """The scenario of a Monte Carlo cell before its draws (the centre of the sample)."""
    import dataclasses

    spec = s.sweep.cells[cell].spec
    return dataclasses.replace(spec, description=(
        f"compare '{cmp.spec.name}': controller {cmp.controllers[cell]} in scenario {s.label} "
        f"before the Monte Carlo draws ({s.runs} runs, seed {cmp.spec.seed})"))
