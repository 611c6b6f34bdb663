"""Monte Carlo sweeps of the predefined-time guarantee, split by job: the file
(:mod:`.spec`), sampling onto stacked scenarios (:mod:`.sampling`), one chunk in a worker
(:mod:`.worker`), the Dask driver (:mod:`.driver`), Parquet storage (:mod:`.storage`) and the
summary (:mod:`.report`). See ``docs/sweeps.md``."""

from .driver import finalize, run_one, run_sweep, sweep
from .sampling import Sweep, load_sweep, sweep_from_dict
from .spec import SweepError, SweepFile
from .worker import run_chunk

__all__ = ["SweepError", "SweepFile", "Sweep", "sweep", "load_sweep", "sweep_from_dict",
           "run_sweep", "run_chunk", "run_one", "finalize"]
