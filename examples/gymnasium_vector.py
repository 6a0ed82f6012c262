"""Gymnasium: the team as one agent, and many teams in one batched step with ``make_vec``.

``quadform/Formation-v0`` concatenates the followers' observations and actions; the vector
env steps all its teams in one call of the compiled kernels and autoresets them (Gymnasium's
next-step mode). Run: ``python examples/gymnasium_vector.py``.
"""

import os
import time

import gymnasium
import numpy as np

import quadform_env  # noqa: F401  (registers the quadform/... ids)

TINY = os.environ.get("QUADFORM_EXAMPLE_BUDGET") == "tiny"
num_envs, steps = (4, 20) if TINY else (256, 1000)

env = gymnasium.make("quadform/Formation-v0")
print("single team:", env.observation_space.shape, env.action_space.shape)

envs = gymnasium.make_vec("quadform/Formation-v0", num_envs=num_envs)
print(
    f"{num_envs} teams in one vector env (the first reset compiles: up to a minute when not cached)",
    flush=True,
)
observations, infos = envs.reset(seed=0)
rng = np.random.default_rng(0)
episodes, returns = 0, np.zeros(num_envs)
start = time.perf_counter()
for step in range(1, steps + 1):
    actions = rng.uniform(-0.05, 0.05, envs.action_space.shape).astype(np.float32)  # gentle random snaps
    observations, rewards, terminations, truncations, infos = envs.step(actions)
    returns += rewards
    episodes += int(np.sum(terminations | truncations))
    if step % max(1, steps // 5) == 0:  # a line now and then: the loop takes a while at full budget
        print(f"  step {step} / {steps}, {time.perf_counter() - start:.1f} s", flush=True)
elapsed = time.perf_counter() - start
print(f"{num_envs} teams x {steps} steps in {elapsed:.2f} s ({num_envs * steps / elapsed:.0f} team-steps/s)")
print(f"finished episodes: {episodes}; mean return so far {returns.mean():.2f}")
print(f"largest slot error now {infos['slot_error_m'].max():.3f} m")
envs.close()
