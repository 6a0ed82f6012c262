"""The PettingZoo environment formation_v0: conformance, locality, baseline, episode ends."""

import copy
import pickle

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import max_cycles_test, parallel_api_test, parallel_seed_test, render_test

from baselines import ConsensusPolicy, ZeroPolicy
from quadform_env import formation_v0
from quadform_env.sim.engine import make_engine
from quadform_env.sim.scenario import FixedStart, SafetyLimits, paper_scenario
from quadform_env.sim.simulation import simulate_consensus
from quadform_env.sim.team import Termination
from quadform_env.task.task import termination_reason


def run_episode(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    states = [env.unwrapped.task.team.state[0].copy()]
    rewards, last_info = [], None
    while env.agents:
        actions, _ = policy.predict(obs)
        obs, reward, _, _, last_info = env.step(actions)
        states.append(env.unwrapped.task.team.state[0].copy())
        rewards.append(list(reward.values()))
    return np.array(states), np.array(rewards), last_info


def test_pettingzoo_conformance():
    parallel_api_test(formation_v0.parallel_env(), num_cycles=300)
    parallel_seed_test(lambda: formation_v0.parallel_env(), num_cycles=100)
    max_cycles_test(formation_v0)
    render_test(lambda render_mode=None: formation_v0.env(render_mode=render_mode, max_cycles=5))


def test_registered_with_pettingzoo():
    env = pettingzoo.make("parallel", "quadform/formation-v0", max_cycles=7)
    assert env.max_cycles == 7
    aec = pettingzoo.make("aec", "quadform/formation-v0")
    aec.reset(seed=0)
    assert aec.agent_selection == "follower_0"


def test_spaces_and_agents():
    env = formation_v0.parallel_env()
    assert env.possible_agents == [f"follower_{i}" for i in range(6)]
    space = env.observation_space("follower_0")
    assert space.shape == (78,) and space.dtype == np.float32
    assert space is env.observation_space("follower_0")
    wide = formation_v0.parallel_env(observation_dtype="float64")
    assert wide.observation_space("follower_0").dtype == np.float64
    with pytest.raises(ValueError, match="observation_dtype"):
        formation_v0.parallel_env(observation_dtype="float16")
    action = env.action_space("follower_5")
    assert action.shape == (4,) and action.dtype == np.float32 and action.low.min() == -1 and action.high.max() == 1
    obs, infos = env.reset(seed=3)
    assert all(space.contains(o) and o.dtype == np.float32 for o in obs.values())
    wide_obs, _ = wide.reset(seed=3)
    # the same float64 physics: float32 observations are its rounding
    assert np.array_equal(wide_obs["follower_2"].astype(np.float32), obs["follower_2"])
    assert wide_obs["follower_2"].dtype == np.float64
    assert env.state().shape == env.state_space.shape == (14 * 7 + 4 * 6 + 4,)
    assert set(infos["follower_0"]) >= {"slot_error_m", "yaw_error_rad", "termination", "time_s"}
    with pytest.raises(ValueError, match="unknown agent 'leader'"):
        env.observation_space("leader")


def test_same_seed_same_trajectory_and_copies():
    policy = ZeroPolicy()
    a = run_episode(formation_v0.parallel_env(max_cycles=40), policy, seed=11)[0]
    b = run_episode(formation_v0.parallel_env(max_cycles=40), policy, seed=11)[0]
    c = run_episode(formation_v0.parallel_env(max_cycles=40), policy, seed=12)[0]
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    env = formation_v0.parallel_env()
    env.reset(seed=5)
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    actions = {agent: np.full(4, 0.3) for agent in env.agents}
    expected = env.step(actions)[0]
    for twin in twins:
        got = twin.step(actions)[0]
        assert all(np.array_equal(got[k], expected[k]) for k in expected)


@pytest.mark.parametrize("options", [{}, {"disturbances": "robust"}, {"disturbances": "links"}])
def test_infos_are_the_task_metrics_of_each_agent(options):
    """Each agent's info holds its entries of ``task.step_infos()`` as Python numbers (yaw as
    |error|), its applied command, the team's time and termination code, and, in a mixture of
    presets or with switching links, the team's entries."""
    env = formation_v0.parallel_env(max_cycles=30, **options)
    if options:  # the infos do not depend on the engine: spare the suite two compilations
        env.task.team.engine = make_engine("numpy")
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(12):
        _, _, _, _, infos = env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
    metrics = env.task.step_infos()
    extra = {key for key in ("leader_reachable", "disturbance") if key in metrics}
    expected = {"robust": {"disturbance", "leader_reachable"}, "links": {"leader_reachable"}}
    assert extra == expected.get(options.get("disturbances"), set())
    for i, agent in enumerate(env.possible_agents):
        info = infos[agent]
        assert (
            set(info)
            == {"slot_error_m", "velocity_error_mps", "yaw_error_rad", "tilt_rad", "command"}
            | {
                "time_s",
                "termination",
            }
            | extra
        )
        for key in ("slot_error_m", "velocity_error_mps", "yaw_error_rad", "tilt_rad"):
            assert type(info[key]) is float and info[key] == metrics[key][0, i]
        assert info["time_s"] == metrics["time_s"][0] > 0 and type(info["termination"]) is int
        np.testing.assert_array_equal(info["command"], env.task.team.follower_commands[0, i])
        for key in extra:
            assert info[key] == metrics[key][0].item()


def test_observations_are_local():
    """Changing a non-neighbour (or the leader, for a follower that does not hear it) leaves
    a follower's observation unchanged."""
    env = formation_v0.parallel_env(scenario="paper")
    env.reset(seed=0)
    task = env.unwrapped.task
    before = task.observations()[0]
    # ring 0-1-2-3-4-5-0; the leader is heard by 0 and 3
    task.team.state[0, 3, 0:6] += [0.7, -0.2, 0.4, 0.3, 0.1, -0.5]
    task.team.follower_commands[0, 3] += 0.25
    task.team.refresh()
    after = task.observations()[0]
    for follower in (0, 1, 5):
        np.testing.assert_array_equal(after[follower], before[follower])
    for follower in (2, 3, 4):
        assert not np.array_equal(after[follower], before[follower])
    before = after
    task.team.state[0, -1, 0:3] += [0.5, 0.5, -0.5]
    task.team.state[0, -1, 10] += 0.3
    task.team.refresh()
    after = task.observations()[0]
    for follower in (1, 2, 4, 5):
        np.testing.assert_array_equal(after[follower], before[follower])
    for follower in (0, 3):
        assert not np.array_equal(after[follower], before[follower])


@pytest.mark.parametrize("variant", ["feedforward", "joint"])
def test_baseline_from_observations_reproduces_the_direct_simulation(variant):
    env = formation_v0.parallel_env(scenario="paper", max_cycles=4000, observation_dtype="float64")
    states, _, _ = run_episode(env, ConsensusPolicy.from_env(env, variant))
    reference = simulate_consensus(paper_scenario(horizon=40.0), variant)
    assert states.shape == reference.states.shape
    assert np.abs(states[..., 0:3] - reference.states[..., 0:3]).max() < 1e-9


def test_residual_mode_with_zero_residual_is_the_baseline():
    snap_env = formation_v0.parallel_env(max_cycles=200, observation_dtype="float64")
    residual_env = formation_v0.parallel_env(max_cycles=200, action_mode="residual", observation_dtype="float64")
    a, _, _ = run_episode(snap_env, ConsensusPolicy.from_env(snap_env))
    b, _, _ = run_episode(residual_env, ZeroPolicy())
    c, _, _ = run_episode(residual_env, ConsensusPolicy.from_env(residual_env))
    np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(a, c, atol=1e-12)


def test_baseline_solves_the_default_task():
    env = formation_v0.parallel_env()
    policy = ConsensusPolicy.from_env(env)
    for seed in range(3):
        states, _, info = run_episode(env, policy, seed=seed)
        assert len(states) == 601  # truncated at max_cycles, not terminated
        assert max(i["slot_error_m"] for i in info.values()) < 0.02


def test_rewards_follow_the_documented_formula():
    env = formation_v0.parallel_env(max_cycles=3)
    env.reset(seed=2)
    task = env.unwrapped.task
    action = np.array([0.2, -0.1, 0.05, 0.3])
    _, rewards, _, _, infos = env.step({agent: action for agent in env.agents})
    w, dt = task.reward_weights, task.scenario.control_period
    for agent, reward in rewards.items():
        info = infos[agent]
        expected = -dt * (
            w.position * info["slot_error_m"]
            + w.velocity * info["velocity_error_mps"]
            + w.yaw * info["yaw_error_rad"]
            + w.effort * np.sum(action**2)
        )
        assert reward == pytest.approx(expected, rel=1e-12)


def test_truncation_at_max_cycles():
    env = formation_v0.parallel_env(max_cycles=5)
    env.reset(seed=0)
    for k in range(5):
        _, _, terminations, truncations, _ = env.step({a: np.zeros(4) for a in env.agents})
        assert not any(terminations.values())
        assert all(truncations.values()) == (k == 4)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def drive(env, action, steps=1000):
    env.reset(seed=0)
    for _ in range(steps):
        obs, rewards, terminations, _, infos = env.step({a: np.asarray(action, float) for a in env.agents})
        if any(terminations.values()):
            return obs, rewards, infos
    raise AssertionError("the episode did not terminate")


@pytest.mark.parametrize(
    "options, action, reason",
    [
        ({"limits": SafetyLimits(max_tilt=0.2)}, [1, 0, 0, 0], "tilt limit"),
        (
            {"limits": SafetyLimits(thrust_range=(0.001, 3.0)), "snap_limit": 5.0, "control_period": 0.005},
            [0, 0, 1, 0],
            "inner-loop singularity",
        ),
        ({"snap_limit": 200.0}, [0, 0, 1, 0], "thrust limit"),
        ({"limits": SafetyLimits(max_formation_error=1.2)}, [0, 1, 0, 0], "divergence bound"),
        ({"yaw_accel_limit": 50.0}, [0, 0, 0, 1], "angular rate limit"),
        (
            {
                "snap_limit": 1e300,
                "limits": SafetyLimits(
                    max_tilt=3.1, max_rate=1e308, thrust_range=(1e-300, 1e308), max_formation_error=1e308
                ),
            },
            [1, 1, 1, 1],
            "non-finite",
        ),
    ],
)
def test_terminations_carry_a_reason_and_never_leak_nan(options, action, reason):
    env = formation_v0.parallel_env(**options)
    obs, rewards, infos = drive(env, action)
    code = infos["follower_0"]["termination"]
    assert type(code) is int and reason in termination_reason(code)
    assert all(np.all(np.isfinite(o)) for o in obs.values())
    assert all(np.isfinite(r) and r <= -env.unwrapped.task.reward_weights.termination for r in rewards.values())


def test_collision_terminates():
    start = FixedStart(follower_positions=((0, 1, 0), (0.1, 1, 0), (0, -1, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -1)))
    env = formation_v0.parallel_env(initial_state=start, collision_distance=0.2)
    _, _, infos = drive(env, [0, 0, 0, 0], steps=2)
    assert termination_reason(infos["follower_1"]["termination"]) == "collision"
    assert infos["follower_1"]["termination"] == int(Termination.COLLISION)


def test_bad_actions_and_options_raise():
    env = formation_v0.parallel_env()
    env.reset(seed=0)
    good = {a: np.zeros(4) for a in env.agents}
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(good | {"follower_2": np.array([0.0, np.nan, 0.0, 0.0])})
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        env.step(good | {"follower_2": np.zeros(3)})
    with pytest.raises(ValueError, match="unknown agent"):
        env.step(good | {"follower_9": np.zeros(4)})
    with pytest.raises(ValueError, match="missing actions"):
        env.step({"follower_0": np.zeros(4)})
    with pytest.raises(TypeError, match=r"unknown option\(s\) \['num_drones'\]"):
        formation_v0.parallel_env(num_drones=3)
    with pytest.raises(ValueError, match="render_mode"):
        formation_v0.parallel_env(render_mode="ascii")
    with pytest.raises(ValueError, match="action_mode"):
        formation_v0.parallel_env(action_mode="torque")
    with pytest.raises(ValueError, match="unknown scenario"):
        formation_v0.parallel_env(scenario="moon")


def test_out_of_range_actions_are_clipped():
    a, b = formation_v0.parallel_env(max_cycles=3), formation_v0.parallel_env(max_cycles=3)
    for env in (a, b):
        env.reset(seed=1)
    big = a.step({agent: np.array([5.0, -3.0, 0.5, 2.0]) for agent in a.agents})[0]
    clipped = b.step({agent: np.array([1.0, -1.0, 0.5, 1.0]) for agent in b.agents})[0]
    assert all(np.array_equal(big[k], clipped[k]) for k in big)


def test_configuration_by_keyword():
    env = formation_v0.parallel_env(
        num_followers=9,
        topology="star",
        formation="wedge",
        leader_reference="circle",
        control_period=0.02,
        substeps=3,
        max_cycles=50,
    )
    task = env.unwrapped.task
    assert env.possible_agents[-1] == "follower_8"
    assert task.scenario.topology.name == "star" and task.scenario.formation.name == "wedge"
    assert task.scenario.control_period == 0.02 and task.scenario.substeps == 3 and task.max_cycles == 50
    assert env.observation_space("follower_0").shape == (18 + 20 * 9,)
    obs, _ = env.reset(seed=0)
    assert len(obs) == 9


def test_render_rgb_array_returns_each_frame_and_keeps_none():
    env = formation_v0.parallel_env(render_mode="rgb_array", max_cycles=4)
    env.reset(seed=0)
    frames = [env.render()]
    while env.agents:
        env.step({a: np.zeros(4) for a in env.agents})
        frames.append(env.render())
    assert frames[0].shape == (480, 640, 3) and frames[0].dtype == np.uint8
    assert frames[0].std() > 0
    assert not np.array_equal(frames[0], frames[-1])  # the clock and the team moved
    assert not any(isinstance(v, list) and v and isinstance(v[0], np.ndarray) for v in vars(env).values())
