"""The commands that run or show scenarios: version, scenarios, show, blocks, run, reproduce,
thrusters."""

from __future__ import annotations

import contextlib
import math
from pathlib import Path
from typing import Annotated

import typer

from .common import (
    AllowPluginsOpt,
    OutOpt,
    OverwriteOpt,
    PluginOpt,
    TFinalOpt,
    app,
    consent,
    console,
    fail,
    guard,
    pin,
    plan_run,
    say,
)


@app.command()
def version() -> None:
    """Print the ptauv, JAX and NumPy versions."""
    import jax
    import numpy as np

    from .. import __version__

    console.print(f"ptauv {__version__} (jax {jax.__version__}, numpy {np.__version__}, "
                  f"backend {jax.default_backend()})")


@app.command()
def scenarios() -> None:
    """List the preset scenarios shipped with ptauv."""
    from ..preset_index import preset_names, summary

    rows = {name: summary(name) for name in preset_names()}
    with guard(None) if None in rows.values() else contextlib.nullcontext():
        for name, row in rows.items():
            if row is None:  # only the full loader can tell (JAX and the block declarations)
                from ..scenario import load_scenario

                sf = load_scenario(name)
                row = {"controller": sf.controller.kind, "observer": sf.observer.kind,
                       "aux": sf.controller.aux, "description": sf.description}
            say(f"{name}  controller={row['controller']} observer={row['observer']} "
                f"aux={row['aux']}")
            say(f"    {row['description']}")


@app.command()
def show(scenario: Annotated[str, typer.Argument(help="preset name or TOML file")],
         allow_plugins: AllowPluginsOpt = False, plugin: PluginOpt = None) -> None:
    """Print the fully resolved scenario that would run (TOML, every key; validated as run does)."""
    with guard(None, jax=False), consent(allow_plugins, plugin):  # validates, compiles nothing
        from ..scenario import load_scenario

        sf = load_scenario(scenario)
        typer.echo(sf.to_toml(), nl=False)  # raw: valid TOML, never wrapped


@app.command()
def blocks(kind: Annotated[str | None, typer.Argument(
        help="controller, observer, aux, sensor, reference or disturbance (default: all)")
        ] = None) -> None:
    """List every registered block (built-in, installed and plugin) with its file keys,
    defaults, units, ranges and how studies may vary them."""
    with guard(None, jax=False):
        from ..catalog import describe

        typer.echo(describe(kind))


@app.command()
def run(scenario: Annotated[str, typer.Argument(help="preset name or TOML scenario file")],
        out: OutOpt = Path("out/run"), t_final: TFinalOpt = None,
        overwrite: OverwriteOpt = False,
        figures: Annotated[str, typer.Option(
            help="figure formats: png,svg | png | svg | none")] = "png,svg",
        allow_plugins: AllowPluginsOpt = False, plugin: PluginOpt = None) -> None:
    """Simulate one scenario: results (NetCDF, CSV), metrics.json, figures, provenance.json."""
    with guard(out, helpers=1 if figures in ("png,svg", "png", "svg") else 0), \
            consent(allow_plugins, plugin):
        from rich.markup import escape

        from ..outputs import check_dir, output_dir
        from ..runner import FIGURE_CHOICES, run_and_write, with_horizon
        from ..scenario import load_scenario

        if figures not in FIGURE_CHOICES:
            fail(f"--figures {figures!r}: allowed {' | '.join(FIGURE_CHOICES)}")
        pin()
        sf = with_horizon(load_scenario(scenario), t_final)
        check_dir(out, "run", overwrite=overwrite)
        plan_run(sf, out)
        with output_dir(out, "run", overwrite=overwrite), \
                console.status(escape(f"simulating {sf.name} …")):
            r = run_and_write(sf, out, figures=FIGURE_CHOICES[figures])
        m = r.metrics
        peaks = ", ".join("nan" if x is None else f"{x:.3g}" for x in m["max_abs_tau_commanded"])
        bound = "no bound" if m["bound_s"] is None else f"bound {m['bound_s']:g} s"
        st = m["settling_time_overall_s"]
        settle = "never settles" if st is None else f"overall settling {st:g} s"
        say(f"{r.name}: {settle} ({bound}), max|τ_c| per DOF [{peaks}]")
        wrote = [f"{out}/metrics.json", f"{out}/results/"] + (
            [f"{out}/figures/"] if FIGURE_CHOICES[figures] else [])
        say("wrote " + ", ".join(wrote))
        if r.failure:
            fail(f"{r.failure}; the outputs up to then are in {out} (status recorded in "
                  "metrics.json)", code=1)


