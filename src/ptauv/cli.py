"""ptauv command-line interface (typer).

The command (not the library) switches on JAX's persistent compilation cache, so a second
invocation does not compile the closed loop again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(help="Predefined-time fault-tolerant AUV trajectory tracking (ptauv).",
                  no_args_is_help=True, add_completion=False)
console = Console()
err_console = Console(stderr=True)

OutOpt = Annotated[Path, typer.Option("--out", "-o", help="output directory")]
TFinalOpt = Annotated[float | None, typer.Option(
    "--t-final", help="override the horizon [s] (e.g. a short smoke run)", min=0.001)]


@app.callback()
def _main() -> None:
    """Predefined-time fault-tolerant AUV trajectory tracking (ptauv)."""
    from ._config import enable_compilation_cache

    enable_compilation_cache()


def _fail(msg: str) -> None:
    err_console.print(f"[bold red]error:[/] {msg}", highlight=False)
    raise typer.Exit(code=2)


@app.command()
def version() -> None:
    """Print the ptauv, JAX and NumPy versions."""
    import jax
    import numpy as np

    from . import __version__

    console.print(f"ptauv {__version__} (jax {jax.__version__}, numpy {np.__version__}, "
                  f"backend {jax.default_backend()})")


@app.command()
def scenarios() -> None:
    """List the preset scenarios shipped with ptauv."""
    from .scenario import load_scenario, preset_names

    for name in preset_names():
        sf = load_scenario(name)
        console.print(f"[bold]{name}[/]  controller={sf.controller.kind} "
                      f"observer={sf.observer.kind} aux={sf.controller.aux}")
        console.print(f"    {sf.description}", highlight=False)


@app.command()
def show(scenario: Annotated[str, typer.Argument(help="preset name or TOML file")]) -> None:
    """Print the fully resolved scenario that would run (TOML, every key, validated as
    ``run`` validates it)."""
    from .scenario import ScenarioError, load_scenario

    try:
        sf = load_scenario(scenario)
    except ScenarioError as exc:
        _fail(str(exc))
    typer.echo(sf.to_toml(), nl=False)  # raw: valid TOML, never wrapped


@app.command()
def run(scenario: Annotated[str, typer.Argument(help="preset name or TOML scenario file")],
        out: OutOpt = Path("out/run"), t_final: TFinalOpt = None) -> None:
    """Simulate one scenario: DIR/results/NAME.nc + .csv, DIR/metrics.json, DIR/figures/."""
    from .runner import run_and_write
    from .scenario import ScenarioError, load_scenario
    from .sim.results import SimulationDiverged

    try:
        sf = load_scenario(scenario)
        with console.status(f"simulating {sf.name} …"):
            r = run_and_write(sf, out, t_final)
    except (ScenarioError, SimulationDiverged) as exc:
        _fail(str(exc))
    m = r.metrics
    peaks = ", ".join(f"{x:.3g}" for x in m["max_abs_tau_commanded"])
    bound = "no bound" if m["bound_s"] is None else f"bound {m['bound_s']:g} s"
    console.print(f"{r.name}: overall settling {m['settling_time_overall_s']} s "
                  f"({bound}), max|τ_c| per DOF [{peaks}]")
    console.print(f"wrote {out}/metrics.json, {out}/results/, {out}/figures/")


@app.command()
def reproduce(case: Annotated[str, typer.Argument(help="case1, case2 or all")],
              out: OutOpt = Path("out/case1"), t_final: TFinalOpt = None,
              progress: Annotated[bool, typer.Option(help="show a progress bar")] = True
              ) -> None:
    """Reproduce a case of the paper: figures, results, metrics.json and report.md."""
    from .reproduce import CASES
    from .reproduce import reproduce as run_case

    if case not in CASES:
        _fail(f"unknown case '{case}': choose one of {', '.join(CASES)}")
    doc = run_case(case, out, t_final=t_final, progress=progress, log=console.print)
    runs = ([m for d in doc["cases"].values() for m in d["runs"]] if case == "all"
            else doc["runs"])
    table = Table("run", "observer", "aux", "bound [s]", "settled [s]", "within bound",
                  "max|τ_c| sway [N]")
    table.columns[0].no_wrap = True
    for m in runs:
        st = m["settling_time_overall_s"]
        b = m["bound_s"]
        table.add_row(m["name"], m["observer"], m["aux"],
                      "no bound" if b is None else f"{b:.3g}",
                      "never" if st is None else f"{st:.3g}",
                      "no bound" if b is None else str(m["settled_within_bound"]),
                      f"{m['max_abs_tau_commanded'][1]:.0f}")
    console.print(table)
    console.print(f"report: {out}/report.md")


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
) -> None:
    """Monte Carlo sweep: chunked vmapped batches on Dask, resumable Parquet results, summary."""
    from .scenario import ScenarioError
    from .sweep import SweepError, load_sweep, run_one, run_sweep

    try:
        sw = load_sweep(sweep_file)
        if only:
            r = run_one(sw, only, out)
            b = r.metrics["bound_s"]
            console.print(f"{only}: overall settling {r.metrics['settling_time_overall_s']} s "
                          f"({'no bound' if b is None else f'bound {b:g} s'}); wrote "
                          f"{out}/only/{only}/")
            return
        console.print(f"sweep {sw.spec.name}: {sw.n_runs} runs in {len(sw.chunks())} chunks "
                      f"({len(sw.cells)} grid cell(s))")
        table = run_sweep(sw, out, workers=workers, scheduler=scheduler, resume=resume,
                          progress=progress, log=console.print)
    except (SweepError, ScenarioError) as exc:
        _fail(str(exc))
    except KeyboardInterrupt:
        raise typer.Exit(code=130) from None
    if table is not None:
        bounded = table[table["bound_s"].notna()]
        frac = (f"{bounded['within_bound'].astype(float).mean():.3f} of {len(bounded)} runs "
                "settled within their bound" if len(bounded) else "no bound")
        console.print(f"{frac}; summary: {out}/summary.md")


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
