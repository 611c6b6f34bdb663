"""Sweeps: equivalence with single runs, seeding, resume, divergence, Dask ≡ in-process."""

import json
import textwrap

import numpy as np
import pandas as pd
import pytest

from ptauv.runner import run_spec
from ptauv.sweep import SweepError, load_sweep, run_one, run_sweep, sweep_from_dict

SMALL = """
name = "small"
base = "case1_ic1_tc15"
runs = 6
seed = 11
chunk_size = 4
t_final = 4.0
log_interval = 0.05
trajectories = ["c01-s000002"]

[sample.initial]
kind = "ball"
around = "reference"
radius = [0.5, 0.5, 0.1, 0.2, 0.2]

[sample.fault]
k = { low = [0.0, 0.0, 0.0, 0.0, 0.0], high = [0.3, 0.3, 0.3, 0.3, 0.3] }
onset = { low = [0.0, 0.0, 0.0, 0.0, 0.0], high = [2.0, 2.0, 2.0, 2.0, 2.0] }

[sample.disturbance]
amplitude_scale = { low = 0.5, high = 2.0 }

[grid]
T_c = [15.0, 20.0]
"""


def _sweep_file(tmp_path, text=SMALL, name="sw.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.fixture(scope="module")
def small_inprocess(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    sw = load_sweep(_sweep_file(tmp))
    table = run_sweep(sw, tmp / "out", workers=0, progress=False, log=lambda s: None)
    return sw, tmp, table


DOFS = ("x", "y", "z", "theta", "psi")
METRIC_COLS = (["settling_overall_s"] + [f"settling_{d}_s" for d in DOFS]
               + [f"{p}_{d}" for p in ("max_tau_c", "max_tau_sat", "sat_frac", "obs_err",
                                       "final_err") for d in DOFS])


@pytest.mark.slow
def test_table_shape_ids_and_float64(small_inprocess):
    sw, tmp, table = small_inprocess
    assert len(table) == 12 and table["run_id"].is_unique
    assert list(table["run_id"][:2]) == ["c00-s000000", "c00-s000001"]
    assert set(table["grid_T_c"]) == {15.0, 20.0}
    for col in METRIC_COLS:
        assert table[col].dtype == np.float64, col
    # the same samples are reused in every cell (common random numbers)
    a = table[table.cell == 0].reset_index(drop=True)
    b = table[table.cell == 1].reset_index(drop=True)
    np.testing.assert_array_equal(a["eta0_x"], b["eta0_x"])
    np.testing.assert_array_equal(a["k_psi"], b["k_psi"])
    assert (tmp / "out" / "trajectories" / "c01-s000002.nc").is_file()
    assert (tmp / "out" / "summary.md").is_file()
    assert (tmp / "out" / "figures" / "settling_ratio_hist.png").is_file()


@pytest.mark.slow
def test_sweep_rows_equal_single_runs(small_inprocess):
    sw, _, table = small_inprocess
    for rid in ["c00-s000000", "c00-s000005", "c01-s000003"]:
        cell, sample = sw.parse_id(rid)
        r = run_spec(sw.scenario(cell, sample))
        row = table.set_index("run_id").loc[rid]
        m = r.metrics
        assert row["settling_overall_s"] == pytest.approx(m["settling_time_overall_s"], abs=1e-12)
        np.testing.assert_allclose([row[f"max_tau_c_{d}"] for d in DOFS],
                                   m["max_abs_tau_commanded"], rtol=1e-9)
        np.testing.assert_allclose([row[f"final_err_{d}"] for d in DOFS],
                                   m["final_abs_error"], rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose([row[f"settling_{d}_s"] for d in DOFS],
                                   m["settling_time_s"], atol=1e-12)
        np.testing.assert_allclose(np.asarray(r.scenario.eta0),
                                   [row[f"eta0_{d}"] for d in DOFS])


def test_only_reruns_one_id(small_inprocess, tmp_path):
    sw, _, table = small_inprocess
    r = run_one(sw, "c01-s000004", tmp_path)
    row = table.set_index("run_id").loc["c01-s000004"]
    assert r.metrics["settling_time_overall_s"] == pytest.approx(row["settling_overall_s"])
    assert (tmp_path / "only" / "c01-s000004" / "c01-s000004.toml").is_file()
    with pytest.raises(SweepError, match="outside this sweep"):
        sw.parse_id("c05-s000000")


def test_same_seed_same_samples_different_seed_different():
    raw = __import__("tomllib").loads(SMALL)
    a, b = sweep_from_dict(raw), sweep_from_dict(raw)
    c = sweep_from_dict({**raw, "seed": 12})
    for s in range(6):
        assert a.scenario_dict(0, s) == b.scenario_dict(0, s)
    assert a.scenario_dict(0, 0)["initial"]["eta0"] != c.scenario_dict(0, 0)["initial"]["eta0"]
    # samples do not depend on chunking
    d = sweep_from_dict({**raw, "chunk_size": 1})
    assert a.scenario_dict(1, 3) == d.scenario_dict(1, 3)


@pytest.mark.slow
def test_same_seed_identical_table(small_inprocess, tmp_path):
    sw, tmp, table = small_inprocess
    again = run_sweep(load_sweep(_sweep_file(tmp_path)), tmp_path / "o", workers=0,
                      progress=False, log=lambda s: None)
    pd.testing.assert_frame_equal(table, again)


@pytest.mark.slow
def test_resume_after_interruption(small_inprocess, tmp_path):
    _, _, full = small_inprocess
    sw = load_sweep(_sweep_file(tmp_path))
    out = tmp_path / "o"
    assert run_sweep(sw, out, workers=0, progress=False, max_chunks=2, log=lambda s: None) is None
    done = sorted(p.name for p in (out / "chunks").glob("chunk-*.parquet"))
    assert len(done) == 2 and not (out / "runs.parquet").exists()
    stamps = {p: (out / "chunks" / p).stat().st_mtime_ns for p in done}
    # a half-written temporary file from a killed process must not count as a chunk (as
    # ptauv writes one: announced in the directory's manifest first, then written)
    from ptauv import ownership

    tmp = out / "chunks" / ".chunk-c01-s0000004.parquet.tmp-999"
    ownership.announce(out, tmp)
    tmp.write_bytes(b"partial")
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(sw, out, workers=0, progress=False, log=lambda s: None)
    table = run_sweep(sw, out, workers=0, progress=False, resume=True, log=lambda s: None)
    pd.testing.assert_frame_equal(table, full)
    assert table["run_id"].is_unique and len(table) == 12
    for p, t in stamps.items():  # finished chunks were not redone
        assert (out / "chunks" / p).stat().st_mtime_ns == t


def test_changed_sweep_refuses_old_directory(small_inprocess, tmp_path):
    sw = load_sweep(_sweep_file(tmp_path))
    run_sweep(sw, tmp_path / "o", workers=0, progress=False, max_chunks=1, log=lambda s: None)
    other = load_sweep(_sweep_file(tmp_path, SMALL.replace("seed = 11", "seed = 3"), "b.toml"))
    with pytest.raises(SweepError, match="different sweep"):
        run_sweep(other, tmp_path / "o", workers=0, progress=False, resume=True,
                  log=lambda s: None)


@pytest.mark.slow
def test_diverging_run_is_marked_and_sweep_continues(tmp_path):
    # a base that starts pitching up at 1 rad/s with a 14° pitch limit: every sample starts
    # inside the limit; those starting highest overshoot it in the first 0.2 s, the rest run
    (tmp_path / "base.toml").write_text('base = "case1_ic1_tc15"\n[simulation]\n'
                                        "pitch_limit_deg = 14.0\n[initial]\n"
                                        "nu0 = [0.0, 0.0, 0.0, 1.0, 0.0]\n")
    text = """
    name = "div"
    base = "base.toml"
    runs = 8
    seed = 0
    chunk_size = 8
    t_final = 2.0
    log_interval = 0.05
    [sample.initial]
    kind = "box"
    half_width = [0.0, 0.0, 0.0, 0.03, 0.0]
    """
    sw = load_sweep(_sweep_file(tmp_path, text))
    table = run_sweep(sw, tmp_path / "o", workers=0, progress=False, log=lambda s: None)
    assert len(table) == 8
    bad = table[table.status != 0]
    good = table[table.status == 0]
    assert len(bad) >= 1 and len(good) >= 1
    assert (bad["status"] == 2).all() and (bad["fail_time"] > 0).all()
    assert bad["eta0_theta"].min() > good["eta0_theta"].max()
    assert bad["fail_time"].notna().all() and (bad["fail_quantity"] != "").all()
    assert not bad["within_bound"].any()
    assert good["fail_time"].isna().all()
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert f"Diverged or stopped runs: {len(bad)}." in summary
    from ptauv.sim.metrics import clopper_pearson  # the fraction comes with its 95 % interval

    lo, hi = clopper_pearson(int(table["within_bound"].sum()), len(table))
    assert f"[{lo:.3f}, {hi:.3f}]" in summary


@pytest.mark.slow
def test_dask_localcluster_equals_inprocess(small_inprocess, tmp_path):
    _, _, table = small_inprocess
    sw = load_sweep(_sweep_file(tmp_path))
    dask_table = run_sweep(sw, tmp_path / "d", workers=2, progress=False, log=lambda s: None)
    pd.testing.assert_frame_equal(dask_table, table)
    man = json.loads((tmp_path / "d" / "sweep.json").read_text())
    assert man["n_chunks"] == 4


@pytest.mark.slow
def test_scheduler_address_path(small_inprocess, tmp_path):
    from dask.distributed import LocalCluster

    _, _, table = small_inprocess
    sw = load_sweep(_sweep_file(tmp_path))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        t = run_sweep(sw, tmp_path / "s", scheduler=cluster.scheduler_address, progress=False,
                      log=lambda s: None)
    pd.testing.assert_frame_equal(t, table)


@pytest.mark.parametrize("patch,fragment", [
    ("runs = 6", "runs = 0"),
    ("chunk_size = 4", "chunk_size = -1"),
    ("radius = [0.5, 0.5, 0.1, 0.2, 0.2]", "radius = [0.5, 0.5]"),
    ('k = { low = [0.0, 0.0, 0.0, 0.0, 0.0], high = [0.3, 0.3, 0.3, 0.3, 0.3] }',
     'k = { low = [0.0, 0.0, 0.0, 0.0, 0.0], high = [1.0, 0.3, 0.3, 0.3, 0.3] }'),
    ("T_c = [15.0, 20.0]", "T_c = [15.0, -2.0]"),
    ('base = "case1_ic1_tc15"', 'base = "nope"'),
    ('trajectories = ["c01-s000002"]', 'trajectories = ["c09-s000002"]'),
    ("seed = 11", "seeed = 11"),
    ("radius = [0.5, 0.5, 0.1, 0.2, 0.2]", "radius = [0.5, 0.5, 0.1, 1.6, 0.2]"),
])
def test_invalid_sweep_files(tmp_path, patch, fragment):
    p = _sweep_file(tmp_path, SMALL.replace(patch, fragment))
    with pytest.raises(SweepError) as info:
        load_sweep(p)
    assert str(info.value)


def test_example_sweep_file_is_valid():
    from pathlib import Path

    sw = load_sweep(Path(__file__).parents[1] / "examples" / "sweep_case1_1000.toml")
    assert sw.n_runs == 1000 and len(sw.chunks()) == 8
    eta0 = np.array([sw.scenario_dict(0, s)["initial"]["eta0"] for s in range(50)])
    ic1 = np.array([0.5, 1.5, -0.05, np.pi / 18, np.pi / 9])
    ic2 = np.array([1.6, 0.7, -0.01, np.pi / 6, np.pi / 6])
    near = np.minimum(np.abs(eta0 - ic1).max(axis=1), np.abs(eta0 - ic2).max(axis=1))
    assert np.all(near <= 0.3 + 1e-12)


def test_plan_memory_counts_trajectories_only_where_logged(tmp_path):
    """Chunks keep online metrics only, unless a run of theirs is in ``trajectories``."""
    from ptauv.sweep.driver import plan

    with_traj = load_sweep(_sweep_file(tmp_path))
    without = load_sweep(_sweep_file(tmp_path, SMALL.replace(
        'trajectories = ["c01-s000002"]', "trajectories = []"), name="nt.toml"))
    assert plan(without)["chunk_memory"] < 0.1 * plan(with_traj)["chunk_memory"]
    assert plan(without)["chunk_memory"] == without.batch_size * 4096.0


@pytest.mark.slow
def test_sampled_model_errors_reach_the_run_and_match_its_rerun(tmp_path):
    """[sample.controller_model] draws the % errors per run (drawn after the other tables, so
    adding it leaves the other draws unchanged); the row equals the re-run of its scenario."""
    text = SMALL.replace('base = "case1_ic1_tc15"', 'base = "case1_ic1_tc15_levant"').replace(
        "runs = 6", "runs = 3").replace("t_final = 4.0", "t_final = 1.0").replace(
        'trajectories = ["c01-s000002"]', "trajectories = []")
    plain = load_sweep(_sweep_file(tmp_path, text, "plain.toml"))
    text += textwrap.dedent("""
        [sample.controller_model]
        added_mass = { low = [-20, -20, -20, -20, -20], high = [20, 20, 20, 20, 20] }
        z_B = { low = -20.0, high = 20.0 }
        """)
    sw = load_sweep(_sweep_file(tmp_path, text))
    for s in range(3):
        a, b = plain.draw(s), sw.draw(s)
        np.testing.assert_array_equal(a["fault", "k"], b["fault", "k"])
        assert -20 <= b["controller_model", "z_B"] <= 20
        assert np.all(np.abs(b["controller_model", "added_mass"]) <= 20)
    spec = sw.scenario(1, 2)
    assert spec.scenario.controller_model is not None
    assert list(spec.to_dict()["controller_model"]["added_mass"]) == list(
        sw.draw(2)["controller_model", "added_mass"])
    table = run_sweep(sw, tmp_path / "out", workers=0, progress=False, log=lambda s: None)
    row = table.set_index("run_id").loc["c01-s000002"]
    m = run_spec(spec).metrics
    np.testing.assert_allclose([row[f"max_tau_c_{d}"] for d in DOFS],
                               m["max_abs_tau_commanded"], rtol=1e-9)
    np.testing.assert_allclose([row[f"iae_{d}"] for d in DOFS], m["iae"], rtol=1e-9)
    unmodelled = run_spec(plain.scenario(1, 2)).metrics  # the model error changes the run
    assert np.max(np.abs(np.subtract(m["iae"], unmodelled["iae"]))) > 1e-6
    with pytest.raises(SweepError, match="oracle observer"):
        load_sweep(_sweep_file(tmp_path, text.replace("case1_ic1_tc15_levant",
                                                       "case1_ic1_tc15"), "o.toml"))


def test_sampled_initial_pitch_beyond_the_pitch_limit_is_refused(tmp_path):
    """The scenario's rule (|θ(0)| inside simulation.pitch_limit_deg) holds for the pitches a
    sweep can draw, not only for 90°: a draw between the limit and 90° is refused at load."""
    (tmp_path / "base.toml").write_text('base = "case1_ic1_tc15"\n[simulation]\n'
                                        "pitch_limit_deg = 12.0\n")
    text = """
    base = "base.toml"
    runs = 8
    [sample.initial]
    kind = "box"
    half_width = [0.0, 0.0, 0.0, 0.1, 0.0]
    """
    with pytest.raises(SweepError, match=r"sample\.initial\.half_width\[3\] = 0\.1: .*12°"):
        load_sweep(_sweep_file(tmp_path, text))
