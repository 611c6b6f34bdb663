"""The float32 loop (issue 23, ``SimConfig(precision="float32")``, ``docs/precision.md``): the
program holds no float64 operation, integer parameters stay exact, results come back as float64
close to the float64 run's, and the modes that cannot run it refuse clearly."""

import dataclasses

import jax
import numpy as np
import pytest

import ptauv
from ptauv.blocks import ParameterError, stack
from ptauv.scenario import ScenarioError, parse_scenario
from ptauv.sim import engine, online, precision
from ptauv.sim.results import simulate

F32 = ptauv.SimConfig(t_final=2.0, precision="float32")


def test_the_float32_program_has_no_float64_operation():
    """The issue: 'the compiled program is checked for leftover float64 operations'. The Case 1
    batch with online metrics (the sweep's program), lowered as run_batch lowers it."""
    scn = ptauv.Scenario()
    batch = precision.prepare(stack([scn, scn]), F32)
    mi = precision.prepare(online.metric_inputs([scn, scn], (0.01,) * 5), F32)
    axes = (0,) * len(jax.tree_util.tree_leaves(batch))
    with precision.loop_precision(F32):
        text = engine._run_batch.lower(batch, F32, mi, False, axes, 2, False).as_text()
    assert "f32" in text
    assert "f64" not in text and "i64" not in text


def test_float32_case1_is_close_to_float64_and_comes_back_as_float64():
    scn = ptauv.Scenario()
    cfg64 = dataclasses.replace(F32, precision="float64")
    a, b = ptauv.run(scn, cfg64), ptauv.run(scn, F32)
    assert b.logs["eta"].dtype == np.float64 and b.final.nu.dtype == np.float64
    assert b.fail_code.dtype == np.int64 and int(b.fail_code) == 0
    d = np.max(np.abs(np.asarray(a.logs["eta"]) - np.asarray(b.logs["eta"])))
    assert 0 < d < 1e-4  # it did run in float32 (not bit-equal), and stays close
    # the values are float32 numbers widened: rounding them to float32 changes nothing
    eta = np.asarray(b.logs["eta"])
    np.testing.assert_array_equal(eta.astype(np.float32).astype(np.float64), eta)


STILL = {"base": "case1_ic1_tc15_levant", "controller": {"kind": "none"},
         "observer": {"kind": "none"}, "disturbance": {"kind": "none"},
         "actuator": {"fault": {"k": [0.0] * 5, "tau_a": [0.0] * 5}},
         "vehicle": {"z_B": 0.0},
         "simulation": {"t_final": 0.5, "log_interval": 0.01, "precision": "float32"}}


def test_noise_seeds_above_2_to_24_stay_exact_in_float32():
    """Seeds 2³² − 1 and 2³² − 2 round to the same float32 number (2³²): kept as uint32 they
    draw different noise."""
    top = 2 ** 32 - 1
    spec = parse_scenario({**STILL, "sensors": {"position_sigma": [0.3, 0.1], "seed": top}})
    assert precision.prepare(spec.scenario, spec.config).sensors.seed == np.uint32(top)
    other = parse_scenario({**STILL, "sensors": {"position_sigma": [0.3, 0.1], "seed": top - 1}})
    a, b = simulate(spec.scenario, spec.config), simulate(other.scenario, other.config)
    assert np.max(np.abs(a["eta_meas"].values - b["eta_meas"].values)) > 1e-3
    assert a.attrs["precision"] == "float32"  # the files say how the run was computed
    from ptauv.runner import metrics_entry

    assert metrics_entry(spec, spec.scenario, spec.config, a)["precision"] == "float32"


