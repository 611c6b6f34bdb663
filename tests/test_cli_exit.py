"""The ``ptauv`` command leaves without the interpreter's teardown (``ptauv.cli.leave``): the
same exit status and output as ``sys.exit``, every exit handler run, and the ordinary exit
when another thread still works."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env={**os.environ, **env}, timeout=120)


@pytest.mark.parametrize(("arg", "status", "err"), [
    ("0", 0, ""), ("None", 0, ""), ("2", 2, ""), ("3", 3, ""), ("130", 130, ""),
    ("-1", 255, ""), ("'a message'", 1, "a message")])
def test_the_status_and_the_exit_handlers(tmp_path, arg, status, err):
    mark = tmp_path / "handler.txt"
    r = _python(f"""
        import atexit, sys
        atexit.register(lambda: open({str(mark)!r}, "w").write("ran"))
        print("x" * 100000)  # buffered: must be flushed
        from ptauv.cli import leave
        leave({arg})
        print("not reached")
        """)
    assert r.returncode == status
    assert r.stdout == "x" * 100000 + "\n"
    assert r.stderr.strip() == err
    assert mark.read_text() == "ran"


def test_a_working_thread_gets_the_ordinary_exit(tmp_path):
    mark = tmp_path / "thread.txt"
    r = _python(f"""
        import threading, time
        def work():
            time.sleep(0.3)
            open({str(mark)!r}, "w").write("done")
        threading.Thread(target=work).start()
        from ptauv.cli import leave
        leave(4)
        """)
    assert r.returncode == 4
    assert mark.read_text() == "done"  # the interpreter waited for it, as without leave()


@pytest.mark.slow
def test_the_command_refuses_and_shows_as_before():
    """Through ``python -m ptauv.cli`` (the console script's ``main``): exit 2 for an unknown
    preset with its message, and a preset's full text on stdout, with and without the fast
    exit."""
    for fast in ("1", "0"):
        r = subprocess.run([sys.executable, "-m", "ptauv.cli", "run", "no_such_preset"],
                           capture_output=True, text=True, timeout=120,
                           env={**os.environ, "PTAUV_FAST_EXIT": fast})
        assert r.returncode == 2 and "no_such_preset" in r.stderr
    shown = [subprocess.run([sys.executable, "-m", "ptauv.cli", "show", "case1_ic1_tc15"],
                            capture_output=True, text=True, timeout=120,
                            env={**os.environ, "PTAUV_FAST_EXIT": fast}).stdout
             for fast in ("1", "0")]
    assert shown[0] == shown[1] and "schema_version = 1" in shown[0]


def test_main_called_from_python_returns_the_status():
    """``ptauv.cli.main()`` from a script or a notebook returns its exit status; only the
    console entry point (``ptauv.cli.console``) ends the process (design issue III, item 4)."""
    r = _python("""
        from ptauv.cli import main
        print("status", main(["scenarios"]), main(["run", "no_such_preset"]))
        print("still here")
        """)
    assert r.returncode == 0, r.stderr
    assert "status 0 2" in r.stdout and "still here" in r.stdout
