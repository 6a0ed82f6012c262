"""``action_period``: one step holds its actions for K control steps, on both engines, in every
adapter and in the scorer."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import quadform_env  # noqa: F401  (registers the gym ids)
from quadform_env import formation_v0
from quadform_env.envs.sb3 import FormationVecEnv
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_scenario, build_task
from quadform_env.task.task import FormationTask

BACKENDS = ("numba", "numpy")
N = 4
DT = 0.05  # the training scenario's control period [s]


def make(backend: str, batch: int = 2, period: int = 1, scenario=None, **options) -> FormationTask:
    scenario = build_scenario(num_followers=N) if scenario is None else scenario
    if period != 1:
        options["action_period"] = period
    task = FormationTask(scenario, batch, backend=backend, **options)
    task.reset(7)
    return task


def small_actions(batch: int, seed: int = 0) -> np.ndarray:
    return 0.3 * np.random.default_rng(seed).uniform(-1.0, 1.0, (batch, N, 4))


def snapshot(task: FormationTask, step) -> dict:
    infos = task.step_infos()
    return {
        "observations": step.observations,
        "rewards": step.rewards,
        "terminated": step.terminated,
        "truncated": step.truncated,
        "commands": step.commands,
        **{f"info:{key}": value for key, value in infos.items()},
    }


def reference_run(backend: str, actions: np.ndarray, steps: int, **options) -> list[dict]:
    """``steps`` control steps of a plain task (K = 1), every step's values recorded."""
    task = make(backend, actions.shape[0], **options)
    return [snapshot(task, task.step(actions)) for _ in range(steps)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_period_one_is_the_plain_task_bitwise(backend):
    plain, held = make(backend), make(backend)
    held_k1 = FormationTask(build_scenario(num_followers=N), 2, backend=backend, action_period=1)
    held_k1.reset(7)
    for t in range(6):
        actions = small_actions(2, seed=t)
        a, b, c = plain.step(actions), held.step(actions), held_k1.step(actions)
        for x, y in ((snapshot(plain, a), snapshot(held, b)), (snapshot(plain, a), snapshot(held_k1, c))):
            assert x.keys() == y.keys()
            for key in x:
                np.testing.assert_array_equal(x[key], y[key], err_msg=key)
    np.testing.assert_array_equal(plain.team.state, held_k1.team.state)


@pytest.mark.parametrize("backend", BACKENDS)
def test_one_call_of_five_equals_five_control_steps(backend):
    actions = small_actions(3)
    reference = reference_run(backend, actions, 5)
    task = make(backend, 3, period=5)
    result = task.step(actions)
    assert not (result.terminated | result.truncated).any()  # no team ends in this batch
    np.testing.assert_array_equal(result.observations, reference[-1]["observations"])
    np.testing.assert_array_equal(result.commands, reference[-1]["commands"])
    summed = sum(r["rewards"] for r in reference)
    np.testing.assert_allclose(result.rewards, summed, rtol=0, atol=1e-12)
    assert np.all(np.abs(result.rewards - reference[-1]["rewards"]) > 1e-9)  # a sum, not the last reward
    np.testing.assert_allclose(task.step_infos()["time_s"], 5 * DT, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(task.team.steps, [5, 5, 5])
    assert task.decision_period == pytest.approx(5 * DT)


def crash_setup(backend: str):
    """Team 0 spins its yaw at full yaw acceleration and breaks a tight Euler-rate limit a few
    control steps in; team 1 hovers (zero snap) and never does."""
    scenario = build_scenario(num_followers=N, limits={"max_rate": 0.12})
    actions = np.zeros((2, N, 4))
    actions[0, :, 3] = 1.0
    return scenario, actions


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_team_that_terminates_mid_hold_returns_its_ending_sub_step(backend):
    scenario, actions = crash_setup(backend)
    period = 6
    reference = reference_run(backend, actions, period, scenario=scenario)
    ended = [bool(r["terminated"][0]) for r in reference]
    k = ended.index(True)  # the sub-step (0-based) at which team 0 terminates
    assert 0 < k < period - 1, ended
    assert not any(bool(r["terminated"][1] or r["truncated"][1]) for r in reference)

    task = make(backend, 2, period=period, scenario=scenario)
    result = task.step(actions)
    values = snapshot(task, result)
    assert result.terminated.tolist() == [True, False] and not result.truncated.any()
    assert values["info:termination"][0] & int(Termination.RATE)
    # team 0: the values of sub-step k; the rewards summed up to k (the penalty counted once)
    for key in ("observations", "commands", "info:slot_error_m", "info:time_s", "info:termination", "info:tilt_rad"):
        np.testing.assert_array_equal(values[key][0], reference[k][key][0], err_msg=key)
    np.testing.assert_allclose(values["info:time_s"][0], (k + 1) * DT, rtol=0, atol=1e-12)
    up_to_k = sum(r["rewards"][0] for r in reference[: k + 1])
    np.testing.assert_allclose(result.rewards[0], up_to_k, rtol=0, atol=1e-12)
    assert np.all(result.rewards[0] < -task.reward_weights.termination)  # the penalty is in
    all_k = sum(r["rewards"][0] for r in reference)  # what a reward that kept accumulating would give
    assert np.all(np.abs(result.rewards[0] - all_k) > 1e-6)
    assert task.team.steps[0] == k + 1  # the team's arrays are put back to sub-step k
    # team 1 went on for all K control steps
    for key in ("observations", "commands", "info:slot_error_m", "info:time_s"):
        np.testing.assert_array_equal(values[key][1], reference[-1][key][1], err_msg=key)
    np.testing.assert_allclose(result.rewards[1], sum(r["rewards"][1] for r in reference), rtol=0, atol=1e-12)
    assert task.team.steps[1] == period


@pytest.mark.parametrize("backend", BACKENDS)
def test_truncation_at_max_cycles_not_a_multiple_of_the_period(backend):
    actions = small_actions(2, seed=3)
    reference = reference_run(backend, actions, 7, max_cycles=7)
    task = make(backend, 2, period=3, max_cycles=7)
    calls = [task.step(actions) for _ in range(3)]  # 3 + 3 + 1 control steps
    assert [c.truncated.tolist() for c in calls] == [[False, False], [False, False], [True, True]]
    assert not any(c.terminated.any() for c in calls)
    last = calls[-1]
    np.testing.assert_array_equal(last.observations, reference[6]["observations"])
    np.testing.assert_allclose(last.rewards, reference[6]["rewards"], rtol=0, atol=1e-12)  # one control step
    np.testing.assert_allclose(calls[1].rewards, sum(r["rewards"] for r in reference[3:6]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(task.step_infos()["time_s"], 7 * DT, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(task.team.steps, [7, 7])
    # a period beyond max_cycles: one decision holds for the whole episode
    whole = make(backend, 2, period=1000, max_cycles=7)
    result = whole.step(actions)
    assert result.truncated.all()
    np.testing.assert_array_equal(result.observations, reference[6]["observations"])
    np.testing.assert_allclose(result.rewards, sum(r["rewards"] for r in reference), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(whole.team.steps, [7, 7])


@pytest.mark.parametrize("value", [0, -2])
def test_bad_periods_raise_value_error_naming_the_option(value):
    with pytest.raises(ValueError, match="action_period"):
        build_task(action_period=value)
    with pytest.raises(ValueError, match="action_period"):
        FormationVecEnv(num_teams=1, action_period=value)


@pytest.mark.parametrize("value", [2.0, 1.5, True, "3", None])
def test_non_integer_periods_raise_type_error_naming_the_option(value):
    with pytest.raises(TypeError, match="action_period"):
        build_task(action_period=value)
    with pytest.raises(TypeError, match="action_period"):
        gymnasium.make("quadform/Formation-v0", action_period=value)


def test_gymnasium_vector_env_steps_in_decisions():
    envs = gymnasium.make_vec("quadform/Formation-v0", num_envs=2, action_period=3, max_cycles=7)
    envs.reset(seed=1)
    actions = np.zeros(envs.action_space.shape, dtype=np.float32)
    times, truncations = [], []
    for _ in range(3):
        _, _, terminated, truncated, infos = envs.step(actions)
        times.append(infos["time_s"].tolist())
        truncations.append(truncated.tolist())
        assert not terminated.any()
    np.testing.assert_allclose(times, [[3 * DT] * 2, [6 * DT] * 2, [7 * DT] * 2], rtol=0, atol=1e-12)
    assert truncations == [[False, False], [False, False], [True, True]]
    _, rewards, _, truncated, infos = envs.step(actions)  # NEXT_STEP autoreset: the new episode's start
    np.testing.assert_array_equal(infos["time_s"], [0.0, 0.0])
    np.testing.assert_array_equal(rewards, [0.0, 0.0])
    envs.close()


def test_sb3_vec_env_steps_in_decisions():
    venv = FormationVecEnv(num_teams=2, seed=0, action_period=3, max_cycles=7)
    plain = FormationVecEnv(num_teams=2, seed=0, max_cycles=7)
    venv.reset(), plain.reset()
    actions = np.zeros((venv.num_envs, 4), dtype=np.float32)
    for call, time in enumerate((3 * DT, 6 * DT)):
        _, rewards, dones, _ = venv.step(actions)
        assert not dones.any(), call
        np.testing.assert_allclose(venv.task.step_infos()["time_s"], time, rtol=0, atol=1e-12)
        summed = sum(plain.step(actions)[1].astype(np.float64) for _ in range(3))  # float32 each
        np.testing.assert_allclose(rewards, summed, rtol=1e-6)
    _, _, dones, infos = venv.step(actions)  # the 7th control step truncates; the teams are reset
    assert dones.all()
    assert all(info["TimeLimit.truncated"] for info in infos)
    np.testing.assert_array_equal(venv.task.step_infos()["time_s"], [0.0, 0.0])


def test_pettingzoo_and_gym_team_env_step_in_decisions():
    env = formation_v0.parallel_env(num_followers=N, action_period=4, max_cycles=10)
    env.reset(seed=2)
    actions = {agent: np.zeros(4, dtype=np.float32) for agent in env.agents}
    times = [next(iter(env.step(actions)[4].values()))["time_s"] for _ in range(3)]
    np.testing.assert_allclose(times, [4 * DT, 8 * DT, 10 * DT], rtol=0, atol=1e-12)
    assert env.agents == []  # truncated at the 10th control step, in the third decision
    team_env = gymnasium.make("quadform/Formation-v0", num_followers=N, action_period=4)
    team_env.reset(seed=2)
    info = team_env.step(np.zeros(team_env.action_space.shape, dtype=np.float32))[4]
    assert info["time_s"] == pytest.approx(4 * DT, abs=1e-12)
    assert team_env.unwrapped.metadata["render_fps"] == 5  # one frame per decision of 0.2 s


def test_torchrl_env_steps_in_decisions():
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from quadform_env.envs.torchrl import GROUP, FormationTorchRLEnv

    env = FormationTorchRLEnv(num_teams=2, seed=0, num_followers=N, action_period=3, max_cycles=7)
    plain = FormationTorchRLEnv(num_teams=2, seed=0, num_followers=N, max_cycles=7)
    zero = lambda td: td.set((GROUP, "action"), torch.zeros(2, N, 4))  # noqa: E731
    held = env.rollout(5, policy=zero, break_when_any_done=False)
    steps = plain.rollout(7, policy=zero, break_when_any_done=False)
    truncated = held["next", "truncated"][:, :3, 0].tolist()
    assert truncated == [[False, False, True], [False, False, True]]  # 3 + 3 + 1 control steps
    rewards = steps["next", GROUP, "reward"].double()
    summed = torch.stack([rewards[:, 0:3].sum(1), rewards[:, 3:6].sum(1), rewards[:, 6]], dim=1)
    np.testing.assert_allclose(held["next", GROUP, "reward"][:, :3].double(), summed, rtol=1e-6)


# ---------------------------------------------------------------------------------- the scorer
class CountingPolicy:
    """The consensus law in snap mode (its action depends on the observation, so holding it
    changes the trajectory), counting its decisions."""

    def __init__(self, task):
        from baselines.consensus import ConsensusPolicy

        self.law = ConsensusPolicy.for_task(task)
        self.calls = 0

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        return self.law.predict(obs, state, episode_start, deterministic)


SCORER_OPTIONS = {"num_followers": N, "max_cycles": 20}
SEEDS = (11, 12)


def test_scorer_holds_decisions_and_records_every_control_step():
    from baselines.rollout import record_rollout, rollout_scenario
    from baselines.suites import EvalScenario

    scenario = EvalScenario("held", dict(SCORER_OPTIONS), SEEDS)
    policy = CountingPolicy(build_task(**SCORER_OPTIONS))
    record = record_rollout(policy, scenario, {"action_period": 4})
    assert record.decisions == policy.calls == 5
    assert record.slot_distance.shape == record.rewards.shape == record.effort.shape == (20, 2, N)
    np.testing.assert_array_equal(record.lengths, [20, 20])
    assert np.all(record.slot_distance > 0) and np.all(record.rewards < 0)  # every control step recorded
    # the slot errors change within each hold (recorded per control step, not once per decision)
    assert np.all(np.abs(np.diff(record.slot_distance[:4], axis=0)) > 0)
    np.testing.assert_allclose(record.times, np.arange(1, 21) * DT)

    # the same episodes through the task's own hold: the same returns and final errors
    task = build_task(batch_size=2, action_period=4, **SCORER_OPTIONS)
    for team, seed in enumerate(SEEDS):
        task.reset([seed], teams=[team])
    law, obs, returns = CountingPolicy(task), task.observations(), np.zeros((2, N))
    for _ in range(5):
        actions, _ = law.predict(obs.reshape(2 * N, -1))
        result = task.step(np.asarray(actions).reshape(2, N, 4))
        returns += result.rewards
        obs = result.observations
    assert result.truncated.all()
    episodes = rollout_scenario(CountingPolicy(task), scenario, {"action_period": 4}).episodes
    np.testing.assert_allclose([e["mean_return"] for e in episodes], returns.sum(axis=1) / N, rtol=1e-12)
    np.testing.assert_allclose([e["final_error_m"] for e in episodes], task.team.quantities.slot_distance.max(axis=1))
    assert all(e["steps"] == 20 for e in episodes)
    held_cost = sum(e["cost"] for e in episodes)
    every_step = sum(e["cost"] for e in rollout_scenario(CountingPolicy(task), scenario, {}).episodes)
    assert abs(held_cost - every_step) > 1e-6 * every_step  # holding the law changes its score


def test_scorer_at_period_one_gives_the_same_numbers():
    from baselines.rollout import rollout_scenario
    from baselines.suites import EvalScenario

    scenario = EvalScenario("plain", dict(SCORER_OPTIONS), SEEDS)
    task = build_task(**SCORER_OPTIONS)
    default = rollout_scenario(CountingPolicy(task), scenario, {}).episodes
    explicit = rollout_scenario(CountingPolicy(task), scenario, {"action_period": 1}).episodes
    assert default == explicit
    # the scorer's loop before action_period: one predict and one task.step per control step
    batch = build_task(batch_size=2, **SCORER_OPTIONS)
    for team, seed in enumerate(SEEDS):
        batch.reset([seed], teams=[team])
    law, obs, rewards, slot = CountingPolicy(batch), batch.observations(), [], []
    for _ in range(20):
        actions, _ = law.predict(obs.reshape(2 * N, -1))
        result = batch.step(np.asarray(actions, dtype=np.float64).reshape(2, N, 4))
        rewards.append(result.rewards)
        slot.append(batch.team.quantities.slot_distance.copy())
        obs = result.observations
    returns = np.sum(rewards, axis=0).mean(axis=1)
    rmse = np.sqrt(np.mean(np.square(slot), axis=(0, 2)))
    assert [e["mean_return"] for e in default] == returns.tolist()
    assert [e["formation_rmse_m"] for e in default] == rmse.tolist()


def test_reference_law_decides_every_control_step(monkeypatch):
    from baselines import scoring

    seen = []
    monkeypatch.setattr(scoring, "evaluate", lambda policy, suite, options: seen.append(options) or {})
    cache = scoring.ReferenceCache()
    cache.get("quick", {"action_period": 4, "num_followers": N})
    cache.get("quick", {"num_followers": N})  # the same reference: computed once
    assert seen == [{"num_followers": N}]


def test_integral_policy_certifies_and_integrates_at_the_decision_period():
    from baselines.analytic import IntegralPolicy
    from quadform_env.control.gains import NotHurwitzError

    policy = IntegralPolicy()
    policy.bind(build_task(num_followers=N))
    assert policy.dt == DT
    # held for 4 control steps the law acts every 0.2 s, where its default gains are not stable
    with pytest.raises(NotHurwitzError, match=r"dt = 0\.2 s"):
        policy.bind(build_task(num_followers=N, action_period=4))


def test_a_recorded_episode_counts_decisions_and_flies_the_team_clock(tmp_path):
    """``record_episode`` with K = 3 and max_cycles = 10: four env steps (3 + 3 + 3 + 1 control
    steps), truncated, and the team's 10 control periods of flight; K = 1 takes 10 steps."""
    pytest.importorskip("PIL")  # GIFs go through Pillow
    from baselines.simple import ZeroPolicy
    from quadform_env.envs.video import record_episode

    for period, steps in ((3, 4), (1, 10)):
        env = formation_v0.parallel_env(max_cycles=10, action_period=period)
        out = record_episode(env, ZeroPolicy(), tmp_path / f"k{period}.gif", seed=0)
        dt = env.task.scenario.control_period
        assert out["steps"] == steps and out["end"] == "truncated"
        assert out["seconds"] == pytest.approx(10 * dt, abs=1e-12)


def test_quadform_eval_scores_a_built_in_law_deciding_every_k_steps(tmp_path, capsys):
    """``quadform eval --action-period 2``: the paper's law held for two control steps scores
    against the same law deciding every step (the reference), so below 1, and the report's
    command says how it was made; K = 0 is refused by the parser."""
    import json

    from quadform_env import cli

    out = tmp_path / "held.json"
    argv = ["eval", "--policy", "feedforward", "--suite", "quick", "--action-period", "2", "--out", str(out)]
    assert cli.main([*argv, "--no-progress"]) == 0
    report = json.loads(out.read_text())
    assert 0.0 < report["score"] < 0.999
    assert "--action-period 2" in report["command"]
    with pytest.raises(SystemExit):
        cli.main(["eval", "--policy", "feedforward", "--action-period", "0"])
    assert "expected an integer >= 1" in capsys.readouterr().err
