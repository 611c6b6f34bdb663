"""The Gymnasium environments (ptauv.interop.gymnasium_env, docs/gymnasium.md) against the real
library: env_checker, make / make_vec, a ptauv controller as a policy reproducing the
simulator's sampled run, episodes drawn as the sweep draws its runs, the vector environment's
compiled autoreset against single environments."""

import dataclasses

import gymnasium as gym
import jax
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import ptauv
import ptauv.interop.gymnasium_env as ge
from ptauv.blocks import ParameterError
from ptauv.model.sensors import SensorSet
from ptauv.sweep import load_sweep

SWEEP = "examples/sweep_case1_1000.toml"
# the observation has no natural bounds (Box(−∞, ∞)): the checker's advice about it is expected
pytestmark = pytest.mark.filterwarnings("ignore:.*Box observation space m.*:UserWarning")


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch, request):
    monkeypatch.chdir(request.config.rootpath)


def _episode(env, policy, actions=None):
    obs, _ = env.reset(seed=0)
    if policy is not None:
        policy.reset(env)
    out, ret = [obs], 0.0
    for i in range(10**6):
        a = policy(obs) if policy is not None else actions[i]
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        ret += r
        if term or trunc:
            return np.array(out), ret, term


def test_the_tracking_environment_passes_the_env_checker_and_renders():
    env = gym.make("ptauv/AUVTracking-v0", t_final=0.5, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    assert env.observation_space.shape == (35,) and env.action_space.shape == (5,)
    env.reset(seed=1)
    for _ in range(3):
        env.step(env.action_space.sample())
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.shape[2] == 3 and frame.std() > 10  # not blank


@pytest.mark.slow
def test_the_thruster_environment_passes_the_env_checker():
    env = gym.make("ptauv/AUVThrusters-v0", t_final=0.2)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (42,) and env.action_space.shape == (8,)  # 6 DOF


@pytest.mark.slow
def test_a_controller_policy_reproduces_the_simulators_sampled_run_with_sensor_noise():
    spec = ptauv.load_scenario("case1_ic1_tc15_levant")
    noisy = dataclasses.replace(spec, scenario=dataclasses.replace(spec.scenario,
                                                                   sensors=SensorSet()))
    env = ge.AUVTrackingEnv(scenario=noisy, t_final=1.0)
    obs, _, term = _episode(env, ge.ControllerPolicy())
    assert not term and obs.shape == (51, 35)
    scn = env.scenario  # this episode's: its noise key derived from [seed 0, episode 0]
    assert scn.sensors.seed == np.random.default_rng([0, 0]).integers(0, 2**32)
    ds = ptauv.simulate(scn, ptauv.SimConfig(t_final=1.0, log_interval=0.02,
                                             control_period=0.02))
    # the observation's measurement is the simulator's (the same noise draws, held the same
    # way) and the policy's commands move the plant as the simulator's controller does
    # (the action is τ_c/τ_max, clipped, times τ_max: a rounding apart from sat(τ_c))
    np.testing.assert_allclose(obs[:, :5], ds.eta_meas.values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(obs[:, 5:10], ds.nu_meas.values, rtol=0, atol=1e-12)
    assert np.abs(obs[:, :5] - ds.eta.values).max() > 1e-4  # the noise is there


def test_episodes_are_the_sweeps_runs_and_seeds_repeat():
    env = ge.AUVTrackingEnv(sweep=SWEEP, t_final=0.1)
    sw = load_sweep(SWEEP)
    first, _ = env.reset(seed=sw.spec.seed)
    for i in range(1, 3):
        obs, info = env.reset()
        assert info["episode_index"] == i
        run = sw.scenario(0, i).scenario
        np.testing.assert_array_equal(obs[:5], np.asarray(run.eta0))
        # every drawn parameter (faults, disturbance amplitudes, …): the whole scenario
        mine, theirs = (jax.tree_util.tree_flatten(s) for s in (env.scenario, run))
        assert mine[1] == theirs[1]
        for a, b in zip(mine[0], theirs[0]):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        assert np.any(np.asarray(env.scenario.actuator.fault.k) != 0.0)
    again, _ = env.reset(seed=sw.spec.seed)
    np.testing.assert_array_equal(again, first)
    other, _ = env.reset(seed=7)
    assert np.abs(other[:5] - first[:5]).max() > 1e-3


def test_the_vector_environment_equals_single_environments_and_autoresets_inside():
    n, horizon = 3, 0.1  # 5 steps an episode
    venv = gym.make_vec("ptauv/AUVTracking-v0", num_envs=n, sweep=SWEEP, t_final=horizon)
    assert isinstance(venv.unwrapped, ge.AUVTrackingVectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (7, n, 5))
    obs0, info = venv.reset(seed=11)
    assert list(info["episode_index"]) == [0, 1, 2]
    steps = [venv.step(a) for a in actions]
    single = ge.AUVTrackingEnv(sweep=SWEEP, t_final=horizon)
    for j in range(n):
        o, _ = single.reset(seed=11)
        for _ in range(j):
            o, _ = single.reset()  # episode j
        np.testing.assert_allclose(obs0[j], o, rtol=0, atol=1e-13)
        for k in range(5):
            o, r, term, trunc, _ = single.step(actions[k, j])
            vo, vr, vterm, vtrunc, vinfo = steps[k]
            assert vr[j] == pytest.approx(r, rel=1e-12) and (vterm[j], vtrunc[j]) == (term,
                                                                                      trunc)
            if k < 4:
                np.testing.assert_allclose(vo[j], o, rtol=0, atol=1e-12)
        # the 5th step ended every episode: final_obs is the single env's last observation,
        # and the returned one is the first of episode n + j (drawn as the sweep's run n + j)
        info = steps[4][4]
        assert info["_final_obs"].all() and trunc
        np.testing.assert_allclose(info["final_obs"][j], o, rtol=0, atol=1e-12)
        run = load_sweep(SWEEP)
        run = dataclasses.replace(run, spec=run.spec.model_copy(update={"seed": 11}))
        np.testing.assert_array_equal(steps[4][0][j, :5],
                                      np.asarray(run.scenario(0, n + j).scenario.eta0))
    assert list(venv.unwrapped.episode_ids) == [3, 4, 5]


def test_leaving_the_pitch_limit_terminates():
    spec = ptauv.load_scenario("case1_ic1_tc15")
    spec = dataclasses.replace(spec, config=dataclasses.replace(spec.config,
                                                                pitch_limit_deg=12.0))
    env = ge.AUVTrackingEnv(scenario=spec, t_final=5.0)
    push = np.array([0.0, 0.0, 0.0, 1.0, 0.0])  # full pitch moment
    obs, ret, term = _episode(env, None, [push] * 10**4)
    assert term and np.isfinite(ret) and len(obs) < 250
    # the episode ends at the first step whose RK4 steps reach |θ| = 12°, not before
    assert abs(obs[-1, 3]) >= np.radians(12.0) and np.all(np.abs(obs[:-1, 3]) < np.radians(12.0))


def test_environment_arguments_are_validated_by_name():
    cases = [(dict(action="torque"), "action"),
             (dict(action="thrusters"), "action"),  # Case 1 has no [thrusters]
             (dict(error_scale=[1.0, 2.0]), "error_scale"),
             (dict(effort_weight=-1.0), "effort_weight"),
             (dict(render_mode="human"), "render_mode"),
             (dict(sweep=SWEEP, scenario="case1_ic1_tc15"), "sweep"),
             (dict(sweep=SWEEP, cell=3), "cell"),
             (dict(control_period=0.0125), "control_period")]
    for kwargs, field in cases:
        with pytest.raises(ParameterError, match=field):
            ge.AUVTrackingEnv(**kwargs)
    env = ge.AUVTrackingEnv(t_final=0.1)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))
    env.reset(seed=0)
    with pytest.raises(ParameterError, match="action"):
        env.step(np.zeros(4))
    with pytest.raises(ParameterError, match="observer"):  # Case 1's oracle
        ge.ControllerPolicy().reset(env)
    with pytest.raises(ParameterError, match="num_envs"):
        ge.AUVTrackingVectorEnv(num_envs=0)