@app.command()
def reproduce(case: Annotated[str, typer.Argument(
        help="case1, case2, all, robustness or bluerov2")],
              out: OutOpt = Path("out/case1"), t_final: TFinalOpt = None,
              progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
              overwrite: OverwriteOpt = False) -> None:
    """Reproduce a case of the paper: figures, results, metrics.json, report.md, provenance."""
    from rich.table import Table
    from rich.text import Text

    with guard(out, helpers=2 if case in ("case1", "case2", "all") else 0):
        from ..outputs import check_dir, output_dir
        from ..reproduce import CASES, presets
        from ..reproduce import reproduce as run_case
        from ..reproduce.common import load_presets

        if case == "robustness":
            from ..reproduce.robustness import run_robustness

            with output_dir(out, "robustness", overwrite=overwrite):
                run_robustness(out, t_final=t_final, progress=progress, log=say)
            say(f"report: {out}/robustness.md")
            return
        if case == "bluerov2":
            from ..reproduce.bluerov2 import run_bluerov2

            with output_dir(out, "bluerov2", overwrite=overwrite):
                run_bluerov2(out, t_final=t_final, progress=progress, log=say)
            say(f"report: {out}/report.md")
            return
        if case not in CASES:
            fail(f"unknown case '{case}': choose one of {', '.join(CASES)}, robustness, "
                 "bluerov2")
        pin()
        load_presets(presets(case), t_final)  # validate the override before anything runs
        check_dir(out, "reproduce", overwrite=overwrite)
        with output_dir(out, "reproduce", overwrite=overwrite):
            doc = run_case(case, out, t_final=t_final, progress=progress, log=say)
        runs = ([m for d in doc["cases"].values() for m in d["runs"]] if case == "all"
                else doc["runs"])
        table = Table("run", "observer", "aux", "bound [s]", "settled [s]", "within bound",
                      "max|τ_c| sway [N]")
        table.columns[0].no_wrap = True
        for m in runs:
            st = m["settling_time_overall_s"]
            b = m["bound_s"]
            cells = (m["name"], m["observer"], m["aux"],
                     "no bound" if b is None else f"{b:.3g}",
                     "never" if st is None else f"{st:.3g}",
                     "no bound" if b is None else str(m["settled_within_bound"]),
                     f"{m['max_abs_tau_commanded'][1]:.0f}")
            table.add_row(*(Text(c) for c in cells))  # printed as written, whatever the names
        console.print(table)
        say(f"report: {out}/report.md")


@app.command("thrusters")
def thrusters_cmd(
    layout: Annotated[str, typer.Argument(help="shipped layout name (auv8) or layout TOML file")],
    failures: Annotated[int, typer.Option(
        help="also analyse every failure of up to this many thrusters", min=0, max=3)] = 2,
    tau_max: Annotated[str | None, typer.Option(
        "--tau-max", help="the box to analyse, one value per DOF, comma-separated [N, N·m] "
        "(default: the layout file's tau_max, else the paper's τ_max)")] = None,
) -> None:
    """Allocation matrix, rank, attainability λ* and per-DOF intercepts, healthy and after
    every single and double thruster failure (box: the layout's tau_max or the paper's τ_max;
    a 6-DOF layout, dofs = 6, includes its roll row)."""
    with guard(None, jax=False):  # NumPy and SciPy only: no JAX import (issue 23)
        from ..layout_file import load_layout, render_layout
        from ..model.thrusters import ThrusterError
        from ..paper import PAPER_TAU_MAX

        lay = load_layout(layout)
        if tau_max is not None:
            try:
                box = [float(v) for v in tau_max.split(",")]
            except ValueError:
                raise ThrusterError(f"--tau-max = {tau_max!r}: comma-separated numbers, one "
                                    f"per DOF ({lay.n_dof})") from None
            if len(box) != lay.n_dof or not all(math.isfinite(b) and b > 0 for b in box):
                raise ThrusterError(f"--tau-max = {tau_max!r}: {lay.n_dof} finite values > 0, "
                                    "one per DOF of the layout")
        elif lay.tau_max is not None:
            box = list(lay.tau_max)
        elif lay.n_dof == 5:
            box = list(PAPER_TAU_MAX)  # ActuatorParams' default
        else:
            raise ThrusterError(f"layout {layout} is for {lay.n_dof} DOFs and names no box: "
                                "give --tau-max (one value per DOF) or tau_max in the file")
        typer.echo(render_layout(layout, lay, box, failures))
