"""The design rules: one definition per block, defaults that agree everywhere, a core that does
not depend on the shell, CF metadata on results."""

from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

import ptauv
from ptauv import registry
from ptauv.blocks import Option, Param, fields_of
from ptauv.scenario import load_scenario, parse_scenario
from ptauv.schema import block_model


def test_empty_file_is_the_default_scenario():
    spec = parse_scenario({})
    assert spec.scenario.to_dict() == ptauv.Scenario().to_dict()
    assert spec.config == ptauv.SimConfig()
    assert spec.config.log_interval == 0.01
    assert type(spec.controller).kind == "smc" and type(spec.observer).kind == "paper"
    np.testing.assert_allclose(spec.scenario.eta0, ptauv.PAPER_ETA0_IC1)


def _all_block_classes():
    from ptauv.model import ActuatorParams, FaultSchedule, VehicleParams

    classes = [VehicleParams, ActuatorParams, FaultSchedule, ptauv.SimConfig,
               ptauv.MetricsConfig]
    for kind in ("controller", "observer", "reference", "disturbance"):
        classes += [cls for _, cls in registry.items(kind)]
    return classes


@pytest.mark.parametrize("cls", _all_block_classes(), ids=lambda c: c.__name__)
def test_file_schema_is_derived_from_the_block(cls):
    model = block_model(cls)
    for name, spec in fields_of(cls):
        assert name in model.model_fields, name
        if isinstance(spec, (Param, Option)):
            default = model.model_fields[name].default
            want = spec.default
            if isinstance(want, tuple):  # a file's lists: a vector, or a matrix's rows
                want = [list(v) if isinstance(v, tuple) else v for v in want]
            assert default == want, name
    extra = set(model.model_fields) - {n for n, _ in fields_of(cls)} - {"kind"}
    assert extra == set(getattr(cls, "file_inputs", {})), extra


def test_a_range_declared_on_a_block_is_the_file_rule():
    """The k < 1 bound of FaultSchedule is written once: Python and file refuse the same value,
    both naming the allowed range."""
    from ptauv import FaultSchedule, ParameterError
    from ptauv.scenario import ScenarioError

    with pytest.raises(ParameterError, match="0 ≤ k < 1"):
        FaultSchedule(k=(0.2, 1.0, 0, 0, 0))
    with pytest.raises(ScenarioError, match=r"actuator\.fault\.k\.1 = 1\.0.*0 ≤ k < 1"):
        parse_scenario({"actuator": {"fault": {"k": [0.2, 1.0, 0, 0, 0]}}})


def test_show_prints_the_values_that_run():
    spec = load_scenario("case1_ic1_tc20")
    text = spec.to_toml()
    assert "T_c" not in tomllib.loads(text)["controller"]
    assert f"T_s = {40 / 3!r}" in text and f"T_f = {20 / 3!r}" in text
    assert "schema_version = 1" in text
    c2 = load_scenario("case2_ic1_tc20").to_toml()
    assert "T_c1 = 14.142135623730951" in c2


def test_schema_version():
    from ptauv.scenario import ScenarioError

    assert parse_scenario({"schema_version": 1}).name == "scenario"
    with pytest.raises(ScenarioError, match="schema_version = 2"):
        parse_scenario({"schema_version": 2})


def test_controller_interface_is_explicit():
    from ptauv import Controller, Observer

    for _, cls in registry.items("controller"):
        assert issubclass(cls, Controller)
    for _, cls in registry.items("observer"):
        assert issubclass(cls, Observer)
    with pytest.raises(TypeError):  # abstract methods must be implemented
        Controller()
    assert ptauv.ComputedTorquePD().bound() is None
    assert ptauv.PTSlidingMode().bound() == 15.0
    assert ptauv.PTBackstepping().bound() == pytest.approx(15.0)


@pytest.mark.slow
def test_results_carry_cf_metadata():
    ds = ptauv.simulate(ptauv.Scenario(), ptauv.SimConfig(t_final=0.1))
    assert ds.attrs["Conventions"].startswith("CF-")
    for name, var in ds.data_vars.items():
        assert var.attrs.get("long_name"), name
        if var.dtype == np.float64 and "time" in var.dims:
            assert "units" in var.attrs, name
    assert ds["nu"].dims == ("time", "body")
    assert list(ds["body"].values) == ["u", "v", "w", "q", "r"]
    assert ds["eta"].dims == ("time", "dof")
    assert ds["S"].attrs["long_name"] == "sliding variable S"


def test_sim_result_is_typed():
    res = ptauv.run(ptauv.Scenario(), ptauv.SimConfig(t_final=0.1, log_interval=0.05))
    assert isinstance(res, ptauv.SimResult)
    assert res.logs["eta"].shape == (3, 5) and res.final.eta.shape == (5,)
    assert int(res.fail_code) == 0


def _python(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, check=True)
    return r.stdout.strip()