def _pitch_limited():
    spec = ptauv.load_scenario("case1_ic1_tc15")
    return dataclasses.replace(spec, config=dataclasses.replace(spec.config,
                                                                pitch_limit_deg=12.0))


def test_copies_that_end_early_reset_alone_inside_the_compiled_step():
    """Copy 0 pushes the pitch to its limit and ends early; copy 1 goes on: each still equals a
    single environment, copy 0 restarts on its pre-drawn episode 2 and copy 1 is untouched."""
    spec = _pitch_limited()
    venv = ge.AUVTrackingVectorEnv(num_envs=np.int64(2), scenario=spec, t_final=5.0)
    push, hold = np.array([0.0, 0.0, 0.0, 1.0, 0.0]), np.zeros(5)
    first, _ = venv.reset(seed=0)
    lone = {j: ge.AUVTrackingEnv(scenario=spec, t_final=5.0) for j in (0, 1)}
    for j, env in lone.items():
        o, _ = env.reset(seed=0)
        for _ in range(j):
            o, _ = env.reset()
        np.testing.assert_allclose(first[j], o, rtol=0, atol=1e-13)
    for k in range(400):  # noqa: B007  (k: the step copy 0 ended on, checked below)
        vo, vr, vterm, vtrunc, info = venv.step(np.stack([push, hold]))
        o0, r0, t0, _, _ = lone[0].step(push)
        o1, r1, t1, _, _ = lone[1].step(hold)
        assert (vterm[0], vterm[1]) == (t0, t1) and vr[1] == pytest.approx(r1, rel=1e-12)
        np.testing.assert_allclose(vo[1], o1, rtol=0, atol=1e-12)
        if t0:
            break
        np.testing.assert_allclose(vo[0], o0, rtol=0, atol=1e-12)
    assert t0 and not t1 and 0 < k < 399
    assert list(info["_final_obs"]) == [True, False]
    np.testing.assert_allclose(info["final_obs"][0], o0, rtol=0, atol=1e-12)
    assert list(info["final_info"]["episode_index"]) == [0, -1]
    restart, _ = lone[0].reset()  # episode 1 of a single env is the same scenario here
    np.testing.assert_allclose(vo[0], restart, rtol=0, atol=1e-13)
    assert list(venv.episode_ids) == [2, 1]  # copy 0's pre-drawn next; copy 1 unchanged


