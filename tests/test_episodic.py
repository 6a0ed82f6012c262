"""One decision per episode: the held-action policy, the bandit VecEnv, the PPO run and its loader."""

import json

import numpy as np
import pytest
import yaml

from baselines.held import HeldActionPolicy
from baselines.loading import resolve_policy
from baselines.rollout import rollout_scenario
from baselines.suites import EvalScenario
from training.episodic import (
    DEFAULT_HYPERPARAMS,
    GAINS_TASK,
    EpisodeDecisionVecEnv,
    build_parser,
    check_arguments,
    default_hyperparams,
    default_teams,
    main,
    train_episodic,
)

GAINS = {"action_mode": "gains", "gain_box": "learning"}
SHORT_TASK = GAINS_TASK | {"max_cycles": 80}


class _Constant:
    """Every row gets the same action at every decision (the reference for a held action)."""

    def __init__(self, action) -> None:
        self.action = np.asarray(action, dtype=np.float64)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.tile(self.action, (np.asarray(observation).shape[0], 1)), state


class _Task:
    class scenario:  # the attribute layout of FormationTask
        control_period = 0.05

    action_period = 2


def test_a_held_action_flies_exactly_as_a_constant_policy_and_a_population_acts_per_team():
    a, b = np.full(6, 0.5), np.linspace(-0.8, 0.8, 6)
    scenario = EvalScenario("x", {"max_cycles": 60}, (3, 4))
    held = [e["cost"] for e in rollout_scenario(HeldActionPolicy(a), scenario, GAINS).episodes]
    constant = [e["cost"] for e in rollout_scenario(_Constant(a), scenario, GAINS).episodes]
    assert held == constant
    other = [e["cost"] for e in rollout_scenario(_Constant(b), scenario, GAINS).episodes]
    assert all(abs(x - y) > 1e-3 * y for x, y in zip(held, other, strict=True))
    population = HeldActionPolicy(np.stack([a, b])[:, None, :], followers=6)
    mixed = [e["cost"] for e in rollout_scenario(population, scenario, GAINS).episodes]
    assert mixed == pytest.approx([held[0], other[1]], rel=1e-12)


def test_a_schedule_switches_at_its_segment_starts_on_the_decision_clock():
    """Decisions every 2 × 0.05 s: segment 1 from t = 0.3 s is decision 3; episode_start resets."""
    schedule = np.array([np.zeros(6), np.ones(6)])
    policy = HeldActionPolicy(schedule, (0.0, 0.3))
    with pytest.raises(RuntimeError, match="bind"):
        policy.predict(np.zeros((2, 5)))
    policy.bind(_Task())
    firsts = [policy.predict(np.zeros((2, 5)), None, np.array([k == 0] * 2))[0][:, 0] for k in range(5)]
    assert [f.tolist() for f in firsts] == [[0, 0], [0, 0], [0, 0], [1, 1], [1, 1]]
    again, _ = policy.predict(np.zeros((2, 5)), None, np.array([True, False]))
    assert again[:, 0].tolist() == [0.0, 1.0]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(6), (0.5,)), "start at 0"),
        ((np.zeros(6), (0.0, 1.0, 1.0)), "increase"),
        ((np.zeros((2, 6)), (0.0,)), "shape"),
        ((np.full(6, 1.5), (0.0,)), r"\[-1, 1\]"),
        ((np.full(6, np.nan), (0.0,)), "finite"),
        ((np.zeros((2, 1, 6)), (0.0,)), "followers"),
    ],
)
def test_held_action_policy_rejects_bad_input(args, match):
    with pytest.raises(ValueError, match=match):
        HeldActionPolicy(*args)


def test_a_population_checks_its_rows():
    policy = HeldActionPolicy(np.zeros((2, 1, 6)), followers=3)
    with pytest.raises(ValueError, match="6 rows, got 5"):
        policy.predict(np.zeros((5, 4)))


