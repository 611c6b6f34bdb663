"""No process ptauv starts imports anything from the working folder (reliability issue III,
item 1): a folder holding ``socket.py``, ``pickle.py``, ``signal.py`` and ``copyreg.py`` that
leave a marker when imported (and then load the real module, so the process goes on), and
every command and entry point that starts a process run in it. The worker started by
``ptauv worker`` is checked in ``tests/test_distributed.py`` (it needs a scheduler)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from helpers import imported, plant_markers

from ptauv import isolation


@pytest.fixture()
def hostile(tmp_path):
    """(working folder with the stdlib-named modules, markers folder)."""
    folder = tmp_path / "archive"
    folder.mkdir()
    markers = tmp_path / "markers"
    plant_markers(folder, markers)
    return folder, markers


def _python(code: str, cwd: Path, *flags: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSAFEPATH",)}
    return subprocess.run([sys.executable, *flags, "-c", textwrap.dedent(code)], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=120)


def test_child_path_drops_every_spelling_of_the_working_folder(tmp_path):
    cwd = str(tmp_path)
    (tmp_path / "sub").mkdir()
    path = ["", ".", cwd, cwd + "/", str(tmp_path / "sub" / ".."), str(tmp_path / "sub"),
            "/usr/lib/python3"]
    assert isolation.child_path(path, cwd) == [str(tmp_path / "sub"), "/usr/lib/python3"]
    env = isolation.child_environ({"PYTHONPATH": os.pathsep.join(["", ".", os.getcwd(), "/x"]),
                                   "HOME": "/h"})
    assert env == {"PYTHONPATH": "/x", "HOME": "/h", "PYTHONSAFEPATH": "1"}
    assert "PYTHONPATH" not in isolation.child_environ({"PYTHONPATH": "."})


def test_children_restores_everything_it_changed(monkeypatch):
    import multiprocessing.spawn as spawn

    monkeypatch.delenv("PYTHONSAFEPATH", raising=False)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([".", "/somewhere"]))
    prep, cmd = spawn.get_preparation_data, spawn.get_command_line
    with isolation.children():
        with isolation.children():  # re-entrant
            assert isolation.active()
            assert os.environ["PYTHONSAFEPATH"] == "1"
            assert os.environ["PYTHONPATH"] == "/somewhere"
            assert "" not in spawn.get_preparation_data("x")["sys_path"]
            line = spawn.get_command_line(tracker_fd=0, pipe_handle=0)
            assert line[1] == "-P" and "-c" in line
        assert isolation.active()
    assert not isolation.active()
    assert "PYTHONSAFEPATH" not in os.environ and os.environ["PYTHONPATH"] == ".:/somewhere"
    assert (spawn.get_preparation_data, spawn.get_command_line) == (prep, cmd)


SPAWN = """
import sys
sys.path.remove("")  # the parent imports nothing from the folder itself, and has no -P
import multiprocessing, multiprocessing.forkserver, multiprocessing.popen_spawn_posix, os
import multiprocessing.popen_forkserver, ptauv.isolation as iso
sys.path.insert(0, os.getcwd())  # as `python -m`, a notebook or PYTHONPATH=. give the parent
if __name__ == "__main__":
    ctx = multiprocessing.get_context("{method}")
    guard = iso.children() if {isolated} else open(os.devnull)
    with guard:
        p = ctx.Process(target=os.getpid)
        p.start()
        p.join(60)
    print("exit", p.exitcode)
"""


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_spawned_children_import_nothing_from_the_working_folder(hostile, method):
    folder, markers = hostile
    # the parent's own path reaches the folder (it has imported what it needs before)
    r = _python(SPAWN.format(method=method, isolated=True), folder)
    assert "exit 0" in r.stdout, r.stderr
    assert imported(markers) == []
    # the same without the guard: the children do import the folder's modules (the test can
    # fail)
    r = _python(SPAWN.format(method=method, isolated=False), folder)
    assert "exit 0" in r.stdout, r.stderr
    assert imported(markers) != []


def _ptauv(args: list[str], cwd: Path, module: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSAFEPATH",)}
    env["PTAUV_BACKGROUND"] = "1"  # a figure helper even where the suite keeps none
    exe = ([sys.executable, "-m", "ptauv"] if module
           else [str(Path(sys.executable).with_name("ptauv"))])
    return subprocess.run(exe + args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow
def test_commands_import_nothing_from_the_working_folder(hostile):
    """``python -m ptauv run``: its figure helper, and the parent itself. The LocalCluster
    workers of sweeps and comparisons (the library's ``run_sweep`` and ``run_compare``, which
    the commands call) are checked the same way in ``tests/test_registry.py`` and
    ``tests/test_compare.py``, ``ptauv worker`` in ``tests/test_distributed.py``."""
    folder, markers = hostile
    r = _ptauv(["run", "case1_ic1_tc15", "--out", "o", "--t-final", "0.2", "--figures", "png"],
               folder, module=True)
    assert r.returncode == 0, r.stderr
    assert (folder / "o" / "figures").is_dir()
    assert imported(markers) == []


@pytest.mark.slow
def test_the_library_api_starts_clean_processes_too(hostile, tmp_path):
    """A script elsewhere, run from the folder: the figure helpers of ``ptauv.background``
    (a spawn child's ``-c`` start would put the folder first on its path)."""
    folder, markers = hostile
    script = tmp_path / "study.py"
    script.write_text(textwrap.dedent("""\
        from pathlib import Path
        from ptauv import background

        if __name__ == "__main__":
            with background.background(1):
                background.call(Path.write_text, Path("helper.txt"), "written by a helper")
            print("done")
        """))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONSAFEPATH",)}
    r = subprocess.run([sys.executable, str(script)], cwd=folder, env=env, capture_output=True,
                       text=True, timeout=300)
    assert "done" in r.stdout, r.stderr
    assert (folder / "helper.txt").read_text() == "written by a helper"
    assert imported(markers) == []
