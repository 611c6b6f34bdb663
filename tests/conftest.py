import os
import sys

os.environ.setdefault("PTAUV_CACHE_DIR", os.path.join(os.path.dirname(__file__), "..", ".cache",
                                                      "jax-tests"))

# the CLI pins single runs to one core; keep the test process (and the LocalClusters it starts)
# free to use every core (the pinning itself is tested in a subprocess)
os.environ.setdefault("PTAUV_PIN", "0")
# and draws the figures of `run` / `reproduce` in the command's own process: helper processes
# (ptauv.background) only pay off beside a computing core, and both cores run tests here
# (tests/test_background.py checks that they write the same bytes)
os.environ.setdefault("PTAUV_BACKGROUND", "0")

# OpenBLAS's AVX2 kernels on every AVX2 CPU (AVX-512 ones round differently, and the
# BlueROV2 presets' recorded trajectories amplify that; ptauv.blas_kernels), before NumPy loads
from ptauv.blas_kernels import applies, pin_blas_kernels  # noqa: E402

if applies() and pin_blas_kernels() is None:  # a plugin loaded NumPy first (pytest-randomly)
    print("tests/conftest.py: NumPy or SciPy was imported before OpenBLAS's kernels could be "
          "pinned; on an AVX-512 CPU the BlueROV2 regression tests may then fail "
          "(run with OPENBLAS_CORETYPE=Haswell)", file=sys.stderr)

import ptauv  # noqa: E402,F401  (enables x64 before any array exists)


def _compile_sources() -> None:
    """Byte-compile ptauv's modules once, where ``PYTHONDONTWRITEBYTECODE`` keeps Python from
    doing it on import: an editable install has no ``__pycache__`` then, and every process the
    suite starts (the commands, Dask's workers, the import checks) compiled ~70 of them from
    source again: 0.2–0.4 s a process, and ``test_no_import_cycles`` took 19.7 s instead of
    7.7 s (2026-12-21). The standard ``__pycache__`` next to each source (``.gitignore``d);
    up to date files are skipped, and writes are atomic, so both xdist workers may call it."""
    import compileall

    src = os.path.dirname(ptauv.__file__)
    if sys.dont_write_bytecode and os.access(src, os.W_OK):
        compileall.compile_dir(src, quiet=2)


_compile_sources()

ptauv.enable_compilation_cache()  # the tests' own cache (PTAUV_CACHE_DIR above)
# the compiler flags the ptauv command uses (half the compile time; same results)
from ptauv.jax_config import use_fast_compile_flags  # noqa: E402

assert use_fast_compile_flags() or os.environ.get("PTAUV_XLA_DEFAULTS") == "1"

if os.environ.get("PTAUV_TEST_PROFILE"):  # where the suite's time goes (tests/_compile_profile.py)
    import _compile_profile as _profile  # noqa: E402

    _profile.install()
    pytest_runtest_protocol = _profile.pytest_runtest_protocol


def _durations() -> dict[str, float]:
    """Seconds per test id from ``tests/durations.tsv`` (the first two columns of a
    ``PTAUV_TEST_PROFILE`` file: ``cut -f1,2 PROFILE > tests/durations.tsv``)."""
    path = os.path.join(os.path.dirname(__file__), "durations.tsv")
    out: dict[str, float] = {}
    if os.path.isfile(path):
        with open(path) as f:
            for line in f:
                parts = line.rstrip("\n").split("\t")
                if len(parts) >= 2:
                    try:
                        out[parts[0]] = float(parts[1])
                    except ValueError:
                        continue
    return out


def pytest_collection_modifyitems(config, items):  # noqa: ANN001, ANN201
    """Longest first (issue 23), from the durations a profiled run recorded
    (``tests/durations.tsv``; 1 s for a test it does not list): modules by their total, and
    within a module its tests by their own, so the two xdist workers do not end on one long
    test while the other idles. A module's tests stay together (its fixtures are set up once).
    Only the order changes: every collected test runs."""
    known = _durations()
    keyed = [(it.nodeid.split("::")[0], known.get(it.nodeid, 1.0), i, it)
             for i, it in enumerate(items)]
    total: dict[str, float] = {}
    for mod, cost, _, _ in keyed:
        total[mod] = total.get(mod, 0.0) + cost
    keyed.sort(key=lambda k: (-total[k[0]], k[0], -k[1], k[2]))
    items[:] = [k[3] for k in keyed]
