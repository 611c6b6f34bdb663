"""Running a sweep: chunks in-process, on a Dask LocalCluster or on a running scheduler, with a
progress bar, resumable; and re-running one run alone (``--only``)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from ..jax_config import EnvironmentMismatch, check_environment, environment
from ..phases import reached
from .cluster import WorkerWatch, check_workers, dask_client
from .sampling import Sweep, sweep_from_dict
from .spec import SweepError
from .storage import atomic_write, done_chunks, prepare_out, read_table, write_chunk


def _payload(sweep: Sweep) -> dict[str, Any]:
    """What a worker needs to rebuild the sweep: the file as validated, its base directory and
    its plugins with their SHA-256 (plain data: workers re-validate, and import only the plugin
    files the client's user allowed, unchanged)."""
    import jax

    from .. import registry

    known = registry.plugin_hashes()
    hashes = {p: known.get(p) or registry.file_hash(p) for p in sweep.plugins
              if registry.is_file_spec(p)}
    return {"spec": sweep.spec.model_dump(), "source": sweep.source, "plugins": sweep.plugins,
            "plugin_hashes": hashes,
            "base": sweep.base.to_dict(),
            "cells": [(c.values, c.spec.to_dict()) for c in sweep.cells],
            "cache_dir": jax.config.jax_compilation_cache_dir,
            "environment": environment()}


def _chunk_task(payload: dict[str, Any], cell: int, start: int, stop: int,
                keep: list[str]) -> tuple[pd.DataFrame, dict[str, Any], str, dict[str, Any]]:
    """Dask entry point: check that this worker computes as the client does (before any work),
    rebuild the sweep from plain data in the worker process (loading its plugins first, so
    third-party blocks are registered there too), run the chunk. Returns the chunk's table and
    trajectories, the worker's address and its environment (the chunk's fingerprint)."""
    import ptauv  # noqa: F401  (x64 in the worker)

    from .. import registry
    from ..scenario import validate
    from .sampling import Cell
    from .spec import SweepFile
    from .worker import run_chunk

    try:
        from distributed import get_worker

        who = f"worker {get_worker().address}"
    except (ImportError, ValueError):
        who = "this worker"
    env = environment()
    check_environment(payload["environment"], env, who)
    if payload.get("cache_dir"):  # the caller's persistent compilation cache, shared by workers
        from ..jax_config import enable_compilation_cache

        enable_compilation_cache(payload["cache_dir"])
    plugins = tuple(payload["plugins"])
    with registry.allow_plugins(True):  # what the client's user allowed, checked by hash
        registry.load_plugins(plugins, expected=payload["plugin_hashes"])
    spec = SweepFile.model_validate(payload["spec"])
    base = validate(payload["base"], "sweep base", plugins)
    cells = tuple(Cell(v, validate(c, f"sweep cell {v}", plugins))
                  for v, c in payload["cells"])
    df, kept = run_chunk(Sweep(spec, base, cells, payload["source"], plugins), cell, start, stop,
                         keep)
    return df, kept, who, env


def run_sweep(sweep: Sweep, out: str | Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, overwrite: bool = False,
              progress: bool = True, max_chunks: int | None = None,
              log: Callable[[str], None] = print, client: Any = None, summary: bool = True,
              label: str = "sweep", environments: dict[str, Any] | None = None,
              figures: bool = True) -> pd.DataFrame | None:
    """Run (or resume) a sweep into ``out``; returns the final table, or None if stopped early.

    ``workers=0`` runs the chunks in this process; ``workers=N`` starts a LocalCluster of N
    processes (default: one per core); ``scheduler`` connects to a running Dask scheduler;
    ``client``: a Dask client to use (kept open: ``ptauv compare`` runs several sweeps on one).
    ``resume`` continues this sweep's results in ``out``; ``overwrite`` replaces ptauv outputs
    there. ``max_chunks`` stops after that many new chunks (used to test interruption).
    ``summary``: write summary.md (``compare`` writes its own report), with its figures and
    report.html unless ``figures=False``; ``label`` names the progress bar. Every chunk
    computed by a Dask worker carries the worker's environment, which must equal this
    process's in what changes results (:func:`ptauv.jax_config.
    check_environment`; a mismatch is a :class:`SweepError`); ``environments`` collects them
    (worker → environment; written to provenance).
    """
    environments = {} if environments is None else environments
    from ..outputs import check_dir, now

    out = Path(out)
    start_time = now()
    check_dir(out, "sweep", overwrite=overwrite, resume=True)
    check_plan(sweep, out)
    lock = client is None  # (a comparison's sweep: covered by the comparison's lock)
    close = None
    if client is None and scheduler:
        # a scheduler given by address: connected, and its workers checked, before anything
        # is created in `out` (a LocalCluster's workers are this machine's own processes, so
        # _run starts one only when there are chunks to compute)
        client, close = dask_client(None, scheduler)
    try:
        if client is not None:
            check_workers(client)
        prepare_out(sweep, out, resume, overwrite, log, lock=lock)
        return _run(sweep, out, client, workers, progress, max_chunks, log,
                    summary and ("figures" if figures else "tables"), label, environments,
                    start_time)
    finally:
        if close is not None:
            close()


def _run(sweep: Sweep, out: Path, client: Any, workers: int | None, progress: bool,
         max_chunks: int | None, log: Callable[[str], None], summary: str | bool, label: str,
         environments: dict[str, Any], start_time: str) -> pd.DataFrame | None:
    """:func:`run_sweep` once ``out`` is prepared: the chunks still to do, in this process
    (no ``client`` and ``workers == 0``), on the client's workers, or on a LocalCluster of
    ``workers`` started here when there are chunks to compute; then the table and
    provenance."""
    from .worker import run_chunk

    fp = sweep.fingerprint()
    chunks = sweep.chunks()
    done = set(done_chunks(sweep, out))
    todo = [c for c in chunks if c not in done]
    if len(todo) < len(chunks):
        log(f"{label}: resuming: {len(chunks) - len(todo)} of {len(chunks)} chunks already "
            "done")
    if max_chunks is not None:
        todo = todo[:max_chunks]
    keep = list(sweep.spec.trajectories)

    def save(cell: int, start: int, df: pd.DataFrame, kept: dict[str, Any]) -> None:
        from ..sim.results import to_netcdf

        reached("chunk.computed", f"{out.name}/c{cell:02d}-s{start:07d}")
        for rid, ds in kept.items():
            atomic_write(out / "trajectories" / f"{rid}.nc", lambda p, ds=ds: to_netcdf(ds, p))
        write_chunk(out, cell, start, df, fp)
        reached("chunk.written", f"{out.name}/c{cell:02d}-s{start:07d}")

    bar = _Bar(len(todo), sum(c[2] - c[1] for c in todo), progress, label)
    stack = contextlib.ExitStack()  # (closes a LocalCluster started here)
    try:
        if not todo:
            pass
        elif client is None and workers == 0:
            for cell, start, stop in todo:
                reached("chunk.start", f"{out.name}/c{cell:02d}-s{start:07d}")
                df, kept = run_chunk(sweep, cell, start, stop, keep)
                save(cell, start, df, kept)
                bar.advance(stop - start)
        else:
            from concurrent.futures import CancelledError

            from dask.distributed import as_completed

            if client is None:
                client, close = dask_client(workers, None)
                stack.callback(close)

            def scatter() -> Any:
                # a list: scattering a dict would scatter its values under its keys as names
                return client.scatter([_payload(sweep)], broadcast=True)[0]

            payload = scatter()
            futs = {client.submit(_chunk_task, payload, c, s, e, keep, pure=False): (c, s, e)
                    for c, s, e in todo}
            mine = environment()
            watch = WorkerWatch(client, log)
            resent = 0
            running = as_completed(futs)
            for fut in running:
                cell, start, stop = futs.pop(fut)
                watch.check()
                try:
                    df, kept, who, env = fut.result()
                    check_environment(mine, env, who)  # the chunk's own fingerprint
                except EnvironmentMismatch as exc:
                    raise SweepError(str(exc)) from None
                except CancelledError:  # its input went with a worker that died: send again
                    if resent >= MAX_RESENDS:
                        raise
                    resent += 1
                    payload = scatter()
                    again = client.submit(_chunk_task, payload, cell, start, stop, keep,
                                          pure=False)
                    futs[again] = (cell, start, stop)
                    running.add(again)
                    continue
                environments[who] = env
                save(cell, start, df, kept)
                bar.advance(stop - start)
    except KeyboardInterrupt:
        bar.close()
        log(f"interrupted: {len(done_chunks(sweep, out))} of {len(chunks)} chunks are saved in "
            f"{out}; rerun the same command with --resume to complete it")
        raise
    finally:
        stack.close()
    bar.close()
    if len(done_chunks(sweep, out)) < len(chunks):
        return None
    table = finalize(sweep, out, log, summary)
    write_provenance_of(sweep, out, start_time, environments)
    return table


def write_provenance_of(sweep: Sweep, out: Path, start: str,
                        environments: dict[str, Any] | None = None) -> None:
    """provenance.json of a sweep directory (written last), with the environment of every
    worker that computed a chunk."""
    from ..outputs import write_provenance

    write_provenance(out, start=start, inputs=sweep.inputs, seeds={"seed": sweep.spec.seed},
                     extra={"sweep_fingerprint": sweep.fingerprint(),
                            "workers": dict(environments or {})})


MAX_RESENDS = 8
"""How many chunks a sweep sends again after their input was lost with a dead worker, before
it gives up (the error then reaches the user; the finished chunks are kept)."""
MAX_CHUNKS = 100_000
"""More chunks than this is refused (each is a task; raise chunk_size)."""


def plan(sweep: Sweep) -> dict[str, float]:
    """What a sweep will compute and write: runs, steps, chunks, memory per chunk (the largest:
    a chunk holding a run named in ``trajectories`` logs the whole batch; the others keep only
    the online metric accumulators, ~1 kB per run) and disk."""
    from ..outputs import log_bytes

    cfg = sweep.base.config
    per_run_log = log_bytes(cfg)
    per_run = 3 * per_run_log if sweep.spec.trajectories else 4096.0
    return {"runs": sweep.n_runs, "steps": float(sweep.n_runs) * cfg.n_steps,
            "chunks": sweep.n_chunks,
            "chunk_memory": sweep.batch_size * per_run,
            "disk": sweep.n_runs * 1500.0 + len(sweep.spec.trajectories) * per_run_log}


def check_plan(sweep: Sweep, out: Path) -> None:
    """Refuse a sweep that would not fit (too many chunks, memory per chunk, disk)."""
    from ..outputs import BudgetError, check_budget

    p = plan(sweep)
    if p["chunks"] > MAX_CHUNKS:
        raise SweepError(f"{sweep.source}: {p['chunks']:,} chunks of chunk_size = "
                         f"{sweep.spec.chunk_size} runs is more than the {MAX_CHUNKS:,} ptauv "
                         "schedules; raise chunk_size")
    try:
        check_budget(f"sweep {sweep.spec.name}", p["chunk_memory"], p["disk"], out)
    except BudgetError as exc:
        raise SweepError(str(exc)) from None


def sweep(path: str | Path, out: str | Path, **kwargs: Any) -> pd.DataFrame | None:
    """Load the sweep file at ``path`` and run it into ``out`` (see :func:`run_sweep`)."""
    from .sampling import load_sweep

    return run_sweep(load_sweep(path), out, **kwargs)


def finalize(sweep: Sweep, out: Path, log: Callable[[str], None] = print,
             summary: bool | str = True) -> pd.DataFrame:
    """Concatenate the chunks in order into runs.parquet (+ CSV) and write the summary
    (``summary``: True or ``"figures"``, with its figures; ``"tables"``, without; False:
    none)."""
    table = read_table(sweep, out)
    reached("table.write", str(out.name))
    atomic_write(out / "runs.parquet", lambda p: table.to_parquet(p, index=False))
    atomic_write(out / "runs.csv", lambda p: table.to_csv(p, index=False))
    if summary:
        from .report import write_summary

        write_summary(sweep, table, out, log=log, figures=summary != "tables")
        log(f"wrote {out / 'runs.parquet'} ({len(table)} runs) and {out / 'summary.md'}")
    return table


def run_one(sweep: Sweep, run_id: str, out: str | Path, overwrite: bool = False) -> Any:
    """Re-run one run of a sweep alone (``--only ID``): its expanded scenario file, results,
    metrics, figures and provenance under ``out/only/ID`` (a diverged run is written too, its
    failure in the metrics)."""
    import dataclasses

    from ..outputs import output_dir
    from ..runner import run_and_write

    cell, sample = sweep.parse_id(run_id)
    spec = sweep.scenario(cell, sample)
    target = Path(out) / "only" / run_id
    scenario_file = target / f"{run_id}.toml"
    with output_dir(target, "run", overwrite=overwrite, extra=[scenario_file.name]):
        scenario_file.write_text(spec.to_toml())
        spec = dataclasses.replace(spec, inputs=(str(scenario_file), *sweep.inputs))
        return run_and_write(spec, target)


class _Bar:
    """A rich progress bar of chunks with runs/s and time left (no-op when disabled)."""

    def __init__(self, n_chunks: int, n_runs: int, show: bool, label: str = "sweep") -> None:
        self.prog = None
        if show and n_chunks:
            from rich.markup import escape
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.prog = Progress(TextColumn(escape(label)), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("runs · {task.fields[chunks]} chunks ·"),
                                 TextColumn("{task.fields[rate]}"), TimeElapsedColumn(),
                                 TextColumn("elapsed ·"), TimeRemainingColumn(),
                                 TextColumn("left"))
            self.prog.start()
            self.n_chunks = n_chunks
            self.chunks_done = 0
            self.task = self.prog.add_task("sweep", total=n_runs, rate="",
                                           chunks=f"0/{n_chunks}")
            self._t0 = time.perf_counter()
            self._done = 0

    def advance(self, runs: int) -> None:
        if self.prog is None:
            return
        self._done += runs
        self.chunks_done += 1
        rate = self._done / max(time.perf_counter() - self._t0, 1e-9)
        self.prog.update(self.task, advance=runs, rate=f"{rate:.1f} runs/s",
                         chunks=f"{self.chunks_done}/{self.n_chunks}")

    def close(self) -> None:
        if self.prog is not None:
            self.prog.stop()
            self.prog = None


__all__ = ["run_sweep", "sweep", "finalize", "run_one", "sweep_from_dict"]
