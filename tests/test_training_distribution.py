"""The training distribution (issue: learned policies): random references, link ages kept across
worlds, float32 observations, numbers-only infos, per-follower and team rewards, the learning box."""

import math

import gymnasium
import numpy as np
import pytest
from conftest import largest_frozen_box_radius

import quadform_env  # noqa: F401  (registers the ids)
from baselines.suites import policy_options
from quadform_env.control.gain_box import LEARNING_GAIN_BOX, certify_gain_box
from quadform_env.control.gains import FollowerGains
from quadform_env.control.graph import Topology
from quadform_env.envs.sb3 import FormationVecEnv
from quadform_env.envs.vector import FormationVectorEnv
from quadform_env.task.config import build_scenario, build_task, explicit_layout
from quadform_env.task.task import FormationTask, termination_reason


def test_link_ages_keep_one_layout_in_every_world():
    """``link_ages=True`` in the nominal world inserts ages of 0 into the nominal observation;
    ``link_ages=False`` under link effects drops the ages and keeps every other entry."""
    actions = np.random.default_rng(5).uniform(-0.3, 0.3, (3, 6, 4))
    plain, aged = build_task(3), build_task(3, link_ages=True)
    assert (plain.layout.size, aged.layout.size) == (78, 81)
    a, b = plain.reset(1), aged.reset(1)
    for _ in range(4):
        a, b = plain.step(actions).observations, aged.step(actions).observations
    np.testing.assert_array_equal(b[..., :18], a[..., :18])
    np.testing.assert_array_equal(aged.layout.links(b)[..., :20], plain.layout.links(a))
    np.testing.assert_array_equal(aged.layout.ages(b), 0.0)

    delayed, dropped = build_task(3, disturbances="links"), build_task(3, disturbances="links", link_ages=False)
    assert (delayed.layout.size, dropped.layout.size) == (81, 78)
    a, b = delayed.reset(2), dropped.reset(2)
    for _ in range(30):
        a, b = delayed.step(actions).observations, dropped.step(actions).observations
    assert delayed.layout.ages(a).max() > 0  # the links really delayed something
    np.testing.assert_array_equal(dropped.layout.links(b), delayed.layout.links(a)[..., :20])
    with pytest.raises(TypeError, match="link_ages"):
        build_task(link_ages="yes")


def test_training_records_the_layout_so_evaluation_rebuilds_it():
    """A policy trained in the robust world (link ages on) is evaluated on nominal scenarios
    with the same 81 entries; one trained in the nominal world keeps 78 under link effects."""
    robust = explicit_layout({"disturbances": "robust", "action_mode": "gains"})
    assert robust["link_ages"] is True
    assert build_task(**policy_options(robust)).layout.size == 81
    nominal = explicit_layout({})
    assert nominal["link_ages"] is False
    assert build_task(**(policy_options(nominal) | {"disturbances": "links"})).layout.size == 78


def test_random_reference_task_draws_several_references_per_batch():
    task = build_task(16, leader_reference="random")
    task.reset(0)
    first = task.team.reference_draw.choice.copy()
    assert len(set(first.tolist())) >= 4
    task.reset(1, teams=[0, 1, 2, 3])
    assert np.array_equal(task.team.reference_draw.choice[4:], first[4:])  # only the reset teams redraw


def test_vector_env_returns_float32_and_per_follower_rewards():
    envs = FormationVectorEnv(num_envs=3, max_cycles=4)
    obs, infos = envs.reset(seed=0)
    assert obs.dtype == np.float32 and envs.single_observation_space.dtype == np.float32
    assert envs.observation_space.contains(obs)
    action = np.tile(np.array([0.3, -0.2, 0.1, 0.0] + [0.0] * 20, np.float32), (3, 1))
    obs, rewards, _, _, infos = envs.step(action)
    follower = infos["follower_rewards"]
    assert follower.shape == (3, 6)
    np.testing.assert_allclose(follower.mean(axis=1), rewards, rtol=1e-12)
    assert np.ptp(follower[0]) > 0  # follower 0 pays its effort alone
    assert infos["termination"].dtype == np.int64
    assert all(not isinstance(v, str) for v in infos.values())
    wide = FormationVectorEnv(num_envs=3, observation_dtype="float64")
    wide_obs, _ = wide.reset(seed=0)
    reset_obs, _ = FormationVectorEnv(num_envs=3).reset(seed=0)
    assert wide_obs.dtype == np.float64 and np.array_equal(wide_obs.astype(np.float32), reset_obs)


