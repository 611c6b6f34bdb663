"""No traceback for any user input, nothing written on refusal, no sweep ever adopts another's
results — one test per item of the reliability issue, through the CLI as a user runs it."""

from __future__ import annotations

import json
import shutil
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from ptauv.cli import app

runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def _refused(r, *fragments: str) -> None:
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    for f in fragments:
        assert f in r.output, (f, r.output)


def _write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text))
    return path


SWEEP = """
name = "rel"
base = "case1_ic1_tc15"
runs = 4
seed = {seed}
chunk_size = 2
t_final = 1.0
[sample.initial]
kind = "box"
half_width = [0.1, 0.1, 0.0, 0.0, 0.0]
"""


# 1 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_sweep_never_adopts_another_sweeps_chunks(tmp_path):
    a = _write(tmp_path / "a.toml", SWEEP.format(seed=7))
    b = _write(tmp_path / "b.toml", SWEEP.format(seed=8))
    d = tmp_path / "D"
    r = invoke("sweep", a, "--out", d, "--workers", "0", "--no-progress")
    assert r.exit_code == 0, r.output
    (d / "sweep.json").unlink()
    (d / "runs.parquet").unlink()
    sorted((d / "chunks").glob("chunk-*.parquet"))[0].unlink()
    for extra in ([], ["--resume"]):
        r = invoke("sweep", b, "--out", d, "--workers", "0", "--no-progress", *extra)
        _refused(r, "another or an unknown sweep")
    assert not (d / "runs.parquet").exists()
    # the sweep that wrote them resumes them
    r = invoke("sweep", a, "--out", d, "--workers", "0", "--no-progress", "--resume")
    assert r.exit_code == 0, r.output
    assert "resuming: 1 of 2 chunks" in r.output


def test_chunks_without_fingerprint_are_refused(tmp_path):
    a = _write(tmp_path / "a.toml", SWEEP.format(seed=7))
    d = tmp_path / "D"
    (d / "chunks").mkdir(parents=True)
    pd.DataFrame({"run_id": ["c00-s000000"]}).to_parquet(d / "chunks" /
                                                         "chunk-c00-s0000000.parquet")
    # no manifest proves the chunk ptauv's: foreign (reliability issue III, item 2)
    _refused(invoke("sweep", a, "--out", d, "--workers", "0", "--resume"), "did not write",
             "chunks/chunk-c00-s0000000.parquet")
    # a manifest proving its bytes (as an old ptauv's files would be once recorded): the
    # chunk's missing fingerprint is what refuses it
    from ptauv import ownership

    ownership.record(d, [d / "chunks" / "chunk-c00-s0000000.parquet"])
    _refused(invoke("sweep", a, "--out", d, "--workers", "0", "--resume"), "no fingerprint")


# 2 ------------------------------------------------------------------------------------------
def test_output_path_errors_come_before_any_compute(tmp_path):
    f = tmp_path / "F"
    f.write_text("not a directory")
    t0 = time.perf_counter()
    _refused(invoke("run", "case1_ic1_tc15", "--out", f, "--t-final", "1"), "is a file")
    _refused(invoke("reproduce", "case2", "--out", "/proc/x", "--t-final", "1"), "/proc")
    sw = _write(tmp_path / "s.toml", SWEEP.format(seed=1))
    _refused(invoke("sweep", sw, "--out", f, "--workers", "0"), "is a file")
    _refused(invoke("run", "case1_ic1_tc15", "--out", f / "sub"), "is a file")
    assert time.perf_counter() - t0 < 20  # nothing was simulated
    assert f.read_text() == "not a directory"


# 3 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_controller_without_bound_writes_complete_outputs(tmp_path):
    p = _write(tmp_path / "pd.toml", """
        base = "case1_ic1_tc15"
        [simulation]
        t_final = 2.0
        [controller]
        kind = "pd"
        """)
    out = tmp_path / "o"
    r = invoke("run", p, "--out", out)
    assert r.exit_code == 0, r.output
    assert "no bound" in r.output
    m = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert m["bound_s"] is None and m["settled_within_bound"] is None and m["T_c"] is None
    assert list((out / "figures").glob("*.png")) and list((out / "results").glob("*.nc"))
    assert (out / "provenance.json").is_file()