@pytest.mark.slow
def test_import_changes_no_cache_or_backend_settings():
    out = _python("""
        import jax
        before = (jax.config.jax_compilation_cache_dir,
                  jax.config.jax_persistent_cache_min_compile_time_secs)
        import ptauv, sys
        after = (jax.config.jax_compilation_cache_dir,
                 jax.config.jax_persistent_cache_min_compile_time_secs)
        import ptauv.plots.runs, ptauv.sweep, ptauv.reproduce
        print(before == after, jax.config.jax_enable_x64, "matplotlib.pyplot" in sys.modules)
        """)
    same, x64, pyplot = out.split()
    assert same == "True" and x64 == "True" and pyplot == "False"


def test_core_does_not_import_the_shell():
    out = _python("""
        import sys
        import ptauv, ptauv.sim, ptauv.model, ptauv.control
        shell = [m for m in ("xarray", "pydantic", "matplotlib", "dask", "typer", "pandas",
                             "ptauv.scenario", "ptauv.cli", "ptauv.runner") if m in sys.modules]
        print(",".join(shell) or "none")
        """)
    assert out == "none"


@pytest.mark.slow
def test_no_import_cycles():
    """Every module imports on its own in a fresh interpreter (a cycle fails one of them)."""
    import pkgutil

    mods = [m.name for m in pkgutil.walk_packages(ptauv.__path__, "ptauv.")]
    code = (f"import importlib, sys\nfor m in {mods!r}:\n    importlib.import_module(m)\n"
            "    [sys.modules.pop(k) for k in list(sys.modules) if k.startswith('ptauv')]\n"
            "print('ok')")
    assert _python(code) == "ok"
    assert len(mods) > 30


def test_frozen_blocks():
    c = ptauv.PTSlidingMode()
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.T_s = 3.0  # type: ignore[misc]


@pytest.mark.slow
def test_pin_to_one_core_in_a_subprocess():
    out = _python("""
        import os
        os.environ["PTAUV_PIN"] = "1"
        from ptauv.jax_config import pin_to_one_core
        core = pin_to_one_core()
        print(core, sorted(os.sched_getaffinity(0)))
        """)
    core, cpus = out.split(" ", 1)
    assert cpus == f"[{core}]"
    off = _python("""
        import os
        os.environ["PTAUV_PIN"] = "0"
        from ptauv.jax_config import pin_to_one_core
        print(pin_to_one_core(), len(os.sched_getaffinity(0)) == os.cpu_count())
        """)
    assert off == "None True"


@pytest.mark.slow
def test_fast_compile_flags_only_before_xla_starts():
    """The CLI's compiler flags go into XLA_FLAGS before XLA starts, keep a user's own setting
    of each, are off with PTAUV_XLA_DEFAULTS=1, and are refused once XLA has started."""
    out = _python("""
        import os
        os.environ.pop("XLA_FLAGS", None)
        os.environ.pop("PTAUV_XLA_DEFAULTS", None)
        import jax.numpy as jnp
        from ptauv.jax_config import use_fast_compile_flags
        a = use_fast_compile_flags()
        flags = os.environ["XLA_FLAGS"]
        float(jnp.ones(2).sum())  # XLA starts
        b = use_fast_compile_flags()
        print(a, b, flags)
        """)
    assert out == ("True False --xla_cpu_use_fusion_emitters=false --xla_backend_extra_options="
                   "xla_cpu_small_while_loop_byte_threshold=100000")
    kept = _python("""
        import os
        os.environ["XLA_FLAGS"] = ("--xla_cpu_use_fusion_emitters=true "
                                   "--xla_backend_extra_options=foo=1")
        from ptauv.jax_config import use_fast_compile_flags
        print(use_fast_compile_flags(), os.environ["XLA_FLAGS"])
        """)
    assert kept == "True --xla_cpu_use_fusion_emitters=true --xla_backend_extra_options=foo=1"
    study = _python("""
        import os
        os.environ.pop("XLA_FLAGS", None)
        os.environ.pop("PTAUV_XLA_DEFAULTS", None)
        from ptauv.jax_config import use_fast_compile_flags
        print(use_fast_compile_flags(study=True), os.environ["XLA_FLAGS"])
        """)
    assert study == ("True --xla_cpu_use_fusion_emitters=false --xla_backend_extra_options="
                     "xla_cpu_small_while_loop_byte_threshold=1000000000")
    off = _python("""
        import os
        os.environ.pop("XLA_FLAGS", None)
        os.environ["PTAUV_XLA_DEFAULTS"] = "1"
        from ptauv.jax_config import use_fast_compile_flags
        print(use_fast_compile_flags(), os.environ.get("XLA_FLAGS"))
        """)
    assert off == "False None"


# ---------------------------------------------------------------------------------------------
# the structure rules, read from the source (function-local imports included)
# ---------------------------------------------------------------------------------------------
SRC = Path(ptauv.__file__).parent


