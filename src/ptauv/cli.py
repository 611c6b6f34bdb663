"""ptauv command-line interface (typer)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

app = typer.Typer(help="Predefined-time fault-tolerant AUV trajectory tracking (ptauv).",
                  no_args_is_help=True, add_completion=False)
console = Console()


@app.command()
def version() -> None:
    """Print the ptauv, JAX and NumPy versions."""
    import jax
    import numpy as np

    from . import __version__

    console.print(f"ptauv {__version__} (jax {jax.__version__}, numpy {np.__version__}, "
                  f"backend {jax.default_backend()})")


@app.command()
def demo(out: Annotated[Path, typer.Option("--out", help="output directory")] = Path("out/demo"),
         t_final: Annotated[float, typer.Option(help="horizon [s]")] = 60.0) -> None:
    """Computed-torque PD on the paper's spiral from initial state 1 (no faults): NetCDF + CSV."""
    from . import ActuatorParams, FaultSchedule, Scenario, SimConfig, simulate
    from .results import to_csv, to_netcdf

    scn = Scenario(actuator=ActuatorParams(fault=FaultSchedule.healthy()))
    ds = simulate(scn, SimConfig(t_final=t_final), name="pd_demo")
    to_netcdf(ds, out / "pd_demo.nc")
    to_csv(ds, out / "pd_demo.csv")
    err = abs(ds.eta_e.isel(time=-1)).values
    console.print(f"final |η_e| = {err}  ->  {out}/pd_demo.nc, .csv")


def main() -> None:  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