# 4 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_only_on_a_diverged_run_and_the_rerun_command(tmp_path):
    # every draw starts inside the 14° pitch limit; the highest overshoot it (pitch rate 1 rad/s)
    _write(tmp_path / "base.toml", 'base = "case1_ic1_tc15"\n[simulation]\n'
                                   "pitch_limit_deg = 14.0\n[initial]\n"
                                   "nu0 = [0.0, 0.0, 0.0, 1.0, 0.0]\n")
    sw = _write(tmp_path / "div.toml", """
        name = "div"
        base = "base.toml"
        runs = 6
        chunk_size = 6
        t_final = 1.0
        [sample.initial]
        kind = "box"
        half_width = [0.0, 0.0, 0.0, 0.03, 0.0]
        """)
    out = tmp_path / "out"
    r = invoke("sweep", sw, "--out", out, "--workers", "0", "--no-progress")
    assert r.exit_code == 0, r.output
    table = pd.read_parquet(out / "runs.parquet")
    bad = table[table.status != 0]["run_id"].iloc[0]
    summary = (out / "summary.md").read_text()
    cmd = f"ptauv sweep {sw.resolve()} --out {out.resolve()} --only {bad}"
    assert cmd in summary
    r = invoke("sweep", sw, "--out", out, "--only", bad)
    assert r.exit_code == 1, r.output
    assert "Traceback" not in r.output and "pitch limit" in r.output
    m = json.loads((out / "only" / bad / "metrics.json").read_text())["runs"][0]
    assert m["status"] == "pitch limit" and m["fail_time"] > 0
    assert (out / "only" / bad / "provenance.json").is_file()


# 5 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value,fragments", [
    ("inf", ["simulation.t_final", "finite"]),
    ("nan", ["simulation.t_final", "finite"]),
    ("0.0015", ["simulation.t_final", "whole multiple of dt"]),
    ("1e7", ["simulation.t_final", "less than or equal to 1000000"]),
    ("2.005", ["simulation.log_interval", "0.01", "divisor of t_final = 2.005"]),
    ("0", ["simulation.t_final", "greater than 0"]),
])
def test_overrides_are_validated_like_the_file(tmp_path, value, fragments):
    _refused(invoke("run", "case1_ic1_tc15", "--out", tmp_path / "o", "--t-final", value),
             *fragments)
    assert not (tmp_path / "o").exists()
    # the same value in the file gives the same message
    p = _write(tmp_path / "s.toml", f'base = "case1_ic1_tc15"\n[simulation]\nt_final = {value}\n')
    r = invoke("run", p, "--out", tmp_path / "o")
    _refused(r, *fragments)


def test_reproduce_override_is_validated_before_anything_runs(tmp_path):
    _refused(invoke("reproduce", "case1", "--out", tmp_path / "c", "--t-final", "0.0015"),
             "simulation.t_final", "whole multiple of dt")
    assert not (tmp_path / "c").exists()


# 6 ------------------------------------------------------------------------------------------
def test_unreadable_content(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    _refused(invoke("run", bad, "--out", tmp_path / "o"), "UTF-8", str(bad))
    _refused(invoke("show", bad), "UTF-8")
    _refused(invoke("sweep", bad, "--out", tmp_path / "o"), "UTF-8")
    broken = _write(tmp_path / "broken.toml", "this is = = not toml\n")
    child = _write(tmp_path / "child.toml", 'base = "broken.toml"\n')
    _refused(invoke("run", child, "--out", tmp_path / "o"), "broken.toml", "not valid TOML")
    assert broken.is_file() and not (tmp_path / "o").exists()


# 7 ------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_no_silent_overwrite(tmp_path):
    out = tmp_path / "o"
    assert invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "1").exit_code == 0
    _refused(invoke("run", "case1_ic2_tc15", "--out", out, "--t-final", "1"),
             "already holds ptauv outputs", "--overwrite")
    r = invoke("run", "case1_ic2_tc15", "--out", out, "--t-final", "1", "--overwrite")
    assert r.exit_code == 0, r.output
    assert not (out / "results" / "case1_ic1_tc15.nc").exists()  # nothing mixed
    assert (out / "results" / "case1_ic2_tc15.nc").is_file()
    (out / "notes.txt").write_text("mine")
    _refused(invoke("run", "case1_ic2_tc15", "--out", out, "--overwrite"),
             "did not write", "notes.txt")
    assert (out / "notes.txt").read_text() == "mine"
    sw = _write(tmp_path / "s.toml", SWEEP.format(seed=1))
    _refused(invoke("sweep", sw, "--out", out, "--workers", "0"), "did not write")
    _refused(invoke("reproduce", "case1", "--out", out, "--t-final", "1"), "did not write")