def test_precision_is_validated_by_name():
    with pytest.raises(ParameterError, match="precision.*float64.*float32"):
        ptauv.SimConfig(precision="float16")
    with pytest.raises(ParameterError, match="t_final.*2\\^17 steps.*131.072 s"):
        ptauv.SimConfig(t_final=200.0, precision="float32")  # 2e5 steps of 1 ms
    ptauv.SimConfig(t_final=200.0)  # float64 takes it
    ptauv.SimConfig(t_final=100.0, precision="float32")  # the paper's horizon fits
    with pytest.raises(ScenarioError, match="precision"):
        parse_scenario({"simulation": {"precision": "double"}})
    with pytest.raises(ScenarioError, match="simulation.precision.*float64 with \\[thrusters\\]"):
        parse_scenario({"base": "bluerov2_heavy", "simulation": {"precision": "float32"}})
    rov = parse_scenario({"base": "bluerov2_heavy"}).scenario
    with pytest.raises(ValueError, match="float64 with \\[thrusters\\]"):
        ptauv.run(rov, F32)
    # sampled control: the observers measured to keep their verdicts in float32 only
    sampled = {"base": "case1_ic1_tc15_levant",
               "simulation": {"precision": "float32", "control_period": 0.02}}
    with pytest.raises(ScenarioError,
                       match="observer.kind = 'levant' under sampled.*ndo or none.*55 of 100"):
        parse_scenario(sampled)
    ok = parse_scenario({**sampled, "observer": {"kind": "ndo"}})
    assert ok.config.precision == "float32" and ok.config.control_period == 0.02
    parse_scenario({**sampled, "simulation": {"precision": "float32"}})  # continuous: allowed
    with pytest.raises(ScenarioError, match="control_period.*an oracle"):  # the first problem
        parse_scenario({**sampled, "base": "case1_ic1_tc15"})
    lev = parse_scenario({"base": "case1_ic1_tc15_levant"}).scenario
    sampled_cfg = dataclasses.replace(F32, control_period=0.02)
    with pytest.raises(ParameterError, match="observer.kind = 'levant'"):
        ptauv.run(lev, sampled_cfg)
    with jax.enable_x64(False), pytest.raises(ValueError, match="observer.kind = 'levant'"):
        engine.simulate_pure(lev, sampled_cfg)  # the caller's own float32 trace: refused too


def test_float32_refuses_to_run_inside_a_transform():
    scn = ptauv.Scenario()
    with pytest.raises(ValueError, match="outside.*jax.jit"):
        jax.jit(lambda s: ptauv.run(s, F32, logs=False).final.eta)(scn)
    with pytest.raises(ValueError, match="simulate_pure runs float64 only"):
        engine.simulate_pure(scn, F32)


def test_study_files_take_precision_and_the_gradient_tools_refuse_it(tmp_path):
    from ptauv.falsify.spec import FalsifyError, falsify_from_dict
    from ptauv.sweep.sampling import SweepError, sweep_from_dict
    from ptauv.tune.spec import TuneError, tune_from_dict

    sw = sweep_from_dict({"base": "case1_ic1_tc15", "runs": 2, "precision": "float32"})
    assert sw.base.config.precision == "float32"
    assert sweep_from_dict({"base": "case1_ic1_tc15", "runs": 2}).base.config.precision \
        == "float64"
    with pytest.raises(SweepError, match="precision"):
        sweep_from_dict({"base": "case1_ic1_tc15", "runs": 2, "precision": "float16"})
    base = tmp_path / "b32.toml"
    base.write_text('name = "b32"\nbase = "case1_ic1_tc15_levant"\n'
                    '[simulation]\nprecision = "float32"\n')
    assert sweep_from_dict({"base": str(base), "runs": 2}).base.config.precision == "float32"
    with pytest.raises(TuneError, match="precision = 'float32'"):
        tune_from_dict({"base": str(base), "t_final": 3.0, "train": 2, "held_out": 1}, "t.toml")
    with pytest.raises(FalsifyError, match="precision = 'float32'"):
        falsify_from_dict({"base": str(base), "t_final": 3.0, "batch": 2,
                           "search": {"initial": {"eta0": {"low": [0.3, 1.3, -0.1, 0.1, 0.2],
                                                          "high": [0.7, 1.7, 0.0, 0.25, 0.5]}}},
                           "objective": {"window_start": 1.0}}, "f.toml")


def test_float32_sin_cos_polynomial_error_against_numpy():
    """ptauv.model.trig's float32 sin/cos against NumPy's float64 values: within 3 float32 ulp
    (of the result) on |x| ≤ 100 rad, absolute error ≤ 1e-7 on |x| ≤ 1.2e4 rad (the exact
    reduction's range), bounded by 1 everywhere; the float64 path is XLA's own sin/cos (bit for
    bit)."""
    import jax.numpy as jnp

    from ptauv.model import trig

    rng = np.random.default_rng(5)
    f = jax.jit(trig.sincos)
    for hi, max_ulp in ((np.pi / 4, 2.0), (4.0, 3.0), (100.0, 3.0), (1.2e4, None)):
        x = np.concatenate([rng.uniform(-hi, hi, 200_000), [0.0, -0.0, hi, -hi]])
        x = x.astype(np.float32)
        with jax.enable_x64(False):
            s, c = (np.asarray(v, np.float64) for v in f(jnp.asarray(x)))
        for got, ref in ((s, np.sin(x.astype(np.float64))), (c, np.cos(x.astype(np.float64)))):
            assert np.max(np.abs(got - ref)) <= 1e-7
            if max_ulp is not None:
                ulp = np.spacing(np.abs(ref).astype(np.float32)).astype(np.float64)
                assert np.max(np.abs(got - ref) / ulp) <= max_ulp
    with jax.enable_x64(False):
        big = [np.asarray(v) for v in f(jnp.asarray(np.float32([1e7, -3e9, 1e20, np.inf])))]
    assert all(np.all(np.abs(v[:3]) <= 1.0) for v in big) and all(np.isnan(v[3]) for v in big)


