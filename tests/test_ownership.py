"""``--overwrite`` never deletes a file ptauv did not write (reliability issue III, item 2):
ownership is proven by the directory's manifest (size and SHA-256 of every file ptauv wrote),
not guessed from names; anything else stops the command with exit 2, naming ``--out`` and the
first foreign file, before anything is touched."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from typer.testing import CliRunner

from ptauv import ownership
from ptauv.cli import app

runner = CliRunner()
RUN = ["run", "case1_ic1_tc15", "--t-final", "0.2", "--figures", "none"]


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not p.is_symlink()}


def refused(r, out: Path, first: str) -> None:
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    text = " ".join(r.output.split())
    assert f"--out {out}" in text and first in text, text


def test_a_folder_ptauv_never_wrote_is_left_whole(tmp_path):
    out = tmp_path / "o"
    (out / "figures").mkdir(parents=True)
    (out / "figures" / "holiday.jpg").write_bytes(b"\xff\xd8 a photo")
    before = tree(out)
    for extra in ([], ["--overwrite"]):
        refused(invoke(*RUN, "--out", out, *extra), out, "figures/holiday.jpg")
        assert tree(out) == before and sorted(os.listdir(out)) == ["figures"]  # nothing written
    c = tmp_path / "c.toml"
    c.write_text('t_final = 0.2\n[controllers.pd]\nkind = "pd"\n[scenarios.a]\nbase = '
                 '"case1_ic1_tc15"\n')
    co = tmp_path / "co"
    (co / "figures").mkdir(parents=True)
    (co / "report.md").write_text("my report")
    (co / "figures" / "plot.svg").write_text("<svg/>")
    before = tree(co)
    refused(invoke("compare", c, "--out", co, "--workers", "0", "--overwrite", "--no-progress",
                   "--no-figures"), co, "figures/plot.svg")
    assert tree(co) == before


def test_overwrite_replaces_exactly_what_ptauv_wrote(tmp_path):
    out = tmp_path / "o"
    assert invoke(*RUN, "--out", out).exit_code == 0
    assert (out / ownership.MANIFEST).is_file()
    first = tree(out)
    assert "results/case1_ic1_tc15.nc" in first and "provenance.json" in first
    r = invoke("run", "case1_ic2_tc15", "--t-final", "0.2", "--figures", "none", "--out", out,
               "--overwrite")
    assert r.exit_code == 0, r.output
    assert not (out / "results" / "case1_ic1_tc15.nc").exists()
    assert (out / "results" / "case1_ic2_tc15.nc").is_file()
    # a copy of the folder (new timestamps) is still provably ptauv's: its bytes match
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    assert invoke(*RUN, "--out", copy, "--overwrite").exit_code == 0
    # a file of ptauv's that someone changed is no longer ptauv's
    (copy / "metrics.json").write_text('{"mine": true}')
    refused(invoke(*RUN, "--out", copy, "--overwrite"), copy,
            "metrics.json (changed since ptauv wrote it)")
    assert (copy / "metrics.json").read_text() == '{"mine": true}'


def test_links_unknown_entries_and_old_directories_are_foreign(tmp_path):
    out = tmp_path / "o"
    assert invoke(*RUN, "--out", out).exit_code == 0
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "a.jpg").write_bytes(b"photo")
    os.symlink(photos, out / "figures")  # a name ptauv writes, reached through a link
    refused(invoke(*RUN, "--out", out, "--overwrite"), out, "figures (a symbolic link)")
    assert (photos / "a.jpg").read_bytes() == b"photo"
    (out / "figures").unlink()
    # a manifest that arrived with the folder proves only the bytes it describes
    (out / "results" / "notes.txt").write_text("mine")
    refused(invoke(*RUN, "--out", out, "--overwrite"), out,
            "results/notes.txt (not written by ptauv)")
    (out / "results" / "notes.txt").unlink()
    # a ptauv directory of before the manifest: nothing in it is provably ptauv's
    (out / ownership.MANIFEST).unlink()
    refused(invoke(*RUN, "--out", out, "--overwrite"), out, "no manifest")
    assert (out / "metrics.json").is_file()


def test_nested_output_directories_and_announced_temporaries(tmp_path):
    root = tmp_path / "sweep"
    (root / "chunks").mkdir(parents=True)
    ownership.reset(root)
    chunk = root / "chunks" / "chunk-c00-s0000000.parquet"
    chunk.write_bytes(b"chunk")
    ownership.record(root, [chunk])
    tmp = root / "chunks" / ".chunk-c00-s0000001.parquet.tmp-1"
    ownership.announce(root, tmp)
    tmp.write_bytes(b"half")
    only = root / "only" / "c00-s000000"  # `sweep --only`: its own output directory
    (only / "results").mkdir(parents=True)
    ownership.reset(only)
    (only / ".ptauv-command").write_text("run\n")
    (only / "results" / "x.nc").write_bytes(b"nc")
    ownership.record(only, [only / "results" / "x.nc"])
    assert ownership.first_foreign(root) is None
    (only / "results" / "y.nc").write_bytes(b"other")
    assert ownership.first_foreign(root) == "only/c00-s000000/results/y.nc (not written by ptauv)"
    (only / "results" / "y.nc").unlink()
    chunk.write_bytes(b"CHUNK")  # damaged: foreign, except to a resume that recomputes it
    assert "changed since" in ownership.first_foreign(root)
    assert ownership.first_foreign(root, damaged_ok=("chunk-*.parquet",)) is None
    chunk.write_bytes(b"chunk")
    (root / "mine").mkdir()  # an empty folder is no file: neither foreign nor removed
    ownership.remove_owned(root)
    assert sorted(p.relative_to(root).as_posix() for p in root.rglob("*")) == [
        ".ptauv-manifest.jsonl", "mine"]
    assert ownership.read(root) == {}