# 8 ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("body,fragments", [
    ("[simulation]\nt_final = nan\n", ["simulation.t_final", "must be a finite number"]),
    ("[initial]\neta0 = [0, 0, 0, 1.5009831567151233, 0]\n",
     ["initial.eta0[3]", "pitch limit", "85°"]),
    ("[controller]\np1 = 2.0\n", ["controller.p1 = 2.0"]),
])
def test_smaller_refusals(tmp_path, body, fragments):
    p = _write(tmp_path / "s.toml", 'base = "case1_ic1_tc15"\n' + body)
    r = invoke("run", p, "--out", tmp_path / "o")
    _refused(r, *fragments)
    assert "controller.smc" not in r.output
    _refused(invoke("show", p), *fragments)  # show validates as run does
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_huge_jobs_are_refused_with_the_numbers(tmp_path):
    p = _write(tmp_path / "s.toml", 'base = "case1_ic1_tc15"\n[simulation]\nt_final = 100000.0\n'
                                    "log_interval = 0.001\n")
    _refused(invoke("run", p, "--out", tmp_path / "o"), "memory", "GB")
    sw = _write(tmp_path / "w.toml", 'name = "big"\nbase = "case1_ic1_tc15"\nruns = 10000000\n'
                                     "chunk_size = 1\n")
    _refused(invoke("sweep", sw, "--out", tmp_path / "o2"), "chunks", "chunk_size")
    assert not (tmp_path / "o").exists() and not (tmp_path / "o2").exists()


def test_plan_is_printed(tmp_path):
    r = invoke("run", "case1_ic1_tc15", "--out", tmp_path / "o", "--t-final", "1")
    assert r.exit_code == 0 and "plan: 1,000 RK4 steps" in r.output


def test_small_sweep_pads_to_its_size_and_bad_ids(tmp_path):
    from ptauv.sweep import SweepError, load_sweep

    p = _write(tmp_path / "s.toml", SWEEP.format(seed=1).replace("chunk_size = 2",
                                                                 "chunk_size = 500"))
    assert load_sweep(p).batch_size == 4
    q = _write(tmp_path / "q.toml", SWEEP.format(seed=1).replace(
        "runs = 4", 'runs = 4\ntrajectories = ["c0-s1"]'))
    with pytest.raises(SweepError, match="trajectories.0"):
        load_sweep(q)
    _refused(invoke("sweep", q, "--out", tmp_path / "o"), "trajectories.0", "c0-s1")


def test_bad_scheduler_address(tmp_path, monkeypatch):
    from ptauv.sweep import cluster

    monkeypatch.setattr(cluster, "SCHEDULER_TIMEOUT_S", 2.0)
    p = _write(tmp_path / "s.toml", SWEEP.format(seed=1))
    t0 = time.perf_counter()
    r = invoke("sweep", p, "--out", tmp_path / "o", "--scheduler", "tcp://127.0.0.1:9")
    _refused(r, "--scheduler tcp://127.0.0.1:9", "no Dask scheduler answered")
    assert time.perf_counter() - t0 < 30
    assert not (tmp_path / "o").exists()  # connected before anything is created
    r = invoke("sweep", p, "--out", tmp_path / "o", "--scheduler", "not-an-address")
    _refused(r, "--scheduler not-an-address", "[SCHEME://]HOST:PORT")
    # `ptauv worker`: a malformed or unreachable address in one line, exit 2, within its
    # --timeout (reliability issue III, item 4)
    _refused(invoke("worker", "not-an-address"), "ptauv worker not-an-address",
             "[SCHEME://]HOST:PORT")
    t0 = time.perf_counter()
    _refused(invoke("worker", "tcp://127.0.0.1:9", "--timeout", "2"),
             "ptauv worker tcp://127.0.0.1:9", "no Dask scheduler answered")
    assert time.perf_counter() - t0 < 10


@pytest.mark.slow
def test_corrupted_chunk_is_recomputed_on_resume(tmp_path):
    p = _write(tmp_path / "s.toml", SWEEP.format(seed=3))
    out = tmp_path / "o"
    assert invoke("sweep", p, "--out", out, "--workers", "0", "--no-progress").exit_code == 0
    full = pd.read_parquet(out / "runs.parquet")
    chunk = sorted((out / "chunks").glob("chunk-*.parquet"))[1]
    chunk.write_bytes(b"PAR1garbage")
    (out / "runs.parquet").unlink()
    r = invoke("sweep", p, "--out", out, "--workers", "0", "--no-progress", "--resume")
    assert r.exit_code == 0, r.output
    assert "unreadable" in r.output
    pd.testing.assert_frame_equal(pd.read_parquet(out / "runs.parquet"), full)