def test_float64_sin_cos_polynomial_error_against_numpy():
    """ptauv.model.trig's float64 sin/cos polynomials (fdlibm's reduction and kernels in JAX
    operations, what batches use) against NumPy's: ≤ 2 ulp of the result on |x| ≤ 1e9 rad
    (1 ulp on |x| ≤ 100 rad), absolute error ≤ 1.2e-16 up to 1e12 rad and ≤ 1e-14 at 1e15 rad;
    ±1 and ±1.2e-16 at the quadrant points; NaN for non-finite x."""
    import jax.numpy as jnp

    from ptauv.model import trig

    rng = np.random.default_rng(7)
    def poly(x):
        with trig.float64_polynomials():
            return trig.sincos(x)

    f = jax.jit(poly)
    for hi, max_ulp, max_abs in ((np.pi / 4, 1.0, 1.2e-16), (100.0, 1.0, 1.2e-16),
                                 (1e5, 2.0, 1.2e-16), (1e9, 2.0, 1.2e-16),
                                 (1e12, None, 1.2e-16), (1e15, None, 1e-14)):
        x = np.concatenate([rng.uniform(-hi, hi, 400_000), [0.0, hi, -hi]])
        s, c = (np.asarray(v) for v in f(jnp.asarray(x)))
        assert s.dtype == np.float64
        for got, ref in ((s, np.sin(x)), (c, np.cos(x))):
            err = np.abs(got - ref)
            assert np.max(err) <= max_abs, (hi, np.max(err))
            if max_ulp is not None:
                assert np.max(err / np.spacing(np.abs(ref))) <= max_ulp, hi
    k = np.arange(-8, 9)
    s, c = (np.asarray(v) for v in f(jnp.asarray(k * np.pi / 2)))
    np.testing.assert_allclose(s, np.sin(k * np.pi / 2), rtol=0, atol=2.5e-16)
    np.testing.assert_allclose(c, np.cos(k * np.pi / 2), rtol=0, atol=2.5e-16)
    assert np.all(np.abs(s[k % 2 == 1]) == 1.0) and np.all(np.abs(c[k % 2 == 0]) == 1.0)
    bad = [np.asarray(v) for v in f(jnp.asarray([np.inf, -np.inf, np.nan]))]
    assert all(np.all(np.isnan(v)) for v in bad)
    # the scalar and batched forms agree bit for bit (vmap is the batch)
    x = rng.uniform(-30, 30, 64)
    one = np.array([np.asarray(f(jnp.asarray(v))) for v in x]).T
    np.testing.assert_array_equal(one, np.asarray(jax.jit(jax.vmap(poly))(x)))


def test_float64_log_polynomial_error_against_numpy():
    """ptauv.model.trig's float64 log (fdlibm's e_log.c in JAX operations, behind a batch's
    fractional powers) against NumPy's: ≤ 1 ulp on 1e-300 … 1e300 and around 1, exact at
    powers of two; the special values of a log; XLA's log for subnormals (−∞: denormals are
    zero on the CPU backend); derivative 1/x, also under vmap; scalar ≡ batched bit for bit."""
    import jax.numpy as jnp

    from ptauv.model import trig

    def poly(x):
        with trig.float64_polynomials():
            return trig.log(x)

    f = jax.jit(poly)
    rng = np.random.default_rng(11)
    for lo, hi in ((-300.0, 300.0), (-12.0, 3.0), (-1e-3, 1e-3)):
        x = 10.0 ** rng.uniform(lo, hi, 400_000)
        got, ref = np.asarray(f(jnp.asarray(x))), np.log(x)
        assert got.dtype == np.float64
        assert np.max(np.abs(got - ref) / np.spacing(np.abs(ref))) <= 1.0, (lo, hi)
    two = 2.0 ** np.arange(-1000.0, 1001.0)
    np.testing.assert_array_equal(np.asarray(f(jnp.asarray(two))), np.log(two))
    special = np.array([1.0, np.inf, 0.0, -0.0, -1.0, -np.inf, np.nan, 5e-324, 1e-310,
                        np.finfo(np.float64).max])
    xla = np.asarray(jax.jit(jnp.log)(jnp.asarray(special)))
    got = np.asarray(f(jnp.asarray(special)))
    np.testing.assert_array_equal(got[:-1], xla[:-1])  # equal, NaN where NaN
    assert got[0] == 0.0 and got[1] == np.inf and np.all(got[2:4] == -np.inf)
    assert np.all(np.isnan(got[4:7])) and np.all(got[7:9] == -np.inf)
    assert abs(got[-1] - np.log(special[-1])) <= np.spacing(got[-1])
    x = rng.uniform(0.01, 100.0, 64)
    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(jax.grad(poly)))(x)), 1.0 / x,
                               rtol=1e-15)
    one = np.array([np.asarray(f(jnp.asarray(v))) for v in x])
    np.testing.assert_array_equal(one, np.asarray(jax.jit(jax.vmap(poly))(x)))
    # outside the context (and for float32) trig.log is XLA's log
    assert "stablehlo.log " in jax.jit(trig.log).lower(jnp.asarray(x)).as_text()
    assert "stablehlo.log " in jax.jit(poly).lower(jnp.asarray(x, jnp.float32)).as_text()