def test_sb3_team_reward_is_the_team_mean_and_codes_are_ints():
    own = FormationVecEnv(num_teams=2, seed=0, max_cycles=2)
    team = FormationVecEnv(num_teams=2, seed=0, max_cycles=2, team_reward=True)
    own.reset(), team.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (12, 4)).astype(np.float32)
    _, own_rewards, _, _ = own.step(actions)
    obs, team_rewards, _, _ = team.step(actions)
    assert obs.dtype == np.float32
    means = own_rewards.reshape(2, 6).mean(axis=1)
    np.testing.assert_allclose(team_rewards.reshape(2, 6), np.repeat(means[:, None], 6, axis=1), rtol=1e-6)
    _, _, dones, infos = team.step(actions)  # truncated: the teams reset
    assert dones.all() and infos[0]["termination"] == 0 and type(infos[0]["termination"]) is int
    assert infos[0]["terminal_observation"].dtype == np.float32
    with pytest.raises(TypeError, match="team_reward"):
        FormationVecEnv(num_teams=1, team_reward=1)


def test_termination_codes_name_their_reasons():
    assert termination_reason(0) == ""
    assert termination_reason(np.int64(64 | 4)) == "tilt limit, collision"
    with pytest.raises(ValueError, match="name no reason"):
        termination_reason(1 << 12)
    with pytest.raises(TypeError, match="int"):
        termination_reason("collision")


def test_learning_gain_box_is_certified_and_holds_the_tuned_gains():
    """The wide box of the learning tasks: certified on the paper's ring at 0.05 s, its random
    frozen members stable by eigenvalues, and it holds the factors of the ``tuned`` gains."""
    import json
    from pathlib import Path

    paper = Topology.paper()
    assert certify_gain_box(paper, FollowerGains(), LEARNING_GAIN_BOX, 0.05).stable
    box = np.array(LEARNING_GAIN_BOX)
    assert largest_frozen_box_radius(LEARNING_GAIN_BOX, paper, 0.05, samples=100, seed=1) < 1.0
    tuned = json.loads((Path(__file__).parents[1] / "baselines" / "tuned" / "standard.json").read_text())
    factors = np.r_[np.divide(tuned["alpha_p"], FollowerGains().position), np.divide(tuned["alpha_psi"], (0.4, 1.3))]
    assert np.all((box[:, 0] <= factors + 1e-9) & (factors <= box[:, 1] + 1e-9))
    wider = list(LEARNING_GAIN_BOX)
    wider[3] = (0.6, 1.0)  # α⁴'s floor 0.7 → 0.6 loses the slowest mode
    verdict = certify_gain_box(paper, FollowerGains(), wider, 0.05)
    assert not verdict.stable and "λ = 0.1208" in verdict.failure
    assert build_task(action_mode="gains", gain_box="learning").gain_box_certificate.stable
    with pytest.raises(ValueError, match="unknown gain_box 'wide'"):
        build_task(action_mode="gains", gain_box="wide")


@pytest.mark.parametrize("env_id", ["quadform/FormationRobustGains-v0", "quadform/FormationRobustSetpoint-v0"])
def test_learning_ids_train_on_the_robust_world_with_random_references(env_id):
    env = gymnasium.make(env_id)
    obs, info = env.reset(seed=0)
    task = env.unwrapped.task
    assert obs.dtype == np.float32 and obs.shape == (6 * 81,)
    assert task.scenario.leader.reference.name == "random" and len(task.disturbance_names) == 7
    assert all(isinstance(v, (int, float, np.ndarray, np.generic)) for v in info.values())
    assert math.isfinite(env.step(np.zeros(env.action_space.shape))[1])


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("disturbances", [None, "robust"])
def test_float32_observations_are_the_float64_ones_rounded(backend, disturbances):
    """The engine writes float32 observations itself: each is its float64 twin rounded once,
    the physics and the baseline law stay float64 (same states, commands and rewards), and every
    step returns fresh arrays."""
    scenario = build_scenario("train", disturbances=disturbances)
    tasks = [
        FormationTask(scenario, 4, action_mode="residual", backend=backend, observation_dtype=d)
        for d in ("float64", "float32")
    ]
    first = [task.reset(3) for task in tasks]
    assert first[1].dtype == np.float32 and np.array_equal(first[0].astype(np.float32), first[1])
    rng = np.random.default_rng(4)
    previous = None
    for _ in range(5):
        actions = rng.uniform(-1, 1, (4, 6, 4))
        step64, step32 = (task.step(actions) for task in tasks)
        assert step32.observations.dtype == np.float32 and step32.observations is not previous
        np.testing.assert_array_equal(step64.observations.astype(np.float32), step32.observations)
        np.testing.assert_array_equal(step64.rewards, step32.rewards)
        np.testing.assert_array_equal(step64.commands, step32.commands)
        np.testing.assert_array_equal(tasks[0].team.state, tasks[1].team.state)
        previous = step32.observations


def test_vecenv_float32_observations_match_float64_ones():
    envs = [FormationVecEnv(num_teams=2, seed=1, observation_dtype=d) for d in ("float32", "float64")]
    for env in envs:
        env.reset()
    for _ in range(3):
        step32, step64 = (env.step(np.full((12, 4), 0.2, np.float32))[0] for env in envs)
    assert step32.dtype == np.float32 and np.array_equal(step64.astype(np.float32), step32)