def test_the_bandit_reward_is_the_log_cost_ratio_to_the_papers_law_on_the_same_seed():
    env = EpisodeDecisionVecEnv(num_teams=3, seed=0, task_options=SHORT_TASK)
    assert env.observation_space.shape == (1,) and env.action_space.shape == (6,)
    env.reset()
    env.step_async(np.zeros((3, 6), np.float32))
    _, rewards, dones, infos = env.step_wait()
    assert np.all(dones) and np.all(np.abs(rewards) < 1e-9)  # the zero action is the paper's law
    seeds = [info["seed"] for info in infos]
    assert len(set(seeds)) == 3 and all(0 <= s < 900 for s in seeds)
    action = np.array([0.9, 0.7, -0.5, -0.9, 0.9, 0.8])
    rewards, _ = env.episode_rewards(np.tile(action, (3, 1)), seeds)
    scenario = EvalScenario("check", {"leader_reference": "random", "max_cycles": 80}, tuple(seeds))
    paper = [e["cost"] for e in rollout_scenario(_Constant(np.zeros(6)), scenario, GAINS).episodes]
    learned = [e["cost"] for e in rollout_scenario(_Constant(action), scenario, GAINS).episodes]
    assert rewards == pytest.approx(np.log(np.array(paper) / np.array(learned)), rel=1e-9)
    assert env.follower_transitions == 2 * 3 * 80 * 6
    with pytest.raises(ValueError, match="actions"):
        env.step_async(np.zeros((3, 5), np.float32))
    with pytest.raises(ValueError, match="num_teams"):
        EpisodeDecisionVecEnv(num_teams=901)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--algo", "a2c"], "--algo"),
        (["--num-teams", "0"], "--num-teams"),
        (["--max-minutes", "-1"], "--max-minutes"),
        (["--segments", "5", "2"], "--segments"),
    ],
)
def test_cli_names_the_bad_option_in_one_line(argv, match, capsys, tmp_path):
    assert main([*argv, "--run-dir", str(tmp_path / "run"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and match in err


def test_ppo_moves_the_held_gains_toward_the_tuned_law_and_the_run_scores_as_saved(tmp_path):
    """From the paper's law (a = 0), 24 updates of 32 episodes must find the direction of the
    tuned gains (a* ≈ (0.92, 0.73, −0.51, −0.88, 0.92, 0.85)): the first and fourth components
    move by more than 0.2 with a*'s signs and the validation score rises above 1.2."""
    run = tmp_path / "run"
    args = build_parser().parse_args(
        ["--seed", "1", "--num-teams", "32", "--episodes", str(24 * 32), "--validate-every", "12"]
        + ["--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    history = json.loads((run / "evaluations.json").read_text())
    assert history[0]["score"] == pytest.approx(1.0, abs=1e-9)
    final = np.array(history[-1]["action"][0])
    assert final[0] > 0.2 and final[3] < -0.2
    assert history[-1]["score"] > 1.2
    policy, _, options, team = resolve_policy(str(run))
    assert isinstance(policy, HeldActionPolicy) and options == GAINS | {"obstacle_block": False} and not team
    assert np.allclose(policy.actions, history[-1]["action"])


def _fake_run(folder, clock_column: str, scale: float, transitions_column: str = "time/total_timesteps"):
    """A run folder with a progress.csv (returns and a clock) and evaluations.json."""
    folder.mkdir()
    rows = [f"rollout/ep_rew_mean,{transitions_column},{clock_column}"]
    rows += [f"{-10 + k},{1000 * k},{scale * k}" for k in range(1, 6)]
    (folder / "progress.csv").write_text("\n".join(rows) + "\n")
    history = [{"timesteps": 0, "score": 1.0}, {"timesteps": 2500, "score": 1.5}, {"timesteps": 5000, "score": 2.0}]
    (folder / "evaluations.json").write_text(json.dumps(history))
    return folder


def test_wall_clock_curves_put_each_run_at_its_own_clock(tmp_path):
    from training.plots import _training_returns, _wall_clock, seed_band

    sb3 = _fake_run(tmp_path / "sb3", "time/time_elapsed", 60.0)  # 1000 transitions a minute
    ars = _fake_run(tmp_path / "ars", "time/wall_seconds", 30.0)
    assert _wall_clock(sb3) == ([0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0], [0.0, 60.0, 120.0, 180.0, 240.0, 300.0])
    assert _wall_clock(ars)[1][-1] == 150.0
    episodic = _fake_run(tmp_path / "episodic", "time/time_elapsed", 60.0, "time/follower_transitions")
    assert _training_returns(episodic)[0] == [1000.0, 2000.0, 3000.0, 4000.0, 5000.0]
    path = seed_band([sb3, ars], tmp_path / "band.png", x="wall")
    assert path.stat().st_size > 10_000
    with pytest.raises(ValueError, match="x must be"):
        seed_band([sb3, ars], tmp_path / "band.png", x="episodes")


def test_the_linear_snap_law_at_the_papers_theta_flies_the_papers_law_and_zero_commands_nothing():
    from baselines.held import episodic_policy, paper_action
    from baselines.linear import PAPER_THETA, THETA_BOUNDS, LinearSnapPolicy

    scenario = EvalScenario("x", {"leader_reference": "random", "max_cycles": 80}, (5, 6))
    paper, _, snap, _ = resolve_policy("feedforward")
    expected = [e["cost"] for e in rollout_scenario(paper, scenario, snap).episodes]
    linear = [e["cost"] for e in rollout_scenario(LinearSnapPolicy(PAPER_THETA), scenario, snap).episodes]
    assert linear == pytest.approx(expected, rel=1e-12)
    assert np.allclose(paper_action("linear-snap") * THETA_BOUNDS, PAPER_THETA)
    zero = LinearSnapPolicy(np.zeros(8))
    obs = np.random.default_rng(0).normal(size=(3, 78))
    assert np.array_equal(zero.predict(obs)[0], np.zeros((3, 4)))
    # a population: team 0 flies the paper's θ, team 1 nothing
    population = episodic_policy("linear-snap", np.stack([paper_action("linear-snap"), np.zeros(8)]), followers=6)
    mixed = [e["cost"] for e in rollout_scenario(population, scenario, snap).episodes]
    nothing = [e["cost"] for e in rollout_scenario(zero, scenario, snap).episodes]
    assert mixed == pytest.approx([expected[0], nothing[1]], rel=1e-12)
    with pytest.raises(ValueError, match="theta must have shape"):
        LinearSnapPolicy(np.zeros(7))
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        LinearSnapPolicy.from_actions(np.full(8, 2.0))
    with pytest.raises(ValueError, match="one segment"):
        episodic_policy("linear-snap", np.zeros(16), (0.0, 5.0))
    with pytest.raises(ValueError, match="policy must be one of"):
        episodic_policy("snap", np.zeros(6))


def test_the_linear_snap_bandit_rewards_the_papers_theta_with_zero():
    env = EpisodeDecisionVecEnv(
        num_teams=2,
        seed=0,
        policy="linear-snap",
        task_options={"action_mode": "snap", "leader_reference": "random", "max_cycles": 80},
    )
    from baselines.held import paper_action

    assert env.action_space.shape == (8,) and env.env_options == {"action_mode": "snap"}
    seeds = [3, 4]
    rewards, _ = env.episode_rewards(np.tile(paper_action("linear-snap"), (2, 1)), seeds)
    assert np.all(np.abs(rewards) < 1e-9)
    nothing, _ = env.episode_rewards(np.zeros((2, 8)), seeds)
    scenario = EvalScenario("check", {"leader_reference": "random", "max_cycles": 80}, tuple(seeds))
    paper, _, snap, _ = resolve_policy("feedforward")
    zero = resolve_policy("zero")[0]
    costs = [[e["cost"] for e in rollout_scenario(p, scenario, snap).episodes] for p in (paper, zero)]
    assert nothing == pytest.approx(np.log(np.array(costs[0]) / np.array(costs[1])), rel=1e-9)
    assert np.all(nothing < 0.0)  # no command at all costs more than the law


def test_a_random_stable_start_is_hurwitz_on_the_graph_and_the_run_starts_there(tmp_path):
    from baselines.linear import PAPER_THETA, THETA_BOUNDS, LinearSnapPolicy, is_hurwitz_on
    from baselines.scoring import report
    from quadform_env.control.certificate import consensus_spectrum
    from quadform_env.task.config import build_task
    from training.episodic import TASKS, _random_stable_start

    free = TASKS["linear-snap"]
    spectrum = consensus_spectrum(build_task().scenario.topology).real
    # the paper's gains need their feed-forward: without it the slowest mode (λ = 0.12) is unstable
    assert not is_hurwitz_on(PAPER_THETA, spectrum) and is_hurwitz_on(PAPER_THETA, spectrum[1:])
    assert not is_hurwitz_on(np.zeros(8), spectrum)
    start = _random_stable_start(3, free)
    assert np.all(np.abs(start) <= 1.0) and is_hurwitz_on(start * THETA_BOUNDS, spectrum)
    assert np.array_equal(start, _random_stable_start(3, free))
    assert not np.array_equal(start, _random_stable_start(4, free))
    run = tmp_path / "linear"
    args = build_parser().parse_args(
        ["--policy", "linear-snap", "--init", "random-stable", "--seed", "3", "--num-teams", "16", "--episodes", "32"]
        + ["--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    history = json.loads((run / "evaluations.json").read_text())
    assert np.allclose(history[0]["action"][0], start, atol=1e-6)
    expected = report(LinearSnapPolicy.from_actions(np.float32(start)), "x", "validation", {"action_mode": "snap"})
    assert history[0]["score"] == pytest.approx(expected["score"], rel=1e-6)
    policy, _, options, _ = resolve_policy(str(run))
    assert isinstance(policy, LinearSnapPolicy) and options == {"action_mode": "snap", "obstacle_block": False}
    assert main(["--init", "random-stable", "--run-dir", str(tmp_path / "x"), "--no-progress"]) == 2


def test_the_obstacles_world_flies_the_law_and_its_reference_through_the_cbf_filter(tmp_path):
    from baselines.held import paper_action
    from baselines.linear import LinearSnapPolicy
    from baselines.safety import CBFFilter
    from training.episodic import OBSTACLE_TASK

    env = EpisodeDecisionVecEnv(4, seed=0, task_options=OBSTACLE_TASK, policy="linear-snap", safety_filter="cbf")
    paper = np.tile(paper_action("linear-snap"), (4, 1))
    rewards, episodes = env.episode_rewards(paper, [5, 6, 7, 8])
    np.testing.assert_allclose(rewards, 0.0, atol=1e-12)  # the reference is the same law through the same filter
    assert all("infeasible_steps" in e and e["infeasible_steps"] is not None for e in episodes)
    run = tmp_path / "obstacles"
    args = build_parser().parse_args(
        ["--policy", "linear-snap", "--init", "random-stable", "--world", "obstacles", "--num-teams", "4"]
        + ["--episodes", "8", "--validate-every", "100", "--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["safety_filter"] == "cbf" and config["env_id"] == "quadform/FormationObstacles-v0"
    policy, _, options, _ = resolve_policy(str(run))
    assert isinstance(policy, CBFFilter) and isinstance(policy.policy, LinearSnapPolicy)
    assert options["obstacle_block"] is None and options["action_mode"] == "snap"
    with pytest.raises(ValueError, match="--world obstacles trains the snap-mode linear laws"):
        train_episodic(build_parser().parse_args(["--world", "obstacles", "--run-dir", str(tmp_path / "x")]))


def test_a_tuned_start_is_the_tuned_law_within_the_bounds(tmp_path):
    from baselines.analytic import load_tuned_gains, tuned_gains_path
    from baselines.linear import PAPER_THETA, THETA_BOUNDS, law_action
    from quadform_env.control.gains import FollowerGains

    np.testing.assert_allclose(law_action(FollowerGains()) * THETA_BOUNDS, PAPER_THETA)
    tuned = load_tuned_gains(tuned_gains_path("standard"))
    start = law_action(tuned)
    assert start[6] == 1.0 and tuned.yaw[0] > THETA_BOUNDS[6]  # α_ψ¹ = 1.6 is held at its bound 1
    np.testing.assert_allclose(start[1:5] * THETA_BOUNDS[1:5], tuned.position)
    run = tmp_path / "tuned"
    args = build_parser().parse_args(
        ["--policy", "linear-snap", "--init", "tuned", "--num-teams", "4", "--episodes", "4"]
        + ["--validate-every", "100", "--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    history = json.loads((run / "evaluations.json").read_text())
    np.testing.assert_allclose(history[0]["action"][0], start, atol=1e-6)  # validated where it starts
    with pytest.raises(ValueError, match="--init tuned applies to --policy linear-snap or linear-integral only"):
        train_episodic(build_parser().parse_args(["--init", "tuned", "--run-dir", str(tmp_path / "x")]))


def test_the_linear_integral_law_is_the_integral_baseline_at_its_gains_and_the_linear_law_without_theta0():
    from baselines.analytic import IntegralPolicy, load_tuned_gains, tuned_gains_path
    from baselines.held import episodic_policy, paper_action
    from baselines.linear import (
        INTEGRAL_THETA_BOUNDS,
        PAPER_INTEGRAL_THETA,
        PAPER_THETA,
        LinearIntegralPolicy,
        LinearSnapPolicy,
        law_action,
    )

    gains = load_tuned_gains(tuned_gains_path("robust", "integral"))
    theta = np.array([1.0, *gains.position, 1.0, *gains.yaw])
    assert np.all(theta <= INTEGRAL_THETA_BOUNDS)  # the tuned law lies inside the bounds
    np.testing.assert_allclose(law_action(gains) * INTEGRAL_THETA_BOUNDS, theta)
    snap = {"action_mode": "snap"}
    for world in ({}, {"disturbances": "wind"}, {"disturbances": "mismatch"}):  # K_i > 0 throughout
        scenario = EvalScenario("x", world | {"max_cycles": 200}, (5, 6))
        integral = [e["cost"] for e in rollout_scenario(IntegralPolicy(gains), scenario, snap).episodes]
        linear = [e["cost"] for e in rollout_scenario(LinearIntegralPolicy(theta), scenario, snap).episodes]
        assert linear == pytest.approx(integral, rel=1e-10)
    # the integral level matters: without θ₀ the wind's steady offset stays and the cost differs
    scenario = EvalScenario("x", {"disturbances": "wind", "max_cycles": 200}, (5, 6))
    without = np.insert(np.delete(theta, 1), 1, 0.0)
    costs = [e["cost"] for e in rollout_scenario(LinearIntegralPolicy(without), scenario, snap).episodes]
    plain = [e["cost"] for e in rollout_scenario(LinearSnapPolicy(np.delete(theta, 1)), scenario, snap).episodes]
    assert costs == pytest.approx(plain, rel=1e-12) and costs != pytest.approx(integral, rel=1e-3)
    np.testing.assert_allclose(paper_action("linear-integral") * INTEGRAL_THETA_BOUNDS, PAPER_INTEGRAL_THETA)
    np.testing.assert_allclose(np.delete(PAPER_INTEGRAL_THETA, 1), PAPER_THETA)
    # a population: team 0 flies the tuned integral law, team 1 the paper's
    population = episodic_policy(
        "linear-integral", np.stack([law_action(gains), paper_action("linear-integral")]), followers=6
    )
    assert isinstance(population, LinearIntegralPolicy)
    paper = [e["cost"] for e in rollout_scenario(resolve_policy("feedforward")[0], scenario, snap).episodes]
    mixed = [e["cost"] for e in rollout_scenario(population, scenario, snap).episodes]
    wind_integral = [e["cost"] for e in rollout_scenario(IntegralPolicy(gains), scenario, snap).episodes]
    assert mixed == pytest.approx([wind_integral[0], paper[1]], rel=1e-10)


def test_the_integral_accumulator_steps_by_the_decision_period_and_restarts_with_the_episode():
    from baselines.linear import LinearIntegralPolicy
    from quadform_env.task.config import build_task

    task = build_task(action_mode="snap", action_period=2)
    policy = LinearIntegralPolicy(np.r_[0.0, 1.0, np.zeros(7)], dt=1.0)
    policy.bind(task)
    assert policy.dt == pytest.approx(0.1) and policy.accumulator is None
    obs = np.asarray(task.reset(seed=3)[0], dtype=np.float64).reshape(task.num_followers, -1)
    first = policy.commands(obs, np.ones(len(obs), bool))
    z = policy.accumulator.copy()
    second = policy.commands(obs, np.zeros(len(obs), bool))
    np.testing.assert_allclose(policy.accumulator, 2 * z)  # the same error accumulated twice
    np.testing.assert_allclose(second[:, :3], 2 * first[:, :3])  # θ₀ Z / K is the only term
    assert np.all(second[:, 3] == 0.0) and np.any(np.abs(z) > 1e-3)
    restarted = policy.commands(obs, np.array([True] + [False] * (len(obs) - 1)))
    np.testing.assert_allclose(restarted[0], first[0])
    np.testing.assert_allclose(restarted[1:, :3], 3 * first[1:, :3])
    with pytest.raises(ValueError, match="theta must have shape"):
        LinearIntegralPolicy(np.zeros(8))
    with pytest.raises(ValueError, match="dt must be"):
        LinearIntegralPolicy(np.zeros(9), dt=0.0)


def test_the_robust_world_bandit_draws_its_worlds_from_the_seed_and_validates_on_robust_validation(tmp_path):
    from baselines.analytic import load_tuned_gains, tuned_gains_path
    from baselines.held import paper_action
    from baselines.linear import LinearIntegralPolicy, law_action
    from training.episodic import ROBUST_TASK

    env = EpisodeDecisionVecEnv(3, seed=0, task_options=ROBUST_TASK | {"max_cycles": 120}, policy="linear-integral")
    assert env.action_space.shape == (9,) and env.env_options == {"action_mode": "snap"}
    paper = np.tile(paper_action("linear-integral"), (3, 1))
    rewards, _ = env.episode_rewards(paper, [5, 6, 7])
    np.testing.assert_allclose(rewards, 0.0, atol=1e-12)
    tuned = np.tile(law_action(load_tuned_gains(tuned_gains_path("robust", "integral"))), (3, 1))
    gained, _ = env.episode_rewards(tuned, [5, 6, 7])
    # each seed's world is the mixture's draw: the same seed flown alone in that world costs the same
    world = build_world_costs(ROBUST_TASK | {"max_cycles": 120}, LinearIntegralPolicy.from_actions(tuned[0]), [5, 6, 7])
    np.testing.assert_allclose(np.log(env.reference([5, 6, 7])) - np.log(world), gained, rtol=1e-12)
    ratio = EpisodeDecisionVecEnv(
        3, seed=0, task_options=ROBUST_TASK | {"max_cycles": 120}, policy="linear-integral", reward="ratio"
    )
    np.testing.assert_allclose(ratio.episode_rewards(paper, [5, 6, 7])[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(ratio.episode_rewards(tuned, [5, 6, 7])[0], 1.0 - np.exp(-gained), rtol=1e-10)
    with pytest.raises(ValueError, match="reward must be one of"):
        EpisodeDecisionVecEnv(2, reward="linear")
    run = tmp_path / "robust"
    args = build_parser().parse_args(
        ["--policy", "linear-integral", "--init", "tuned", "--world", "robust", "--num-teams", "4"]
        + ["--episodes", "4", "--validate-every", "100", "--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["world"] == "robust" and config["env_id"] == "quadform/FormationRobust-v0"
    assert config["reward"] == "log"
    history = json.loads((run / "evaluations.json").read_text())
    worlds = {"nominal", "wind", "mismatch", "rotors", "noise", "links", "combined"}
    assert set(history[0]["score_per_scenario"]) == worlds  # validated on robust-validation
    np.testing.assert_allclose(history[0]["action"][0], tuned[0], atol=1e-6)  # validated where it starts
    policy, _, options, _ = resolve_policy(str(run))
    assert isinstance(policy, LinearIntegralPolicy) and options["action_mode"] == "snap"
    assert "disturbances" not in options  # scored in each suite's own worlds
    with pytest.raises(ValueError, match="--init random-stable applies to --policy linear-snap only"):
        train_episodic(build_parser().parse_args(["--policy", "linear-integral", "--init", "random-stable"]))


def build_world_costs(task_options: dict, policy, seeds) -> np.ndarray:
    """Episode costs of ``policy`` flown on ``seeds`` in the task of ``task_options``, one seed at a time."""
    costs = []
    for seed in seeds:
        scenario = EvalScenario("one", {k: v for k, v in task_options.items() if k != "action_mode"}, (seed,))
        costs.append(rollout_scenario(policy, scenario, {"action_mode": "snap"}).episodes[0]["cost"])
    return np.array(costs)


def test_a_linear_integral_schedule_switches_on_the_decision_clock_and_integrates_only_once_theta0_is_on():
    from baselines.analytic import load_tuned_gains, tuned_gains_path
    from baselines.held import episodic_policy
    from baselines.linear import LinearIntegralPolicy, law_action
    from quadform_env.task.config import build_task

    tuned = law_action(load_tuned_gains(tuned_gains_path("robust", "integral")))
    late = tuned.copy()
    late[1] = 0.0  # no integral level in the first segment
    snap = {"action_mode": "snap"}
    scenario = EvalScenario("x", {"disturbances": "wind", "max_cycles": 120}, (5, 6))
    single = [e["cost"] for e in rollout_scenario(LinearIntegralPolicy.from_actions(tuned), scenario, snap).episodes]
    same = LinearIntegralPolicy.from_actions(np.stack([tuned, tuned]), segment_starts_s=(0.0, 2.0))
    assert [e["cost"] for e in rollout_scenario(same, scenario, snap).episodes] == pytest.approx(single, rel=1e-12)
    delayed = episodic_policy("linear-integral", np.r_[late, tuned], (0.0, 2.0))
    costs = [e["cost"] for e in rollout_scenario(delayed, scenario, snap).episodes]
    assert costs != pytest.approx(single, rel=1e-4)
    # on the clock: Z stays 0 for the 2 s / 0.05 s = 40 decisions of the first segment, then grows
    task = build_task(action_mode="snap")
    delayed.bind(task)
    obs = np.asarray(task.reset(seed=3)[0], dtype=np.float64).reshape(task.num_followers, -1)
    for decision in range(42):
        delayed.commands(obs, np.full(len(obs), decision == 0))
        zero = np.all(delayed.accumulator == 0.0)
        assert zero == (decision < 40), decision
    population = episodic_policy("linear-integral", np.stack([np.r_[late, tuned], np.r_[tuned, tuned]]), (0.0, 2.0), 6)
    mixed = [e["cost"] for e in rollout_scenario(population, scenario, snap).episodes]
    assert mixed == pytest.approx([costs[0], single[1]], rel=1e-12)
    with pytest.raises(ValueError, match="theta must have shape"):
        LinearIntegralPolicy(np.zeros((3, 9)), segment_starts_s=(0.0, 2.0))
    with pytest.raises(ValueError, match="--segments apply to the gains and linear-integral"):
        train_episodic(build_parser().parse_args(["--policy", "linear-snap", "--segments", "3"]))


def test_the_linear_snap_law_brakes_without_links_as_the_papers_law_does():
    """In the links world some followers lose every link (K_i = 0): at the paper's θ the linear
    law must still fly the paper's law, braking included; without braking it would not."""
    from baselines.linear import PAPER_THETA, LinearSnapPolicy, _linear_commands

    scenario = EvalScenario("x", {"disturbances": "links", "max_cycles": 300}, (3000, 3001, 3002))
    paper, _, snap, _ = resolve_policy("feedforward")
    expected = [e["cost"] for e in rollout_scenario(paper, scenario, snap).episodes]
    linear = [e["cost"] for e in rollout_scenario(LinearSnapPolicy(PAPER_THETA), scenario, snap).episodes]
    assert linear == pytest.approx(expected, rel=1e-10)
    own = np.random.default_rng(0).normal(size=(2, 14))
    theta = np.tile(PAPER_THETA, (2, 1))
    r = _linear_commands(theta[:, :5], theta[:, 5:], np.zeros((2, 14)), np.zeros((2, 4)), np.array([True, False]), own)
    assert np.all(r[0] == 0.0)  # linked, at rest relative to everyone: nothing
    np.testing.assert_allclose(r[1, :3], -(PAPER_THETA[2:5, None] * own[1, 3:12].reshape(3, 3)).sum(axis=0))
    assert r[1, 3] == pytest.approx(-PAPER_THETA[7] * own[1, 13])


def test_sac_starts_at_the_tuned_law_through_its_squashing_and_at_its_log_std(tmp_path):
    """SAC's mean is squashed (tanh, then the box): its start is atanh of the scaled action, its
    state-dependent log std starts at the recipe's log_std_init (SB3 reads it only with gSDE), and
    the defaults are the policy's (its search's best trial), teams per update included."""
    import torch
    from stable_baselines3 import SAC

    from baselines.analytic import load_tuned_gains, tuned_gains_path
    from baselines.linear import law_action

    start = law_action(load_tuned_gains(tuned_gains_path("standard")))
    run = tmp_path / "sac"
    args = build_parser().parse_args(
        ["--algo", "sac", "--policy", "linear-snap", "--init", "tuned", "--num-teams", "4", "--episodes", "4"]
        + ["--validate-every", "100", "--run-dir", str(run), "--no-progress"]
    )
    train_episodic(args)
    history = json.loads((run / "evaluations.json").read_text())
    np.testing.assert_allclose(history[0]["action"][0], start, atol=1e-5)
    used = yaml.safe_load((run / "config.yaml").read_text())["hyperparams"]
    assert used == default_hyperparams("sac", "linear-snap") != DEFAULT_HYPERPARAMS["sac"]  # the policy's search
    assert (used["learning_rate"], used["batch_size"]) == (0.028274381464145525, 64)
    probe = build_parser().parse_args(["--algo", "sac", "--policy", "linear-integral"])
    check_arguments(probe)
    assert probe.num_teams == 128 and default_teams("ppo", "linear-integral") == 64
    actor = SAC.load(run / "model.zip", device="cpu").policy.actor
    observation = torch.as_tensor(np.random.default_rng(0).normal(size=(3, actor.observation_space.shape[0])))
    _, log_std, _ = actor.get_action_dist_params(observation.float())
    np.testing.assert_array_equal(log_std.detach().numpy(), used["policy_kwargs"]["log_std_init"])
