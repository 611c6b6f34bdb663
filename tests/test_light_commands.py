"""Commands that compute nothing answer without importing JAX (issue 23): ``import ptauv`` is
light, ``ptauv --help``, ``ptauv COMMAND --help`` and ``ptauv scenarios`` stay in the standard
library, Typer and Rich; and the light preset summary agrees with the full loader."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from ptauv import registry
from ptauv.preset_index import DEFAULT_AUX, preset_names, summary
from ptauv.scenario import load_scenario


def _modules_after(code: str) -> set[str]:
    """Top-level module names imported by ``code`` run in a fresh interpreter."""
    probe = textwrap.dedent(code) + textwrap.dedent("""
        import sys
        print(" ".join(sorted({m.split(".")[0] for m in sys.modules})), file=sys.stderr)
        """)
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    return set(r.stderr.strip().splitlines()[-1].split())


def _cli(*args: str) -> str:
    return f"""
        import sys
        sys.argv = ["ptauv", *{list(args)!r}]
        from ptauv.cli import app
        try:
            app()
        except SystemExit:
            pass
        """


@pytest.mark.slow
def test_import_ptauv_is_light_and_float64_follows():
    assert "jax" not in _modules_after("import ptauv")
    out = subprocess.run([sys.executable, "-c", "import ptauv, jax, jax.numpy as jnp; "
                          "print(jax.config.jax_enable_x64, jnp.ones(1).dtype, "
                          "ptauv.Scenario().eta0.dtype)"],
                         capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "float64", "float64"]


@pytest.mark.parametrize("args", [("--help",), ("run", "--help"), ("sweep", "--help"),
                                  ("thrusters", "--help"), ("scenarios",)])
def test_commands_that_compute_nothing_do_not_import_jax(args):
    mods = _modules_after(_cli(*args))
    assert "ptauv" in mods and "typer" in mods
    assert not {"jax", "numpy", "xarray"} & mods


def test_thrusters_command_computes_without_jax():
    """``ptauv thrusters`` is NumPy and SciPy (the layout, its LPs): no JAX, xarray or Dask."""
    mods = _modules_after(_cli("thrusters", "auv8", "--failures", "1"))
    assert {"ptauv", "numpy", "scipy"} <= mods
    assert not {"jax", "xarray", "dask"} & mods


@pytest.mark.parametrize("jax_first", [False, True])
def test_blocks_defined_before_jax_are_pytrees_once_it_is_imported(jax_first):
    """A block module imported before JAX defers the pytree registration to JAX's import (the
    hook in ptauv.pytrees); either order gives a registered pytree whose leaves are its
    parameters, that jit and vmap accept."""
    code = f"""
        import sys
        {"import jax" if jax_first else ""}
        from ptauv.model.thrusters import ThrusterSystem
        from ptauv.layout_file import load_layout
        th = ThrusterSystem.from_layout(load_layout("auv8"))
        assert ("jax" in sys.modules) == {jax_first}
        import jax, jax.numpy as jnp
        from ptauv.pytrees import _PENDING
        assert not _PENDING
        leaves = jax.tree_util.tree_leaves(th)
        assert len(leaves) > 3 and all(hasattr(x, "shape") or isinstance(x, float)
                                         for x in leaves), leaves
        f = jax.jit(lambda t: jnp.sum(t.f_max))
        assert float(f(th)) == float(sum(th.f_max))
        print("ok")
        """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_light_preset_summary_agrees_with_the_full_loader():
    for name in preset_names():
        row = summary(name)
        assert row is not None, name  # every shipped preset is listed without JAX
        sf = load_scenario(name)
        assert row == {"controller": sf.controller.kind, "observer": sf.observer.kind,
                       "aux": sf.controller.aux, "description": sf.description}, name


def test_default_aux_table_matches_the_registry():
    shipped = [k for k in registry.names("controller")
               if registry.get("controller", k).__module__.startswith("ptauv.")]
    assert set(shipped) == set(DEFAULT_AUX)  # plugins registered by other tests are left out
    for kind in shipped:
        assert DEFAULT_AUX[kind] == registry.create("controller", kind).aux, kind
    assert summary("no_such_preset") is None


def test_the_lazy_dask_probe_gives_xarray_the_same_answers():
    """ptauv.dask_probe (installed by the ptauv command): xarray builds a Dataset from NumPy
    arrays without importing dask.array, and once dask.array is imported it still recognises
    (and keeps lazy) Dask arrays, as without the probe."""
    code = textwrap.dedent("""
        import sys
        import numpy as np
        import xarray as xr
        from ptauv.dask_probe import install
        assert install() and not install()  # once; then xarray's cache holds it
        ds = xr.Dataset({"a": (("t",), np.arange(3.0))})
        assert "dask.array" not in sys.modules
        from xarray.namedarray.pycompat import array_type
        import dask.array as da
        x = da.zeros(4, chunks=2)
        assert isinstance(x, array_type("dask")) and not isinstance(ds["a"].data,
                                                                    array_type("dask"))
        v = xr.Dataset({"b": (("t",), x)})["b"]
        assert isinstance(v.data, da.Array) and v.chunks == ((2, 2),)
        assert float(v.sum().compute()) == 0.0
        print("ok")
        """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "ok", r.stderr


@pytest.mark.slow  # a Dask client in a fresh interpreter: ~7 s
def test_the_lazy_scheduler_probe_gives_xarray_the_same_answers(tmp_path):
    """The probe's second half: writing a NetCDF file does not import ``distributed`` and the
    file is the one xarray writes without the probe; with a scheduler configured, or once
    ``distributed`` is imported (a client may exist), xarray's own answer is given."""
    code = textwrap.dedent(f"""
        import sys
        import numpy as np
        import xarray as xr
        from xarray.backends import locks, writers
        original = locks.get_dask_scheduler
        ds = xr.Dataset({{"a": (("t",), np.arange(3.0))}}, attrs={{"x": 1}})
        from ptauv.dask_probe import install
        install()
        lazy = writers.get_dask_scheduler
        assert lazy is locks.get_dask_scheduler and lazy is not original
        install()  # a second install keeps the one probe
        assert writers.get_dask_scheduler is lazy
        ds.to_netcdf({str(tmp_path / "lazy.nc")!r})
        assert "distributed" not in sys.modules and lazy() == "threaded"
        assert original() == "threaded"  # xarray's own answer (it imports distributed)
        import dask
        with dask.config.set(scheduler="processes"):
            assert lazy() == original() == "multiprocessing"
        assert "distributed" not in sys.modules or lazy() == original()
        from dask.distributed import Client
        with Client(processes=False, n_workers=1, threads_per_worker=1,
                    dashboard_address=None):
            assert lazy() == original() == "distributed"
        assert lazy() == original(), (lazy(), original())
        print("ok")
        """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "ok", r.stderr
    import numpy as np
    import xarray as xr

    xr.Dataset({"a": (("t",), np.arange(3.0))}, attrs={"x": 1}).to_netcdf(tmp_path / "plain.nc")
    with xr.open_dataset(tmp_path / "lazy.nc") as a, xr.open_dataset(tmp_path / "plain.nc") as b:
        assert a.identical(b)


def test_blocks_are_registered_where_ptauv_meets_jax_even_if_the_hook_was_bypassed():
    """Another import hook ahead of ptauv's resolves ``jax`` itself: the pending classes are
    still registered where ptauv's code meets JAX (here :mod:`ptauv.jax_config`)."""
    code = """
        import importlib.machinery, sys
        from ptauv.model.thrusters import ThrusterSystem

        class Shadow:
            def find_spec(self, name, path=None, target=None):
                if name == "jax":
                    return importlib.machinery.PathFinder.find_spec(name, path)
                return None

        sys.meta_path.insert(0, Shadow())
        import jax
        from ptauv.pytrees import _PENDING
        assert _PENDING  # the hook was bypassed
        import ptauv.jax_config  # noqa: F401  (what every JAX path of ptauv imports)
        assert not _PENDING
        from ptauv.layout_file import load_layout
        th = ThrusterSystem.from_layout(load_layout("auv8"))
        assert len(jax.tree_util.tree_leaves(th)) > 3
        print("ok")
        """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
