"""Returns of ptauv controllers and of a random policy in the Gymnasium environment
``ptauv/AUVTracking-v0`` over the same 20 seeded episodes (docs/gymnasium.md).

Episodes are drawn as the runs of examples/sweep_case1_1000.toml (initial states around the
paper's two, random fault severity, bias and onset, disturbance amplitude ×0.5–2), 30 s at
50 Hz. The controllers run through ``ControllerPolicy`` with the implementable Levant observer
(the paper's oracle observer reads the true disturbance, which a policy does not see).

Run:  python examples/gym_returns.py            (needs pip install 'ptauv[gym]')
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import ptauv
import ptauv.interop.gymnasium_env  # noqa: F401  (registers the environments)
from ptauv.interop.gymnasium_env import ControllerPolicy

EPISODES, SEED = 20, 2026
levant = ptauv.LevantObserver(L=2000.0)
policies = {
    "PT sliding mode (case1_ic1_tc15) + Levant": ControllerPolicy(
        ptauv.load_scenario("case1_ic1_tc15").scenario.controller, levant),
    "PD (case1_ic1_pd) + Levant": ControllerPolicy(
        ptauv.load_scenario("case1_ic1_pd").scenario.controller, levant),
    "LQR (linear) + Levant": ControllerPolicy(ptauv.LinearStateFeedback(), levant),
    "random (uniform in [-1, 1]^5)": None,
}

env = gym.make("ptauv/AUVTracking-v0", sweep="examples/sweep_case1_1000.toml")
print("| policy | mean return | std | worst | best | terminated |")
print("|---|---|---|---|---|---|")
for name, policy in policies.items():
    rng = np.random.default_rng(0)
    returns, ended = [], 0
    t0 = time.perf_counter()
    for ep in range(EPISODES):
        obs, info = env.reset(seed=SEED) if ep == 0 else env.reset()
        if policy is not None:
            policy.reset(env)
        total, done = 0.0, False
        while not done:
            action = policy(obs) if policy is not None else rng.uniform(-1, 1, 5)
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
        ended += terminated
    r = np.array(returns)
    print(f"| {name} | {r.mean():.1f} | {r.std():.1f} | {r.min():.1f} | {r.max():.1f} | "
          f"{ended} of {EPISODES} |  <!-- {time.perf_counter() - t0:.0f} s -->")
