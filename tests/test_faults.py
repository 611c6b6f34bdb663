"""Faults survived, measured (reliability issue III, item 5): a sweep and a comparison killed
with SIGKILL at ten seeded moments each, placed by ptauv's named phases (``ptauv.phases``),
each kill followed by a ``--resume`` (itself the next one killed), give the uninterrupted run's
table byte for byte, computing no chunk twice beyond the one in flight; a full disk and a
vanished output folder each stop with their own exit code, a message
naming the file, and nothing half-written that a resume would adopt. (A worker that dies under
a real scheduler: ``tests/test_distributed.py``. These kills replace the one kill, timed by
polling for the first chunk, that ``tests/test_sweep.py`` made before.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ptauv.cli import app

SWEEP = """\
name = "kill"
base = "case1_ic1_tc15"
runs = 4
seed = 5
chunk_size = 1
t_final = 0.2
[sample.initial]
kind = "box"
half_width = [0.1, 0.1, 0.0, 0.0, 0.0]
"""
COMPARE = """\
name = "killc"
t_final = 0.2
chunk_size = 1
seed = 3
[controllers.pd]
kind = "pd"
[controllers.pd_soft]
kind = "pd"
kp = [2.0, 2.0, 2.0, 2.0, 2.0]
[scenarios.a]
base = "case1_ic1_tc15"
[scenarios.mc]
base = "case1_ic1_tc15"
runs = 2
[scenarios.mc.sample.initial]
kind = "box"
half_width = [0.1, 0.1, 0.0, 0.0, 0.0]
"""

# One process imports ptauv, pandas, pyarrow and JAX (no backend started) and forks a child
# per command: each child starts XLA afresh and loads the compiled loop from the persistent
# cache, so forty kills and resumes cost seconds, not minutes.
DRIVER = r"""
import json, os, random, signal, sys
from pathlib import Path
import jax, pandas, pyarrow.parquet  # noqa: F401  (imported once, before any backend starts)
import ptauv.cli, ptauv.sweep.driver, ptauv.compare.driver  # noqa: F401

work, kind, trials, seed = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
spec = work / f"{kind}.toml"

def command(out, *extra, kill=None, log=None):
    pid = os.fork()
    if pid == 0:
        os.environ.pop("PTAUV_KILL_AT", None)
        if kill:
            os.environ["PTAUV_KILL_AT"] = kill
        if log:
            os.environ["PTAUV_PHASE_LOG"] = str(log)
        sys.argv = ["ptauv", kind, str(spec), "--out", str(out), "--workers", "0",
                    "--no-progress", "--no-figures", *extra]
        code = 99
        try:
            code = ptauv.cli.main()
        finally:
            os._exit(code if isinstance(code, int) else 1)
    _, status = os.waitpid(pid, 0)
    return -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)

def lines(log):
    return [l.split(" ", 1) for l in log.read_text().splitlines()] if log.is_file() else []

TABLES = {"sweep": ["runs.parquet", "runs.csv"],  # (summary.md names its own --out)
          "compare": ["compare.parquet", "table.csv", "table.md"]}
ref = work / f"{kind}-ref"
assert command(ref, log=work / f"{kind}-ref.log") == 0
chunks = sum(1 for p, _ in lines(work / f"{kind}-ref.log") if p == "chunk.start")
# one directory killed again and again, at seeded moments of the work still left, each kill
# followed by a --resume that is itself the next one killed; the last resume completes it
rng = random.Random(seed)
out, report, done = work / f"{kind}-killed", [], set()
for i in range(trials):
    left = chunks - len(done)
    if left:
        phase = rng.choice(["chunk.start", "chunk.computed", "file.tmp", "chunk.written"])
        n = rng.randint(1, left)
    else:
        phase, n = rng.choice(["table.write", "file.tmp", "provenance.write"]), 1
    log = work / f"{kind}-{i}.log"
    rc = command(out, *(["--resume"] if i else []), kill=f"{phase}:{n}", log=log)
    seen = lines(log)
    started = [d for p, d in seen if p == "chunk.start"]
    report.append({"phase": phase, "n": n, "rc": rc, "redone": sorted(set(started) & done),
                   "in_flight": len(set(started) - {d for p, d in seen
                                                    if p == "chunk.written"})})
    done |= {d for p, d in seen if p == "chunk.written"}
rc = command(out, "--resume", log=work / f"{kind}-last.log")
same = {t: (out / t).read_bytes() == (ref / t).read_bytes() for t in TABLES[kind]
        if (ref / t).is_file()}
report.append({"final": rc, "same": same, "provenance": (out / "provenance.json").is_file(),
               "redone": sorted({d for p, d in lines(work / f"{kind}-last.log")
                                 if p == "chunk.start"} & done)})
