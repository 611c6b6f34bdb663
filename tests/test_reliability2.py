"""Reliability II (issue 21): messages survive any text; values a command cannot use are refused
at load; output directories (another command's outputs, impossible places, one process at a
time); smaller defects (figure extent, a falsification budget too small for its phases)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
from typer.testing import CliRunner

from ptauv.cli import app

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


# 2 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_messages_print_bracketed_user_text_as_written(tmp_path):
    r = invoke("show", tmp_path / "no[/x]such.toml")
    assert r.exit_code == 2 and "no[/x]such.toml" in r.output and "Traceback" not in r.output
    d = tmp_path / "d[" / "b]"  # the path reads …/d[/b]/…: a Rich closing tag
    d.mkdir(parents=True)
    (d / "s.toml").write_text('base = "case1_ic1_tc15"\n[simulation]\nt_final = 0.2\n')
    r = invoke("run", d / "s.toml", "--out", d / "o[red]", "--figures", "none")
    assert r.exit_code == 0, r.output
    assert "d[/b]" in r.output and "o[red]" in r.output
    f = tmp_path / "f.toml"
    f.write_text('base = "[/x]"\n[search.fault]\nk = {low = [0,0,0,0,0], high = [0.1,0,0,0,0]}\n')
    r = invoke("falsify", f, "--out", tmp_path / "fo")
    assert r.exit_code == 2 and "base = '[/x]'" in r.output
    t = tmp_path / "t.toml"
    t.write_text('base = "case1_ic1_tc15"\ntune = ["[/red]"]\n')
    r = invoke("tune", t, "--out", tmp_path / "to")
    assert r.exit_code == 2 and "[/red]" in r.output


def test_ptauvs_own_bracketed_words_are_printed(tmp_path):
    (tmp_path / "b.toml").write_text('base = "case1_ic1_tc15_levant"\n[thrusters]\nlayout = '
                                     '"auv8"\n[actuator.fault]\nk = [0, 0, 0, 0, 0]\n'
                                     'tau_a = [0, 0, 0, 0, 0]\n')
    sw = tmp_path / "sw.toml"
    sw.write_text('base = "b.toml"\nruns = 2\n[sample.fault]\n'
                  'k = {low = [0, 0, 0, 0, 0], high = [0.1, 0, 0, 0, 0]}\n')
    r = invoke("sweep", sw, "--out", tmp_path / "o")
    assert r.exit_code == 2 and "[thrusters]" in r.output, r.output
    c = tmp_path / "c.toml"
    c.write_text('[scenarios.a]\nbase = "case1_ic1_tc15"\n')
    r = invoke("compare", c, "--out", tmp_path / "co")
    assert r.exit_code == 2 and "[controllers.LABEL]" in r.output, r.output


# 4 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gain", ["C1 = 0.0", "k_chi = 0.0", "p1 = 0.9999"])
def test_tune_refuses_a_start_its_parametrisation_cannot_represent(tmp_path, gain):
    (tmp_path / "b.toml").write_text(f'base = "case1_ic1_tc15"\n[controller]\n{gain}\n')
    t = tmp_path / "t.toml"
    t.write_text('base = "b.toml"\nt_final = 1.0\n')
    r = invoke("tune", t, "--out", tmp_path / "o")
    assert r.exit_code == 2, r.output
    assert gain.split()[0] in r.output and "strictly inside" in r.output
    assert not (tmp_path / "o").exists()  # no error.log: nothing written


def test_layouts_refuse_what_the_loop_cannot_use_on_every_path(tmp_path):
    ragged = 'matrix = [[1, 0], [0, 1, 0], [0, 0], [0, 0], [0, 0]]\nf_min = [-1, -1]\n' \
             'f_max = [1, 1]\n'
    lay = tmp_path / "ragged.toml"
    lay.write_text(ragged)
    r = invoke("thrusters", lay)
    assert r.exit_code == 2 and "same length" in r.output, r.output
    s = tmp_path / "s.toml"
    s.write_text('base = "case1_ic1_tc15_levant"\n[thrusters]\n' + ragged.replace(
        "matrix", "matrix", 1) + '[actuator.fault]\nk = [0,0,0,0,0]\ntau_a = [0,0,0,0,0]\n')
    r = invoke("show", s)
    assert r.exit_code == 2 and "same length" in r.output, r.output
    huge = tmp_path / "huge.toml"
    huge.write_text('matrix = [[1], [0], [0], [0], [0]]\nf_min = [-1]\nf_max = [1e308]\n')
    r = invoke("thrusters", huge)
    assert r.exit_code == 2 and "|f| ≤" in r.output, r.output
    one_tc = tmp_path / "one_tc.toml"
    one_tc.write_text(textwrap.dedent("""\
        [[thruster]]
        name = "a"
        position = [-0.5, 0.0, 0.0]
        direction = [1.0, 0.0, 0.0]
        f_min = -10.0
        f_max = 10.0
        time_constant = 0.1
        [[thruster]]
        name = "b"
        position = [0.0, 0.0, 0.0]
        direction = [0.0, 1.0, 0.0]
        f_min = -10.0
        f_max = 10.0
        """))
    r = invoke("thrusters", one_tc)
    assert r.exit_code == 2 and "thruster 1 (b): time_constant is absent" in r.output, r.output
    s.write_text(f'base = "case1_ic1_tc15_levant"\n[thrusters]\nlayout = "{one_tc}"\n'
                 '[actuator.fault]\nk = [0,0,0,0,0]\ntau_a = [0,0,0,0,0]\n')
    r = invoke("show", s)
    assert r.exit_code == 2 and "thruster 1 (b): time_constant is absent" in r.output, r.output


# 5 ------------------------------------------------------------------------------------------
SWEEP = 'base = "case1_ic1_tc15"\nruns = 2\nt_final = 0.2\nchunk_size = 2\n'


@pytest.mark.slow
def test_a_sweep_never_resumes_into_another_commands_outputs(tmp_path):
    out = tmp_path / "o"
    r = invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "0.2", "--figures", "none")
    assert r.exit_code == 0, r.output
    sw = tmp_path / "sw.toml"
    sw.write_text(SWEEP)
    before = sorted(p.name for p in out.iterdir())
    r = invoke("sweep", sw, "--out", out, "--resume", "--workers", "0", "--no-progress")
    assert r.exit_code == 2 and "`ptauv run`" in r.output, r.output
    assert sorted(p.name for p in out.iterdir()) == before  # nothing added, nothing replaced
    c = tmp_path / "c.toml"
    c.write_text('t_final = 0.2\n[controllers.pd]\nkind = "pd"\n[scenarios.a]\nbase = '
                 '"case1_ic1_tc15"\n')
    cout = tmp_path / "co"
    assert invoke("compare", c, "--out", cout, "--workers", "0", "--no-progress",
                  "--no-figures").exit_code == 0
    r = invoke("sweep", sw, "--out", cout, "--resume", "--workers", "0", "--no-progress")
    assert r.exit_code == 2 and "`ptauv compare`" in r.output, r.output


def test_an_impossible_out_says_it_cannot_be_created(tmp_path):
    r = invoke("run", "case1_ic1_tc15", "--out", "/proc/ptauv-out", "--t-final", "0.2")
    assert r.exit_code == 2 and "cannot be created" in r.output, r.output
    assert "free there" not in r.output


def test_one_process_at_a_time_on_an_out_directory(tmp_path):
    out = tmp_path / "o"
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import time
        from ptauv.outputs import open_dir
        open_dir({str(out)!r}, "run")
        print("locked", flush=True)
        time.sleep(120)
        """)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        r = invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "0.2", "--overwrite")
        assert r.exit_code == 2, r.output
        assert f"pid {holder.pid}" in r.output and "another ptauv process" in r.output
    finally:
        os.kill(holder.pid, signal.SIGKILL)  # the kernel releases the lock even so
        holder.wait(10)
    time.sleep(0.1)
    r = invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "0.2", "--overwrite",
               "--figures", "none")
    assert r.exit_code == 0, r.output


