"""ptauv.blas_kernels: OpenBLAS's AVX2 kernels pinned where they run, before NumPy loads, never
over the user's own choice; the ``ptauv`` command pins them (its recorded trajectories are the
suite's, whatever the x86-64 CPU: tests/test_regression.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from ptauv.blas_kernels import CORETYPE, cpu_flags, loaded_cores


def _fresh(code: str, **env: str) -> list[str]:
    """Run ``code`` in a fresh interpreter without OPENBLAS_CORETYPE / PTAUV_BLAS_DEFAULTS (plus
    ``env``); returns its printed lines."""
    e = {k: v for k, v in os.environ.items()
         if k not in ("OPENBLAS_CORETYPE", "PTAUV_BLAS_DEFAULTS")}
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, env={**e, **env}, timeout=120)
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


def test_cpu_flags_reads_the_flags_line(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nmodel name\t: X\nflags\t\t: fpu sse2 avx2 fma avx512f\n"
                    "bogomips\t: 1\n")
    assert cpu_flags(info) == {"fpu", "sse2", "avx2", "fma", "avx512f"}
    assert cpu_flags(tmp_path / "missing") == frozenset()
    (tmp_path / "noflags").write_text("processor\t: 0\n")
    assert cpu_flags(tmp_path / "noflags") == frozenset()


def test_loaded_cores_report_the_kernels_in_use(tmp_path):
    """What each loaded OpenBLAS says it runs: here (NumPy loaded, conftest pinned where it
    applies) the pinned kernels; nothing from a process map without OpenBLAS, or without one."""
    (tmp_path / "maps").write_text("7f00-7f01 r-xp 00000000 08:01 1 /usr/lib/libc.so.6\n")
    assert loaded_cores(tmp_path / "maps") == {}
    assert loaded_cores(tmp_path / "missing") == {}
    import numpy as np

    np.linalg.eigh(np.eye(3))  # (NumPy's OpenBLAS is loaded with NumPy)
    cores = loaded_cores()
    assert all(isinstance(v, str) for v in cores.values())
    if os.environ.get("OPENBLAS_CORETYPE") == CORETYPE and cores:
        assert set(cores.values()) == {CORETYPE}, cores


def test_pin_sets_haswell_only_where_it_can_and_may():
    out = _fresh("""
        import os, platform
        platform.machine = lambda: "x86_64"
        from ptauv.blas_kernels import pin_blas_kernels
        good = frozenset({"avx2", "fma", "sse2"})
        print(pin_blas_kernels(frozenset({"avx2"})), os.environ.get("OPENBLAS_CORETYPE"))
        print(pin_blas_kernels(frozenset({"fma", "avx"})), os.environ.get("OPENBLAS_CORETYPE"))
        print(pin_blas_kernels(good), os.environ.get("OPENBLAS_CORETYPE"))
        os.environ["OPENBLAS_CORETYPE"] = "Zen"  # the user's own choice is kept
        print(pin_blas_kernels(good), os.environ["OPENBLAS_CORETYPE"])
        del os.environ["OPENBLAS_CORETYPE"]
        platform.machine = lambda: "aarch64"
        print(pin_blas_kernels(good), os.environ.get("OPENBLAS_CORETYPE"))
        platform.machine = lambda: "x86_64"
        import numpy  # too late once OpenBLAS is loaded
        print(pin_blas_kernels(good), os.environ.get("OPENBLAS_CORETYPE"))
        """)
    assert out == ["None", "None", "None", "None", CORETYPE, CORETYPE, "Zen", "Zen",
                   "None", "None", "None", "None"]
    off = _fresh("""
        import os, platform
        platform.machine = lambda: "x86_64"
        from ptauv.blas_kernels import pin_blas_kernels
        print(pin_blas_kernels(frozenset({"avx2", "fma"})), os.environ.get("OPENBLAS_CORETYPE"))
        """, PTAUV_BLAS_DEFAULTS="1")
    assert off == ["None", "None"]


@pytest.mark.slow  # a ptauv run in a subprocess
def test_the_command_pins_before_numpy_and_records_it(tmp_path):
    """The app's callback pins (here in a fresh interpreter, as the console script runs it);
    ``provenance.json`` records the value in effect."""
    out = _fresh("""
        import os
        from ptauv.cli import app
        try:
            app(["scenarios"])
        except SystemExit:
            pass
        print(os.environ.get("OPENBLAS_CORETYPE", "unset"))
        """)
    import platform

    can = platform.machine().lower() in ("x86_64", "amd64") and {"avx2", "fma"} <= cpu_flags()
    assert out[-1] == (CORETYPE if can else "unset")
    r = subprocess.run([sys.executable, "-m", "ptauv.cli", "run", "case1_ic1_tc15", "--t-final",
                        "0.2", "--figures", "none", "-o", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    prov = json.loads((tmp_path / "o" / "provenance.json").read_text())
    assert prov["OPENBLAS_CORETYPE"] == os.environ.get("OPENBLAS_CORETYPE", "")
    if prov["OPENBLAS_CORETYPE"] == CORETYPE:  # what ran: the pinned kernels, where reported
        assert set(prov["openblas_cores"].values()) <= {CORETYPE}, prov["openblas_cores"]