def _modules() -> dict[str, tuple[set[str], ast.Module, int]]:
    """module → (ptauv modules and names it imports anywhere, its tree, its line count)."""
    out = {}
    for p in SRC.rglob("*.py"):
        name = ".".join(("ptauv",) + p.relative_to(SRC).with_suffix("").parts)
        name = name.removesuffix(".__init__")
        tree = ast.parse(p.read_text())
        deps: set[str] = set()
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    base = name.split(".")[: None if p.name == "__init__.py" else -1]
                    base = base[: len(base) - (n.level - 1)]
                    target = ".".join(base + ([n.module] if n.module else []))
                elif n.module and n.module.startswith("ptauv"):
                    target = n.module
                else:
                    continue
                deps.add(target)
                deps.update(f"{target}.{a.name}" for a in n.names)
            elif isinstance(n, ast.Import):
                deps.update(a.name for a in n.names if a.name.startswith("ptauv"))
        out[name] = (deps, tree, len(p.read_text().splitlines()))
    return out


def test_no_import_cycle_of_any_length_including_function_local_imports():
    mods = _modules()
    graph = {a: {b for b in d if b in mods and b != a and not a.startswith(b + ".")
                 and not b.startswith(a + ".")} for a, (d, _, _) in mods.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_modules_do_one_job_each_at_most_400_lines():
    big = {m: n for m, (_, _, n) in _modules().items() if n > 400}
    assert not big, big


def test_no_private_name_is_imported_from_another_module():
    bad = []
    for m, (_, tree, _) in _modules().items():
        for n in ast.walk(tree):
            if isinstance(n, ast.ImportFrom) and (n.level or (n.module or "").startswith("ptauv")):
                bad += [f"{m}: {n.module}.{a.name}" for a in n.names
                        if a.name.startswith("_") and not a.name.startswith("__")]
                if n.module and any(part.startswith("_") and not part.startswith("__")
                                    for part in n.module.split(".")):
                    bad.append(f"{m}: {n.module}")
    assert not bad, bad


CONCRETE = ("ptauv.control.controllers.", "ptauv.control.observers.", "ptauv.control.auxiliary.",
            "ptauv.model.sensor_channels.")


def test_the_core_imports_no_concrete_block():
    """The simulator, the discrete controller and the block interfaces name their default blocks
    through the registry; they import no controller, observer, aux system, sensor channel, and no
    reference or disturbance but the base classes."""
    from ptauv.model import disturbances, references

    concrete = {f"ptauv.model.references.{n}" for n, c in vars(references).items()
                if isinstance(c, type) and issubclass(c, references.Reference)
                and c is not references.Reference}
    concrete |= {f"ptauv.model.disturbances.{n}" for n, c in vars(disturbances).items()
                 if isinstance(c, type) and issubclass(c, disturbances.Disturbance)
                 and c is not disturbances.Disturbance}
    mods = _modules()
    core = [m for m in mods if m.startswith("ptauv.sim") or m in (
        "ptauv.control.discrete", "ptauv.control.base", "ptauv.registry", "ptauv.blocks")]
    for m in core:
        deps = mods[m][0]
        assert not [d for d in deps if d.startswith(CONCRETE) or d in concrete], m


def test_public_names_are_listed():
    assert {"simulate", "simulate_batch", "load_scenario", "ScenarioError",
            "SimulationDiverged"} <= set(dir(ptauv))
    from ptauv import sim

    assert all(not n.startswith("_") for n in sim.__all__)
    assert "Carry" not in sim.__all__  # the time loop's carry is an internal of the engine
    for n in ptauv.__all__:
        assert hasattr(ptauv, n), n
    for n in sim.__all__:
        assert hasattr(sim, n), n


def _loops_in_one_kernel(hlo: str) -> tuple[int, int]:
    """``benchmarks/kernels.py``'s ``loops_in_one_kernel`` (the one HLO reader)."""
    import importlib.util

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "kernels.py"
    spec = importlib.util.spec_from_file_location("_ptauv_bench_kernels", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.loops_in_one_kernel(hlo)


@pytest.mark.slow
def test_a_single_runs_loops_compile_into_single_kernels():
    """With the command's XLA flags (which the suite uses, ``tests/conftest.py``) the RK4 stage
    loop, the steps between logs and the logging loop of a single run each compile into one
    kernel (``ptauv.jax_config.SMALL_LOOP_BYTES``: 2.5× faster than one dispatched kernel per
    fusion), while a 256-run batch keeps XLA's kernel-by-kernel loops (its compile time would
    double)."""
    import jax

    from ptauv.sim.engine import _run_batch, run_compiled

    cfg = ptauv.SimConfig(t_final=2.0)
    single = run_compiled.lower(ptauv.Scenario(), cfg).compile().as_text()
    assert _loops_in_one_kernel(single) == (0, 3)
    n = 256
    batch = ptauv.stack([ptauv.Scenario()] * n)
    axes = (0,) * len(jax.tree_util.tree_leaves(batch))
    big = _run_batch.lower(batch, cfg, None, False, axes, n, False, fast=None).compile().as_text()
    n_out, n_in = _loops_in_one_kernel(big)
    assert n_out >= 2 and n_in == 0
