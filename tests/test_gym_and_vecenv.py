"""Gymnasium ids, the vector env and the shared-policy SB3 VecEnv."""

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import quadform_env
from baselines import ConsensusPolicy
from quadform_env import formation_v0
from quadform_env.envs.sb3 import FormationVecEnv

EXPECTED_WARNINGS = ("minimum value is -infinity", "maximum value is infinity")  # unbounded physical quantities


@pytest.mark.parametrize("env_id", sorted(quadform_env.registration.GYMNASIUM_IDS))
def test_registered_ids_pass_the_checkers(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gymnasium_check_env(gymnasium.make(env_id).unwrapped)
        sb3_check_env(gymnasium.make(env_id))
    unexpected = [str(w.message) for w in caught if not any(text in str(w.message) for text in EXPECTED_WARNINGS)]
    assert unexpected == []


def test_team_env_spaces_and_episode():
    env = gymnasium.make("quadform/Formation-v0", max_cycles=20)
    obs, info = env.reset(seed=0)
    assert obs.shape == (6 * 78,) and env.action_space.shape == (24,)
    total = 0.0
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(np.zeros(24))
        total += reward
    assert truncated and not terminated and total < 0
    assert info["slot_error_m"].shape == (6,) and info["termination"] == 0 and type(info["termination"]) is int
    assert obs.dtype == np.float32 and env.observation_space.dtype == np.float32
    with pytest.raises(RuntimeError, match="episode has ended"):  # no step past the end until reset
        env.step(np.zeros(24))
    env.reset(seed=1)
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.full(24, np.nan))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(5))


def test_make_vec_uses_the_native_vector_env():
    envs = gymnasium.make_vec("quadform/Formation-v0", num_envs=4, max_cycles=3)
    assert type(envs.unwrapped).__name__ == "FormationVectorEnv"
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (4, 6 * 78)
    for _ in range(3):
        obs, rewards, _, truncated, infos = envs.step(np.zeros((4, 24)))
    assert truncated.all() and rewards.shape == (4,)
    first, rewards, terminated, truncated, infos = envs.step(np.zeros((4, 24)))  # NEXT_STEP autoreset
    assert not terminated.any()
    assert not truncated.any() and np.all(rewards == 0.0)
    np.testing.assert_array_equal(infos["time_s"], 0.0)
    assert not np.array_equal(first, obs)


def test_vecenv_matches_the_pettingzoo_env_follower_by_follower():
    vec = FormationVecEnv(num_teams=1, seed=7, max_cycles=30)
    par = formation_v0.parallel_env(max_cycles=30)
    policy = ConsensusPolicy.from_env(par)
    vec_obs = vec.reset()
    par_obs, _ = par.reset(seed=7)
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(75):  # two and a half episodes, across auto-resets
        np.testing.assert_array_equal(vec_obs, np.stack(list(par_obs.values())))
        actions, _ = policy.predict(vec_obs)
        actions = actions + rng.normal(scale=0.05, size=actions.shape)
        vec_obs, vec_rewards, dones, infos = vec.step(actions)
        par_next, par_rewards, _, truncations, _ = par.step(dict(zip(par.possible_agents, actions, strict=True)))
        np.testing.assert_allclose(vec_rewards, list(par_rewards.values()), rtol=1e-6)  # SB3 rewards are float32
        if dones.any():
            episodes += 1
            assert dones.all() and all(truncations.values())
            np.testing.assert_array_equal(infos[0]["terminal_observation"], par_next["follower_0"])
            assert infos[0]["TimeLimit.truncated"]
            par_next, _ = par.reset()
        par_obs = par_next
    assert episodes == 2


def test_vecenv_infos_of_teams_that_go_on_are_empty_and_read_only():
    """Followers whose team goes on get one shared, empty, read-only info; a finished team's
    followers get dicts of their own that can be written (SB3's wrappers write into them)."""
    import copy
    import pickle

    from quadform_env.envs.sb3 import NoNews

    env = FormationVecEnv(num_teams=2, seed=0, max_cycles=3)
    env.reset()
    _, _, dones, infos = env.step(np.zeros((12, 4)))
    assert not dones.any() and all(type(info) is NoNews and info == {} for info in infos)
    for change in (
        lambda i: i.__setitem__("x", 1),
        lambda i: i.update(x=1),
        lambda i: i.setdefault("x", 1),
        lambda i: i.pop("x", None),
        lambda i: i.clear(),
    ):
        with pytest.raises(TypeError, match=r"read-only; copy it to change it: dict\(info\)"):
            change(infos[0])
    mine = dict(infos[0])
    mine["x"] = 1
    assert infos[1] == {} and copy.deepcopy(infos[0]) == {} and pickle.loads(pickle.dumps(infos[0])) == {}
    for _ in range(2):
        _, _, dones, infos = env.step(np.zeros((12, 4)))
    assert dones.all() and len({id(info) for info in infos}) == 12
    infos[0]["episode"] = {"l": 3}
    assert "terminal_observation" in infos[1] and "episode" not in infos[1]


def test_vecenv_under_vecnormalize_and_vecmonitor():
    env = VecNormalize(VecMonitor(FormationVecEnv(num_teams=3, seed=0, max_cycles=10)))
    obs = env.reset()
    assert obs.shape == (18, 78)
    for _ in range(10):
        obs, _, dones, infos = env.step(np.zeros((18, 4)))
    assert dones.all()
    assert infos[0]["episode"]["l"] == 10
    assert np.all(np.isfinite(obs))
    raw = FormationVecEnv(num_teams=3)
    raw.seed(3)
    first = raw.reset()
    raw.seed(3)
    np.testing.assert_array_equal(raw.reset(), first)


def test_vecenv_rejects_bad_actions():
    env = FormationVecEnv(num_teams=2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((5, 4)))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.full((12, 4), np.inf))
