"""What a job leaves besides its results: the size checks before it starts (memory, disk) and
``provenance.json``, written last (versions, inputs' SHA-256, seeds, command, times, files)."""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import platform
import shutil
import subprocess
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from . import ownership
from .phases import reached

PROVENANCE = "provenance.json"


class BudgetError(ValueError):
    """A job whose results would not fit in memory or on disk."""


def available_memory() -> int | None:
    """Available physical memory [bytes], if the OS says."""
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def free_disk(out: Path) -> int:
    parent = Path(out)
    while not parent.exists():
        parent = parent.parent
    return shutil.disk_usage(parent).free


def human(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    return f"{n:.1f} TB"


LOGGED_VARIABLES = 16
"""Variables a run logs (η, ν, the inputs, disturbances and controller internals), counted
generously for the size estimates."""


def logged_instants(cfg: object) -> int:
    """Instants a run with this :class:`~ptauv.sim.SimConfig` logs (t = 0 included)."""
    return cfg.n_steps // cfg.log_every + 1  # type: ignore[attr-defined]


def log_bytes(cfg: object) -> float:
    """In-memory size of one run's logs [bytes]: instants × variables × 5 components × 8."""
    return logged_instants(cfg) * LOGGED_VARIABLES * 5 * 8.0


def check_budget(what: str, memory: float, disk: float, out: Path) -> None:
    """Refuse a job whose results would not fit in memory or on disk, with the numbers."""
    mem = available_memory()
    if mem is not None and memory > 0.8 * mem:
        raise BudgetError(f"{what} needs about {human(memory)} of memory for its results, more "
                          f"than the {human(mem)} available; log less often (log_interval), "
                          "shorten t_final or use smaller chunks")
    free = free_disk(out)
    if disk > 0.95 * free:
        raise BudgetError(f"{what} would write about {human(disk)} to {out}, more than the "
                          f"{human(free)} free there")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        r = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                           text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    if r.returncode != 0:
        return None
    return r.stdout.strip() or None


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def write_provenance(out: Path, *, start: str, command: Sequence[str] | None = None,
                     inputs: Iterable[str] = (), seeds: Mapping[str, Any] | None = None,
                     extra: Mapping[str, Any] | None = None) -> Path:
    """Write ``out/provenance.json`` — call it last: ptauv and git versions, Python, JAX, the
    device, ``XLA_FLAGS``, ``OPENBLAS_CORETYPE`` and the kernels each loaded OpenBLAS reports
    (:mod:`ptauv.blas_kernels`), seeds, SHA-256 of every input file (presets by name), the
    command line, start and end time, and the files written (after waiting for those that
    helper processes write: :func:`ptauv.background.wait`)."""
    import jax
    import jaxlib

    from . import __version__, background
    from .blas_kernels import loaded_cores
    from .registry import plugin_hashes

    background.wait()
    reached("provenance.write", str(Path(out).name))
    ownership.settle(out)  # what the command and its helpers wrote, before it is listed

    hashes: dict[str, str] = {}
    for spec in inputs:
        if spec.startswith("preset:"):
            from importlib import resources

            text = (resources.files("ptauv") / "presets" / f"{spec[7:]}.toml").read_bytes()
            hashes[spec] = hashlib.sha256(text).hexdigest()
        elif Path(spec).is_file():
            hashes[str(Path(spec).resolve())] = sha256(Path(spec))
    dev = jax.devices()[0]
    files = sorted(str(p.relative_to(out)) for p in Path(out).rglob("*")
                   if p.is_file() and p.name != PROVENANCE)
    doc = {
        "ptauv_version": __version__,
        "git_commit": _git_commit(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "XLA_FLAGS": os.environ.get("XLA_FLAGS", ""),
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", ""),
        "openblas_cores": loaded_cores(),
        "device": f"{dev.platform}: {dev.device_kind}",
        "command": list(command if command is not None else sys.argv),
        "inputs_sha256": hashes,
        "plugins_sha256": plugin_hashes(),
        "seeds": dict(seeds or {}),
        "start": start,
        "end": now(),
        "outputs": files,
        **dict(extra or {}),
    }
    path = Path(out) / PROVENANCE
    tmp = path.with_name(f".{PROVENANCE}.tmp")
    ownership.pending(tmp)
    tmp.write_text(json.dumps(doc, indent=2))
    os.replace(tmp, path)
    ownership.wrote(path)
    return path