# 7 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_a_short_runs_figures_are_not_stretched_by_a_bound_beyond_them(tmp_path):
    from PIL import Image

    out = tmp_path / "o"
    r = invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "5", "--figures", "png")
    assert r.exit_code == 0, r.output
    w, h = Image.open(out / "figures" / "case1_ic1_tc15_errors.png").size
    assert w < 1.5 * 8 * 130 and h < 1.5 * 6.5 * 130  # the 8 × 6.5 in figure at 130 dpi


def test_a_falsification_budget_too_small_for_its_phases_is_refused(tmp_path):
    f = tmp_path / "f.toml"
    f.write_text('base = "case1_ic1_tc15_levant"\nbudget = 20\nbatch = 16\n[search.fault]\n'
                 'k = {low = [0,0,0,0,0], high = [0.2,0,0,0,0]}\n')
    r = invoke("falsify", f, "--out", tmp_path / "o")
    assert r.exit_code == 2 and "budget = 20" in r.output and "gradient.share" in r.output
    assert not (tmp_path / "o").exists()


def test_compare_progress_names_its_scenario_when_resuming(tmp_path):
    from ptauv.compare import compare_from_dict, run_compare

    cmp = compare_from_dict({"t_final": 0.2, "controllers": {"pd": {"kind": "pd"}},
                             "scenarios": {"alpha": {"base": "case1_ic1_tc15"}}})
    run_compare(cmp, tmp_path / "o", workers=0, progress=False, figures=False,
                log=lambda s: None)
    lines: list[str] = []
    run_compare(cmp, tmp_path / "o", workers=0, progress=False, figures=False, resume=True,
                log=lines.append)
    assert any(s.startswith("alpha: resuming: 1 of 1 chunks") for s in lines), lines
    prov = json.loads((tmp_path / "o" / "provenance.json").read_text())
    assert prov["workers"] == {}  # in-process: no worker computed a chunk


def test_show_prints_integer_seeds_as_integers(tmp_path):
    s = tmp_path / "s.toml"
    s.write_text('base = "case1_ic1_tc15_levant"\n[sensors]\nseed = 7\n[current]\nseed = 3\n')
    r = invoke("show", s)
    assert r.exit_code == 0, r.output
    assert "\nseed = 7\n" in r.output and "\nseed = 3\n" in r.output
    assert "seed = 7.0" not in r.output
