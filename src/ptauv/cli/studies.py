"""The study commands: sweep, compare, falsify, tune."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from .common import (
    AllowPluginsOpt,
    OutOpt,
    OverwriteOpt,
    PluginOpt,
    app,
    consent,
    fail,
    guard,
    say,
    setup_jax,
)


@app.command("sweep")
def sweep_cmd(
    sweep_file: Annotated[Path, typer.Argument(help="sweep TOML file")],
    out: OutOpt = Path("out/sweep"),
    workers: Annotated[int | None, typer.Option(
        help="LocalCluster worker processes (default: one per core; 0 = in this process)",
        min=0)] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")] = None,
    resume: Annotated[bool, typer.Option(help="complete an interrupted sweep in --out")] = False,
    only: Annotated[str | None, typer.Option(
        help="re-run one run id alone (writes DIR/only/ID/ with its scenario file)")] = None,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    overwrite: OverwriteOpt = False,
    allow_plugins: AllowPluginsOpt = False,
    plugin: PluginOpt = None,
    figures: Annotated[bool, typer.Option(
        help="write the summary's figures and report.html (--no-figures: summary.md's tables "
             "alone)")] = True,
) -> None:
    """Monte Carlo sweep: chunked vmapped batches on Dask, resumable Parquet results, summary."""
    with guard(out, study=True), consent(allow_plugins, plugin):
        from ..outputs import check_dir, human
        from ..sweep import load_sweep, run_one, run_sweep
        from ..sweep.driver import plan

        sw = load_sweep(sweep_file)
        if only:
            r = run_one(sw, only, out, overwrite=overwrite)
            b = r.metrics["bound_s"]
            st = r.metrics["settling_time_overall_s"]
            say(f"{only}: {'never settles' if st is None else f'overall settling {st:g} s'} "
                 f"({'no bound' if b is None else f'bound {b:g} s'}); wrote {out}/only/{only}/")
            if r.failure:
                fail(f"{r.failure} (as in the sweep's table); outputs in {out}/only/{only}",
                      code=1)
            return
        check_dir(out, "sweep", overwrite=overwrite, resume=True)
        p = plan(sw)
        say(f"sweep {sw.spec.name}: {sw.n_runs:,} runs in {sw.n_chunks:,} chunks "
             f"({len(sw.cells)} grid cell(s)); {p['steps']:,.0f} RK4 steps; about "
             f"{human(p['chunk_memory'])} of memory per chunk and {human(p['disk'])} of "
             "results")
        table = run_sweep(sw, out, workers=workers, scheduler=scheduler, resume=resume,
                          overwrite=overwrite, progress=progress, log=say, figures=figures)
        if table is not None:
            from ..sweep.report import within_fraction

            bounded = table[table["bound_s"].notna()]
            frac = "no bound"
            if len(bounded):
                mean, lo, hi = within_fraction(bounded)
                frac = (f"a fraction {mean:.3f} of the {len(bounded)} runs settled within their "
                        f"bound (95 % "
                        f"interval [{lo:.3f}, {hi:.3f}])")
            say(f"{frac}; summary: {out}/summary.md" + _html(out))


@app.command("compare")
def compare_cmd(
    compare_file: Annotated[Path, typer.Argument(help="compare TOML file")],
    out: OutOpt = Path("out/compare"),
    workers: Annotated[int | None, typer.Option(
        help="LocalCluster worker processes (default: one per core; 0 = in this process)",
        min=0)] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="address of a running Dask scheduler, e.g. tcp://10.0.0.5:8786")] = None,
    resume: Annotated[bool, typer.Option(help="complete an interrupted comparison")] = False,
    figures: Annotated[bool, typer.Option(help="write the figures")] = True,
    progress: Annotated[bool, typer.Option(help="show progress bars")] = True,
    overwrite: OverwriteOpt = False,
    allow_plugins: AllowPluginsOpt = False,
    plugin: PluginOpt = None,
) -> None:
    """Compare controllers over scenarios (Monte Carlo optional): table, ranking, figures."""
    with guard(out, study=True), consent(allow_plugins, plugin):
        from ..compare import load_compare, plan, run_compare
        from ..outputs import check_dir, human

        cmp = load_compare(compare_file)
        check_dir(out, "compare", overwrite=overwrite, resume=True)
        p = plan(cmp)
        say(f"compare {cmp.spec.name}: {len(cmp.controllers)} controllers × "
             f"{len(cmp.scenarios)} scenarios = {p['runs']:,} runs in {p['chunks']:,} chunks; "
             f"{p['steps']:,.0f} RK4 steps; about {human(p['chunk_memory'])} of memory per "
             "chunk")
        run_compare(cmp, out, workers=workers, scheduler=scheduler, resume=resume,
                    overwrite=overwrite, progress=progress, figures=figures, log=say)
        say(f"table: {out}/table.md; report: {out}/report.md" + _html(out))


def _html(out: Any) -> str:
    """`` and report.html`` when the study wrote its explorable page (docs/report_html.md)."""
    return f" and {out}/report.html" if (Path(out) / "report.html").is_file() else ""


@app.command("falsify")
def falsify_cmd(
    falsify_file: Annotated[Path, typer.Argument(help="falsification TOML file")],
    out: OutOpt = Path("out/falsify"),
    figures: Annotated[bool, typer.Option(help="write the figures")] = True,
    overwrite: OverwriteOpt = False,
    allow_plugins: AllowPluginsOpt = False,
    plugin: PluginOpt = None,
) -> None:
    """Search for the worst case of a predefined-time claim (gradient ascent through the
    simulator, then CMA-ES) and compare it with a Monte Carlo sweep of the same cost."""
    with guard(out), consent(allow_plugins, plugin):
        from ..falsify import load_falsify, run_falsify
        from ..outputs import check_dir, release

        fz = load_falsify(falsify_file)
        check_dir(out, "falsify", overwrite=overwrite)
        dims = ", ".join(d.name for d in fz.dims)
        say(f"falsify {fz.spec.name}: {fz.spec.objective.kind} over {len(fz.dims)} "
             f"coordinates ({dims}); budget {fz.spec.budget} simulations, batch "
             f"{fz.spec.batch}")
        s = run_falsify(fz, out, overwrite=overwrite, figures=figures, log=say)
        release(out)
        b = s["search_best"]["objective"] if s["search_best"] else float("nan")
        say(f"search worst {b:.6g}, Monte Carlo worst "
             f"{s['monte_carlo_best']['objective']:.6g}; "
             + ("claim FALSIFIED; " if s["falsified"] else "")
             + f"worst case: {out}/worst.toml; report: {out}/report.md" + _html(out))


@app.command("tune")
def tune_cmd(
    tune_file: Annotated[Path, typer.Argument(help="tuning TOML file")],
    out: OutOpt = Path("out/tune"),
    figures: Annotated[bool, typer.Option(help="write the figures")] = True,
    overwrite: OverwriteOpt = False,
    allow_plugins: AllowPluginsOpt = False,
    plugin: PluginOpt = None,
) -> None:
    """Tune a predefined-time controller's gains by gradient descent through the simulator
    (T_c kept), on training scenarios; validate on held-out ones; write the tuned preset."""
    with guard(out), consent(allow_plugins, plugin):
        from ..outputs import check_dir, release
        from ..tune import load_tune, run_tune

        tn = load_tune(tune_file)
        check_dir(out, "tune", overwrite=overwrite)
        sp = tn.spec
        say(f"tune {sp.name}: {tn.sweep.base.scenario.controller.kind} gains "
             f"{', '.join(tn.names)}; {sp.train} training + {sp.held_out} held-out "
             f"scenarios, {sp.steps} steps")
        s = run_tune(tn, out, overwrite=overwrite, figures=figures, log=say)
        release(out)
        held = {r["gains"]: r["cost"] for r in s["table"] if r["set"] == "held_out"}
        say(f"held-out cost {held['paper']:.4g} (paper gains) → {held['tuned']:.4g} "
             f"(tuned); preset: {out}/preset.toml; report: {out}/report.md")


@app.command("worker")
def worker_cmd(
    scheduler: Annotated[str, typer.Argument(help="the Dask scheduler, e.g. tcp://10.0.0.5:8786")],
    nworkers: Annotated[int, typer.Option(help="worker processes to start", min=1)] = 1,
    timeout: Annotated[float, typer.Option(
        help="seconds to wait for the scheduler to answer before refusing", min=0.1,
        max=600)] = 10.0,
) -> None:
    """Start Dask workers for a scheduler with ptauv's settings (XLA flags set before JAX
    starts, float64), so sweeps and comparisons computed there equal this machine's own:
    `dask worker SCHEDULER --preload ptauv.dask_preload --nthreads 1`. A malformed address, or
    one where no scheduler answers within --timeout, is refused (exit 2)."""
    import subprocess
    import sys

    from ..sweep.cluster import reach_scheduler

    try:
        reach_scheduler(scheduler, timeout)
    except ValueError as exc:
        fail(f"ptauv worker {exc}")

    from ..isolation import SAFE_FLAGS, child_environ

    setup_jax(study=True)  # the study commands' XLA flags, in the environment the workers inherit
    # -P and PYTHONSAFEPATH: neither the worker nor the processes it starts import anything
    # from the working folder (ptauv.isolation)
    cmd = [sys.executable, *SAFE_FLAGS, "-m", "distributed.cli.dask_worker", scheduler,
           "--nthreads", "1", "--nworkers", str(nworkers), "--preload", "ptauv.dask_preload",
           "--no-dashboard"]
    say("starting: " + " ".join(cmd[2 + len(SAFE_FLAGS):]))
    try:
        code = subprocess.call(cmd, env=child_environ())  # XLA_FLAGS inherited
    except KeyboardInterrupt:
        code = 130
    raise typer.Exit(code=code)
