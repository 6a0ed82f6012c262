"""stable-baselines3 with one policy shared by every follower of many teams.

``FormationVecEnv`` makes each follower of each team a sub-environment, so PPO learns one
decentralised policy from all of them; time limits arrive as ``TimeLimit.truncated`` so SB3
bootstraps them. Run: ``python examples/sb3_shared_policy.py`` (minutes; ``quadform train``
is the full recipe, with YAML hyperparameters and run folders).
"""

import os
import time

from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from quadform_env.envs.sb3 import FormationVecEnv

TINY = os.environ.get("QUADFORM_EXAMPLE_BUDGET") == "tiny"
num_teams, timesteps = (2, 2 * 6 * 32) if TINY else (8, 300_000)


class PrintProgress(BaseCallback):
    """One line per rollout: the follower transitions so far and the seconds since the start."""

    def _on_training_start(self) -> None:
        self.start = time.perf_counter()

    def _on_rollout_end(self) -> None:
        print(
            f"  {self.num_timesteps:,} / {timesteps:,} transitions, {time.perf_counter() - self.start:.0f} s",
            flush=True,
        )

    def _on_step(self) -> bool:
        return True


venv = FormationVecEnv(num_teams=num_teams, seed=0, action_mode="residual")  # residual on the consensus law
venv = VecNormalize(VecMonitor(venv), norm_obs=True, norm_reward=True)
print(f"{venv.num_envs} sub-envs ({num_teams} teams of {venv.num_envs // num_teams} followers)")
model = PPO("MlpPolicy", venv, n_steps=32 if TINY else 256, batch_size=64, seed=0, device="cpu", verbose=0)
print(
    f"training PPO for {timesteps:,} transitions (the first reset compiles: up to a minute when not cached)",
    flush=True,
)
model.learn(total_timesteps=timesteps, callback=PrintProgress())
print(f"trained {model.num_timesteps} follower transitions")

observations = venv.reset()
actions, _ = model.predict(observations, deterministic=True)
print("one action per follower:", actions.shape)