@pytest.mark.slow
def test_batches_use_the_float64_polynomials_and_single_runs_xlas_sin_cos():
    """Which sin/cos/log each float64 program holds (decided at trace time, ``trig``'s context):
    a batch's closed loop in the fast form (more than ``blocking.SMALL_RUN_STEPS`` run-steps)
    has no XLA ``sine``/``cosine``/``log`` left (all polynomials), a single run's keeps them (the
    program of before the polynomials); a fast batch's powers are behind conditionals, a single
    run's inline; a small batch is traced in the single run's form; the contexts are off again
    afterwards. Both reproduce the other to rounding."""
    import jax.numpy as jnp

    from ptauv.control import pt
    from ptauv.model import trig
    from ptauv.sim import blocking

    scn = ptauv.Scenario()
    cfg = dataclasses.replace(F32, precision="float64")
    long = dataclasses.replace(cfg, t_final=float(round(blocking.SMALL_RUN_STEPS * cfg.dt)))
    assert not blocking.fast_form(2, cfg.n_steps) and blocking.fast_form(2, long.n_steps)
    batch = stack([scn, scn])
    axes = (0,) * len(jax.tree_util.tree_leaves(batch))
    text_b = engine._run_batch.lower(batch, long, None, True, axes, 2, False).as_text()
    text_s = engine._run_batch.lower(batch, cfg, None, True, axes, 2, False).as_text()
    text_1 = engine.run_compiled.lower(scn, cfg).as_text()
    for op in ("stablehlo.sine", "stablehlo.cosine"):
        assert op not in text_b and op in text_1 and op in text_s
    assert "stablehlo.round_nearest_even" in text_b
    # the fractional powers (six exp(p·log) in the traced closed loop) each behind a
    # conditional in the fast batch (pt.fusion_boundaries), with trig's log there (no XLA log
    # left), inline with XLA's log in the single run and in the small batch, which has the
    # single run's loop over the RK4 stages (fewer closed loops)
    assert text_1.count("stablehlo.log ") == 6 and "stablehlo.log " not in text_b
    assert text_b.count("stablehlo.exponential ") == 6
    # one conditional per traced closed loop in the single run (_sources); the fast batch adds
    # the powers' and three for the values it materialises (τ_c, sat(τ_c), f_l: pt.materialized)
    loops = text_1.count("stablehlo.case")
    assert loops == 2 and text_b.count("stablehlo.case") == loops + 6 + 3 * loops
    assert text_s.count("stablehlo.case") == text_1.count("stablehlo.case")
    assert text_s.count("stablehlo.log ") == 6 and len(text_s) < 0.8 * len(text_b)
    assert not trig._POLY64.get() and pt._BOUNDARY.get() is None
    with trig.float64_polynomials():
        assert trig._POLY64.get()
        poly = jax.jit(trig.sincos)(jnp.asarray(0.3))
    assert not trig._POLY64.get()
    np.testing.assert_allclose(poly, (np.sin(0.3), np.cos(0.3)), rtol=2.3e-16)
    one, both = ptauv.run(scn, cfg), ptauv.run_batch(batch, cfg)
    np.testing.assert_allclose(np.asarray(both.logs["eta"])[1], np.asarray(one.logs["eta"]),
                               rtol=0, atol=1e-12)