print(json.dumps(report))
"""


def _drive(tmp_path: Path, kind: str, trials: int, seed: int) -> list[dict]:
    (tmp_path / f"{kind}.toml").write_text(SWEEP if kind == "sweep" else COMPARE)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PTAUV_KILL")}
    env["PTAUV_BACKGROUND"] = "0"
    r = subprocess.run([sys.executable, "-c", DRIVER, str(tmp_path), kind, str(trials),
                        str(seed)], capture_output=True, text=True, timeout=600, env=env,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize("kind,seed", [("sweep", 2026), ("compare", 12)])
def test_killed_at_seeded_moments_and_resumed_gives_the_same_table(tmp_path, kind, seed):
    *kills, final = _drive(tmp_path, kind, 10, seed)
    assert len(kills) == 10
    for k in kills:
        assert k["rc"] == -9, k  # every seeded moment is reached, and kills
        assert k["redone"] == [], k  # no chunk written before is computed again
        assert k["in_flight"] <= 1, k  # at most the one in flight is lost
    assert len({k["phase"] for k in kills}) >= 3  # during a chunk, writing it, the table
    assert final["final"] == 0 and final["provenance"], final
    assert final["same"] and all(final["same"].values()), final  # byte for byte
    assert final["redone"] == [], final


runner = CliRunner()


def _small_sweep(tmp_path: Path) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(SWEEP)
    return p


def test_a_full_disk_stops_with_its_own_code_and_resumes_identically(tmp_path, monkeypatch):
    from ptauv.sweep import storage

    sw, out = _small_sweep(tmp_path), tmp_path / "o"
    ref = tmp_path / "ref"
    assert runner.invoke(app, ["sweep", str(sw), "--out", str(ref), "--workers", "0",
                               "--no-progress", "--no-figures"]).exit_code == 0
    real, calls = storage.atomic_write, []

    def full(path, write):
        calls.append(path.name)
        if len(calls) == 3:  # the third file: a chunk, half-written when the disk fills
            def half(p):
                p.write_bytes(b"PAR1 half a chunk")
                raise OSError(28, "No space left on device", str(p))
            return real(path, half)
        return real(path, write)

    monkeypatch.setattr(storage, "atomic_write", full)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(out), "--workers", "0",
                            "--no-progress", "--no-figures"])
    assert r.exit_code == 4, r.output
    assert "No space left on device" in r.output and "ENOSPC" in r.output
    assert ".tmp-" in r.output and "--resume" in r.output and "Traceback" not in r.output
    assert not list(out.rglob("*.tmp-*"))  # no partial chunk, nor a table
    assert not (out / "runs.parquet").exists() and not (out / "provenance.json").exists()
    monkeypatch.setattr(storage, "atomic_write", real)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(out), "--workers", "0",
                            "--no-progress", "--resume"])
    assert r.exit_code == 0, r.output
    assert (out / "runs.parquet").read_bytes() == (ref / "runs.parquet").read_bytes()


def test_a_vanished_or_read_only_output_folder_has_its_own_code(tmp_path, monkeypatch):
    from ptauv.sweep import storage

    sw, out = _small_sweep(tmp_path), tmp_path / "o"
    real, calls = storage.atomic_write, []

    def vanish(path, write):
        calls.append(path.name)
        if len(calls) == 3:
            import shutil

            shutil.rmtree(out)  # the folder is removed (or its disk unmounted) meanwhile
        return real(path, write)

    monkeypatch.setattr(storage, "atomic_write", vanish)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(out), "--workers", "0",
                            "--no-progress", "--no-figures"])
    assert r.exit_code == 5, r.output
    assert "vanished or is no longer writable" in r.output and str(out) in r.output
    assert "Traceback" not in r.output
    # a file system remounted read-only (as root, where permissions do not stop writes, the
    # error is injected; elsewhere the folder's write permission is also removed below)
    out1, calls[:] = tmp_path / "o1", []

    def remounted(path, write):
        calls.append(path.name)
        if len(calls) == 3:
            raise OSError(30, "Read-only file system", str(path))
        return real(path, write)

    monkeypatch.setattr(storage, "atomic_write", remounted)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(out1), "--workers", "0",
                            "--no-progress", "--no-figures"])
    assert r.exit_code == 5, r.output
    assert "Read-only file system (EROFS)" in r.output and "Traceback" not in r.output
    assert not (out1 / "provenance.json").exists()
    if os.geteuid() == 0:  # root writes into read-only folders: nothing more to check here
        return
    out2 = tmp_path / "o2"
    calls.clear()

    def read_only(path, write):
        calls.append(path.name)
        if len(calls) == 3:
            out2.chmod(0o500)
            (out2 / "chunks").chmod(0o500)
        return real(path, write)

    monkeypatch.setattr(storage, "atomic_write", read_only)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(out2), "--workers", "0",
                            "--no-progress", "--no-figures"])
    (out2 / "chunks").chmod(0o700)
    out2.chmod(0o700)
    assert r.exit_code == 5, r.output
    assert not (out2 / "provenance.json").exists()


def test_exit_codes_are_documented():
    text = (Path(__file__).parents[1] / "docs" / "errors.md").read_text()
    for code in ("| 4 |", "| 5 |", "| 6 |"):
        assert code in text