def test_gymnasiums_episode_statistics_wrappers_work():
    env = gym.wrappers.RecordEpisodeStatistics(ge.AUVTrackingEnv(t_final=0.1))
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(5))
    assert trunc and info["episode"]["l"] == 5 and np.isfinite(info["episode"]["r"])
    venv = gym.wrappers.vector.RecordEpisodeStatistics(
        ge.AUVTrackingVectorEnv(num_envs=2, t_final=0.1))
    venv.reset(seed=0)
    for _ in range(5):
        _, _, _, trunc, info = venv.step(np.zeros((2, 5)))
    assert trunc.all() and list(info["episode"]["l"]) == [5, 5]


def test_more_arguments_are_checked_and_numpy_numbers_accepted():
    env = ge.AUVTrackingEnv(t_final=0.1, effort_weight=np.float32(0.1),
                            control_period=np.float64(0.02))
    env.reset(seed=np.int64(3))
    with pytest.raises(ParameterError, match="action"):
        env.step(np.array([np.nan, 0, 0, 0, 0]))
    with pytest.raises(ParameterError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ParameterError, match="error_scale"):
        ge.AUVTrackingEnv(error_scale="big")
    with pytest.raises(ParameterError, match="t_final"):
        ge.AUVTrackingEnv(t_final="1")
    venv = ge.AUVTrackingVectorEnv(num_envs=2, t_final=0.1)
    with pytest.raises(ParameterError, match="seed"):
        venv.reset(seed=[1, 2])


def test_without_gymnasium_the_import_says_how_to_get_it():
    import subprocess
    import sys

    code = ("import sys; sys.modules['gymnasium'] = None\n"
            "try:\n    import ptauv.interop.gymnasium_env\n"
            "except ImportError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "pip install 'ptauv[gym]'" in out
    code = code.replace("gymnasium'] = None", "control'] = None").replace(
        "import ptauv.interop.gymnasium_env", "import ptauv, ptauv.interop.python_control as p;"
        " p.plant_system(ptauv.Scenario())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert "pip install 'ptauv[control]'" in out
