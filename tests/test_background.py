"""Figures and result files written by helper processes (``ptauv.background``): the same bytes
as in the command's own process, errors raised where the block ends, submitted work finished
even when the block fails, and the setting refused clearly when it is not a number."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ptauv import background
from ptauv.cli import app


def _svg_normalised(text: str) -> str:
    """An SVG without what differs between any two saves of one figure: the date and the
    random clip-path and marker ids (matplotlib's ``svg.hashsalt`` is unset)."""
    text = re.sub(r"<dc:date>[^<]*</dc:date>", "", text)
    return re.sub(r"\b([mp])[0-9a-f]{10}\b", r"\1ID", text)


def _files(root: Path) -> dict[str, bytes]:
    # (times, the process id; the manifest records the files' modification times)
    skip = {"provenance.json", ".ptauv-lock", ".ptauv-manifest.jsonl"}
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name not in skip}


@pytest.mark.slow
def test_a_run_drawn_by_helpers_writes_the_same_bytes(tmp_path, monkeypatch):
    made = []

    class Spy(background._Pool):
        def __init__(self, workers: int) -> None:
            made.append(workers)
            super().__init__(workers)

    monkeypatch.setattr(background, "_Pool", Spy)
    monkeypatch.setattr(background, "_cores", lambda: {0, 1})  # (as on a 2-core machine)
    outs = {}
    for n in ("1", "0"):
        monkeypatch.setenv("PTAUV_BACKGROUND", n)
        out = tmp_path / f"bg{n}"
        r = CliRunner().invoke(app, ["run", "case1_ic1_tc15", "--t-final", "1", "--out",
                                     str(out), "--figures", "png,svg"])
        assert r.exit_code == 0, r.output
        outs[n] = _files(out)
    assert made == [1]  # the first run's figures and files came from one helper
    a, b = outs["1"], outs["0"]
    assert a.keys() == b.keys()
    assert {"figures/case1_ic1_tc15_errors.png", "figures/case1_ic1_tc15_control.svg",
            "results/case1_ic1_tc15.nc", "results/case1_ic1_tc15.csv", "metrics.json"} <= set(a)
    for name in a:
        if name.endswith(".svg"):
            assert _svg_normalised(a[name].decode()) == _svg_normalised(b[name].decode()), name
        else:
            assert a[name] == b[name], name
    listed = (tmp_path / "bg1" / "provenance.json").read_text()
    assert "case1_ic1_tc15_control.png" in listed  # written before provenance listed the files


def test_an_error_in_a_helper_is_raised_where_the_block_ends(tmp_path):
    done = tmp_path / "done.txt"
    with pytest.raises(FileNotFoundError), background.background(1):
        background.call(os.remove, str(tmp_path / "missing"))  # fails in the helper
        background.call(Path.write_text, done, "ok")  # and the rest still runs
    assert done.read_text() == "ok"


def test_the_blocks_own_error_wins_and_what_was_sent_is_finished(tmp_path, capsys):
    done = tmp_path / "done.txt"
    with pytest.raises(RuntimeError, match="the block's"), background.background(1):
        background.call(os.remove, str(tmp_path / "missing"))
        background.call(Path.write_text, done, "ok")
        raise RuntimeError("the block's")
    assert done.read_text() == "ok"  # e.g. a diverged run's figures
    # the helper's own failure is said, not dropped (design issue III, item 4)
    err = capsys.readouterr().err
    assert "could not be written by a helper process (FileNotFoundError" in err, err


def test_wait_and_call_outside_a_block_run_here(tmp_path):
    background.wait()  # nothing to wait for
    background.call(Path.write_text, tmp_path / "x.txt", "now")
    assert (tmp_path / "x.txt").read_text() == "now"


def test_what_a_helper_cannot_import_is_refused_at_once(tmp_path):
    with background.background(1):
        for fn in (lambda: None, (tmp_path / "x").write_text):
            with pytest.raises(TypeError, match="not a function a helper process can import"):
                background.call(fn)


def test_the_number_of_helpers(monkeypatch):
    monkeypatch.setattr(background, "_cores", lambda: {0, 1})
    for raw, want in (("", 3), ("0", 0), (" 2 ", 2)):
        monkeypatch.setenv("PTAUV_BACKGROUND", raw)
        assert background.workers_from_env(3) == want
    monkeypatch.delenv("PTAUV_BACKGROUND")
    assert background.workers_from_env(1) == 1
    monkeypatch.setattr(background, "_cores", lambda: {0})  # one core: nothing runs beside
    assert background.workers_from_env(2) == 0
    for bad in ("two", "-1", "1.5", "65"):
        monkeypatch.setenv("PTAUV_BACKGROUND", bad)
        with pytest.raises(ValueError, match=r"PTAUV_BACKGROUND = .*from 0 to 64"):
            background.workers_from_env(1)


@pytest.mark.parametrize("figures", ["png,svg", "none"])
def test_a_bad_setting_is_refused_before_anything_is_written(tmp_path, monkeypatch, figures):
    monkeypatch.setenv("PTAUV_BACKGROUND", "many")
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["run", "case1_ic1_tc15", "--t-final", "1", "--out", str(out),
                                 "--figures", figures])
    assert r.exit_code == 2, r.output
    assert "PTAUV_BACKGROUND = 'many'" in r.output and "Traceback" not in r.output
    assert not out.exists()


def test_a_helper_imports_no_jax():
    with background.background(1):
        pool = background._POOL.get()
        assert pool is not None
        assert pool._exec.submit(background._imported, "matplotlib").result() is True
        assert pool._exec.submit(background._imported, "jax").result() is False


def test_what_a_dead_helper_lost_is_done_here(tmp_path):
    from _bg_helper import die_unless_in

    first, second = tmp_path / "first.txt", tmp_path / "second.txt"
    with background.background(1):
        background.call(die_unless_in, os.getpid(), str(first))  # kills the helper
        background.wait()  # the pool is broken: the lost call ran here
        assert first.read_text() == "here"
        background.call(Path.write_text, second, "then here")  # and the rest too
        assert second.read_text() == "then here"


def test_no_helpers_where_processes_cannot_start(tmp_path, monkeypatch):
    def refuse(workers: int) -> None:
        raise OSError("no /dev/shm")

    monkeypatch.setattr(background, "_Pool", refuse)
    with background.background(2):
        assert background._POOL.get() is None
        background.call(Path.write_text, tmp_path / "x.txt", "in-process")
        assert (tmp_path / "x.txt").read_text() == "in-process"


@pytest.mark.slow
def test_the_command_with_a_helper_end_to_end(tmp_path):
    """``python -m ptauv.cli run`` with one helper (spawned from the command's own main
    module) and the command's fast exit: exit 0, both figures, provenance listing them."""
    out = tmp_path / "run"
    env = {**os.environ, "PTAUV_BACKGROUND": "1"}
    r = subprocess.run([sys.executable, "-m", "ptauv.cli", "run", "case1_ic1_tc15", "--t-final",
                        "1", "--figures", "png", "--out", str(out)], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    for fig in ("case1_ic1_tc15_errors.png", "case1_ic1_tc15_control.png"):
        assert (out / "figures" / fig).stat().st_size > 10_000
        assert f"figures/{fig}" in (out / "provenance.json").read_text()
    assert "Traceback" not in r.stderr
