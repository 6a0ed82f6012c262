"""SuperSuit's PettingZoo → SB3 recipe on formation_v0: what works, and what it gets wrong.

The recipe (``pettingzoo_env_to_vec_env_v1`` + ``concat_vec_envs_v1`` + PPO) runs, but (checked
against the installed SuperSuit; these tests fail when a release changes it, and the user guide's
note must then change too):

- ``PPO(seed=...)`` crashes: SB3 seeds its VecEnv and ``ConcatVecEnv`` has no ``seed``;
- a time-limit end arrives as a plain ``done`` without ``TimeLimit.truncated``, so SB3
  bootstraps nothing and learns the time limit as a real end;
- ``normalize_obs_v0`` refuses the box: the entries no safety limit bounds stay infinite.

``FormationVecEnv`` does all three right.
"""

import numpy as np
import pytest

ss = pytest.importorskip("supersuit")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

from quadform_env import formation_v0  # noqa: E402
from quadform_env.envs.sb3 import FormationVecEnv  # noqa: E402

MAX_CYCLES = 20


def _supersuit_venv(copies=2):
    env = formation_v0.parallel_env(max_cycles=MAX_CYCLES)
    return ss.concat_vec_envs_v1(
        ss.pettingzoo_env_to_vec_env_v1(env), copies, num_cpus=0, base_class="stable_baselines3"
    )


def test_ppo_trains_on_the_recipe_without_a_seed():
    venv = _supersuit_venv()
    assert venv.num_envs == 12  # two teams of six followers, one sub-env per follower
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=96, n_epochs=2, verbose=0)
    model.learn(total_timesteps=700)
    assert model.num_timesteps == 768  # two rollouts of 32 steps × 12 followers
    obs = venv.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (12, 4) and np.isfinite(actions).all()


def test_ppo_with_a_seed_crashes_on_concat_vec_env():
    with pytest.raises(AttributeError, match="'ConcatVecEnv' object has no attribute 'seed'"):
        PPO("MlpPolicy", _supersuit_venv(), seed=0, n_steps=32, batch_size=96)
    model = PPO("MlpPolicy", FormationVecEnv(num_teams=2, max_cycles=MAX_CYCLES), seed=0, n_steps=32, batch_size=96)
    model.learn(total_timesteps=64)
    assert model.num_timesteps == 384


def test_time_limit_ends_lose_their_truncation_flag():
    venv = _supersuit_venv()
    venv.reset()
    zero = np.zeros((venv.num_envs, 4), np.float32)
    for step in range(MAX_CYCLES):
        _, _, dones, infos = venv.step(zero)
        assert dones.all() == (step == MAX_CYCLES - 1)
    assert all("terminal_observation" in info for info in infos)
    assert not any("TimeLimit.truncated" in info for info in infos)  # SB3 reads a real end

    ours = FormationVecEnv(num_teams=2, seed=0, max_cycles=MAX_CYCLES)
    ours.reset()
    for _ in range(MAX_CYCLES):
        _, _, dones, infos = ours.step(zero)
    assert dones.all() and all(info["TimeLimit.truncated"] is True for info in infos)
    assert all(info["terminal_observation"].shape == (ours.observation_space.shape[0],) for info in infos)


def test_normalize_obs_refuses_the_entries_no_limit_bounds():
    env = formation_v0.parallel_env()
    space = env.observation_space("follower_0")
    finite = np.isfinite(space.low) & np.isfinite(space.high)
    assert finite.sum() == 43 and (~finite).sum() == 35  # the paper's ring: see the docstring's table
    with pytest.raises(AssertionError, match="infinite bounds"):
        ss.normalize_obs_v0(env)
    venv = VecNormalize(FormationVecEnv(num_teams=2, seed=0), norm_obs=True, norm_reward=False)
    obs = venv.reset()
    for _ in range(5):
        obs, *_ = venv.step(np.zeros((venv.num_envs, 4), np.float32))
    assert np.isfinite(obs).all() and np.abs(obs).max() <= venv.clip_obs
