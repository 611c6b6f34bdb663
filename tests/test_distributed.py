"""Distributed runs equal in-process runs (issue 21, item 6): with a real ``dask scheduler`` and
workers started as separate processes on 127.0.0.1, a worker that would compute differently
(here: without ptauv's XLA flag) is refused before it computes, naming what differs and how to
start a matching one; a worker started by ``ptauv worker`` gives the in-process sweep bit for
bit, and provenance records its environment."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from helpers import imported, plant_markers
from typer.testing import CliRunner

from ptauv.cli import app

runner = CliRunner()


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(args: list[str], env: dict[str, str], cwd: Path | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, *args], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, cwd=cwd)


def _wait_for_worker(address: str, timeout: float = 60.0, n: int = 1) -> None:
    from dask.distributed import Client

    with Client(address, timeout=timeout) as c:
        c.wait_for_workers(n, timeout=timeout)


def _kill_a_busy_worker(address: str, killed: list[str], timeout: float = 60.0) -> None:
    """SIGKILL the first worker seen computing a task; its address goes into ``killed``."""
    from dask.distributed import Client

    # not the default client: closed while the sweep's client is open, it would restore the
    # dask config to what it was when it was made, under the sweep's feet
    with Client(address, timeout=timeout, set_as_default=False) as c:
        pids = c.run(os.getpid)
        deadline = time.time() + timeout
        while time.time() < deadline:
            busy = [w for w, keys in c.processing().items() if keys and w in pids]
            if busy:
                time.sleep(0.2)  # inside the chunk (its compile, its loop)
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(busy[0])
                return
            time.sleep(0.05)


@pytest.fixture()
def scheduler():
    port = _port()
    env = {**os.environ}
    proc = _start(["-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port",
                   str(port), "--no-dashboard"], env)
    address = f"tcp://127.0.0.1:{port}"
    deadline = time.time() + 30
    while time.time() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                break
        time.sleep(0.2)
    yield address
    proc.terminate()
    proc.wait(10)


@pytest.mark.slow
def test_a_mismatching_worker_is_refused_and_a_ptauv_worker_matches(tmp_path, scheduler):
    sw = tmp_path / "sw.toml"
    sw.write_text(textwrap.dedent("""\
        name = "dist"
        base = "case1_ic1_tc15_levant"
        runs = 16
        chunk_size = 8
        t_final = 1.0
        [sample.initial]
        kind = "box"
        half_width = [0.2, 0.2, 0.05, 0.05, 0.05]
        """))
    plain_env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    plain = _start(["-m", "distributed.cli.dask_worker", scheduler, "--nthreads", "1",
                    "--no-dashboard"], plain_env)
    try:
        _wait_for_worker(scheduler)
        r = runner.invoke(app, ["sweep", str(sw), "--out", str(tmp_path / "bad"), "--scheduler",
                                scheduler, "--no-progress"])
        assert r.exit_code == 2, r.output
        assert "XLA_FLAGS" in r.output and "ptauv worker" in r.output
        assert not (tmp_path / "bad").exists()  # the workers are checked before anything
    finally:
        plain.terminate()
        plain.wait(10)
    # started from a folder holding stdlib-named modules (an unpacked archive): neither
    # `python -m ptauv worker`, nor the dask worker it starts, nor that one's worker process
    # imports them (reliability issue III, item 1)
    folder, markers, killed = tmp_path / "archive", tmp_path / "markers", []
    folder.mkdir()
    plant_markers(folder, markers)
    matching = _start(["-m", "ptauv", "worker", scheduler, "--nworkers", "2"], {**os.environ},
                      cwd=folder)
    try:
        _wait_for_worker(scheduler, n=2)
        # one of the two workers is killed (SIGKILL) while it computes a chunk: the sweep
        # finishes on the other (or on the one its nanny restarts), says so, and equals the
        # in-process sweep bit for bit (reliability issue III, item 5)
        killer = threading.Thread(target=_kill_a_busy_worker, args=(scheduler, killed))
        killer.start()
        r = runner.invoke(app, ["sweep", str(sw), "--out", str(tmp_path / "dist"), "--scheduler",
                                scheduler, "--no-progress", "--overwrite"])
        killer.join(60)
        assert r.exit_code == 0, r.output
        assert killed, "no worker was busy to be killed"
        assert f"worker {killed[0]} left while the sweep ran" in " ".join(r.output.split())
    finally:
        matching.terminate()
        matching.wait(20)
    r = runner.invoke(app, ["sweep", str(sw), "--out", str(tmp_path / "local"), "--workers", "0",
                            "--no-progress"])
    assert r.exit_code == 0, r.output
    assert imported(markers) == []
    dist = pd.read_parquet(tmp_path / "dist" / "runs.parquet")
    local = pd.read_parquet(tmp_path / "local" / "runs.parquet")
    pd.testing.assert_frame_equal(dist, local, check_exact=True)  # bit for bit
    prov = json.loads((tmp_path / "dist" / "provenance.json").read_text())
    envs = list(prov["workers"].values())  # the workers that computed a chunk (one or two)
    assert 1 <= len(envs) <= 3
    for env in envs:
        assert "--xla_cpu_use_fusion_emitters=false" in env["XLA_FLAGS"]