def test_sweep_file_must_name_its_base(tmp_path):
    p = _write(tmp_path / "empty.toml", "")
    _refused(invoke("sweep", p, "--out", tmp_path / "o"), "base", "required")


def test_unknown_case_and_missing_files(tmp_path):
    _refused(invoke("reproduce", "case9", "--out", tmp_path / "o"), "case9")
    _refused(invoke("run", tmp_path / "nope.toml"), "no scenario file or preset")
    _refused(invoke("run", tmp_path, "--out", tmp_path / "o"), "is a directory")
    _refused(invoke("sweep", tmp_path / "nope.toml"), "no sweep file")


# internal errors and provenance -------------------------------------------------------------
def test_internal_error_exits_3_with_the_traceback_saved(tmp_path, monkeypatch):
    import ptauv.runner

    def boom(*a, **k):
        raise RuntimeError("simulated bug")

    monkeypatch.setattr(ptauv.runner, "run_and_write", boom)
    out = tmp_path / "o"
    r = invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "1")
    assert r.exit_code == 3, r.output
    assert "internal error" in r.output and "Traceback" not in r.output
    log = out / "error.log"
    assert "simulated bug" in log.read_text() and "Traceback" in log.read_text()
    r = invoke("--debug", "run", "case1_ic1_tc15", "--out", tmp_path / "d", "--t-final", "1")
    assert isinstance(r.exception, RuntimeError)


@pytest.mark.slow
def test_provenance_is_written_last_everywhere(tmp_path):
    out = tmp_path / "o"
    assert invoke("run", "case1_ic1_tc15", "--out", out, "--t-final", "1").exit_code == 0
    prov = json.loads((out / "provenance.json").read_text())
    for key in ("ptauv_version", "git_commit", "python", "jax", "jaxlib", "XLA_FLAGS", "device",
                "command", "inputs_sha256", "seeds", "start", "end", "outputs"):
        assert key in prov, key
    assert "preset:case1_ic1_tc15" in prov["inputs_sha256"]
    assert "metrics.json" in prov["outputs"]
    newest = max(p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file())
    assert (out / "provenance.json").stat().st_mtime_ns == newest
    sw = _write(tmp_path / "s.toml", SWEEP.format(seed=5))
    assert invoke("sweep", sw, "--out", tmp_path / "w", "--workers", "0",
                  "--no-progress").exit_code == 0
    prov = json.loads((tmp_path / "w" / "provenance.json").read_text())
    assert prov["seeds"] == {"seed": 5} and str(sw.resolve()) in prov["inputs_sha256"]
    assert prov["sweep_fingerprint"]


@pytest.mark.slow
def test_resume_with_another_version_is_refused(tmp_path, monkeypatch):
    import ptauv
    import ptauv.sweep.sampling as sampling

    p = _write(tmp_path / "s.toml", SWEEP.format(seed=4))
    out = tmp_path / "o"
    assert invoke("sweep", p, "--out", out, "--workers", "0", "--no-progress").exit_code == 0
    monkeypatch.setattr(sampling, "__version__", "9.9.9")
    monkeypatch.setattr(ptauv, "__version__", "9.9.9")
    _refused(invoke("sweep", p, "--out", out, "--workers", "0", "--resume"),
             "different sweep", "written by ptauv")
    shutil.rmtree(out)


def test_figures_option(tmp_path):
    r = invoke("run", "case1_ic1_tc15", "--out", tmp_path / "n", "--t-final", "1",
               "--figures", "none")
    assert r.exit_code == 0, r.output
    assert not (tmp_path / "n" / "figures").exists() and (tmp_path / "n" / "metrics.json").is_file()
    r = invoke("run", "case1_ic1_tc15", "--out", tmp_path / "p", "--t-final", "1",
               "--figures", "png")
    assert r.exit_code == 0 and not list((tmp_path / "p" / "figures").glob("*.svg"))
    assert list((tmp_path / "p" / "figures").glob("*.png"))
    _refused(invoke("run", "case1_ic1_tc15", "--out", tmp_path / "q", "--figures", "gif"),
             "--figures", "gif")
