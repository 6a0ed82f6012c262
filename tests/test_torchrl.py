"""The native batched TorchRL env: specs, agreement with the task, partial resets, seeding."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.envs.utils import check_env_specs  # noqa: E402

from quadform_env.envs.spaces import observation_bounds  # noqa: E402
from quadform_env.envs.torchrl import GROUP, INFO_KEYS, FormationTorchRLEnv  # noqa: E402
from quadform_env.task.config import build_task  # noqa: E402


def _constant_policy(td):
    td.set((GROUP, "action"), torch.full(td.batch_size + (td.get((GROUP, "observation")).shape[-2], 4), 0.3))
    return td


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"action_mode": "residual"},
        {"action_mode": "gains"},
        {"action_mode": "setpoint"},
        {"scenario": "paper"},
        {"num_followers": 3, "topology": "path", "infos": False},
    ],
)
def test_check_env_specs(options):
    env = FormationTorchRLEnv(num_teams=3, seed=0, **options)
    assert env.task.action_size == {"gains": 6, "setpoint": 10}.get(options.get("action_mode"), 4)
    check_env_specs(env)
    assert env.batch_size == torch.Size([3])
    assert env.group_map == {GROUP: [f"follower_{i}" for i in range(env.num_followers)]}
    observation = env.observation_spec[GROUP, "observation"]
    assert observation.shape == (3, env.num_followers, env.task.layout.size) and observation.dtype == torch.float32
    low, high = observation_bounds(env.task)
    assert torch.equal(observation.space.low[0, 0], torch.as_tensor(low, dtype=torch.float32))
    assert torch.equal(observation.space.high[0, 0], torch.as_tensor(high, dtype=torch.float32))
    action = env.action_spec[GROUP, "action"]
    assert (
        action.shape == (3, env.num_followers, env.task.action_size)
        and (action.space.low == -1).all()
        and (action.space.high == 1).all()
    )
    assert env.reward_spec[GROUP, "reward"].shape == (3, env.num_followers, 1)
    assert set(env.done_keys) == {"done", "terminated", "truncated"}
    assert ((GROUP, "info", "slot_error_m") in env.observation_spec.keys(True)) == options.get("infos", True)


def test_steps_match_the_task_stepped_directly():
    """The same seed and actions give the task's float64 results, rounded to float32."""
    env = FormationTorchRLEnv(num_teams=4, seed=7)
    task = build_task(batch_size=4)
    expected = task.reset(7)
    td = env.reset()
    assert np.array_equal(td[GROUP, "observation"].numpy(), expected.astype(np.float32))
    actions = np.random.default_rng(3).uniform(-0.3, 0.3, (5, 4, 6, 4)).astype(np.float32)
    for a in actions:
        td[GROUP, "action"] = torch.from_numpy(a)
        out = env.step(td)["next"]
        result = task.step(a)
        assert np.array_equal(out[GROUP, "observation"].numpy(), result.observations.astype(np.float32))
        assert np.array_equal(out[GROUP, "reward"].numpy()[..., 0], result.rewards.astype(np.float32))
        slot = task.step_infos()["slot_error_m"].astype(np.float32)
        assert np.array_equal(out[GROUP, "info", "slot_error_m"].numpy()[..., 0], slot)
        assert np.array_equal(out["state"].numpy(), task.global_state().astype(np.float32))
        td = out.clone()


def test_truncation_and_autoreset_of_only_the_finished_teams():
    """Teams truncate at max_cycles; a rollout that goes on resets only the teams that finished
    (here all together), a partial ``_reset`` resets only the masked teams."""
    env = FormationTorchRLEnv(num_teams=3, seed=0, max_cycles=4)
    data = env.rollout(6, policy=_constant_policy, break_when_any_done=False)
    truncated = data["next", "truncated"][..., 0]
    assert truncated[:, 3].all() and not truncated[:, :3].any() and not truncated[:, 4:].any()
    assert not data["next", "terminated"].any()
    assert torch.equal(data["next", "done"], data["next", "truncated"])
    assert (data["next", GROUP, "reward"] < 0).all()
    # step 4 starts a new episode: its observation has no last command and differs from the terminal one
    own_command = slice(14, 18)
    assert (data[GROUP, "observation"][:, 3, :, own_command] == 0.3).all()
    assert (data[GROUP, "observation"][:, 4, :, own_command] == 0).all()
    assert not torch.equal(data[GROUP, "observation"][:, 4], data["next", GROUP, "observation"][:, 3])

    td = env.reset()
    for _ in range(2):
        td[GROUP, "action"] = torch.full((3, env.num_followers, 4), 0.5)
        td = env.step(td)["next"]
    before = td[GROUP, "observation"].clone()
    td.set("_reset", torch.tensor([[False], [True], [False]]))
    after = env.reset(td)
    assert torch.equal(after[GROUP, "observation"][[0, 2]], before[[0, 2]])
    assert not torch.equal(after[GROUP, "observation"][1], before[1])
    assert (after[GROUP, "observation"][1, :, own_command] == 0).all()
    assert (before[[0, 2]][..., own_command] != 0).any()
    assert env.task.team.steps.tolist() == [2, 0, 2]


def test_a_partial_reset_writes_into_the_last_observations_and_equals_a_full_refresh():
    """A partial ``_reset`` hands the task the observations of the last step (``out``), so the
    engine refreshes only the teams reset (40 teams: two pieces, one reset in each); what
    it returns, and every later step, equals to the bit a twin whose task resets the same teams
    and recomputes the whole batch."""
    env = FormationTorchRLEnv(num_teams=40, seed=5, disturbances="robust")
    twin = FormationTorchRLEnv(num_teams=40, seed=5, disturbances="robust")
    calls = []
    reset = env.task.team.reset
    env.task.team.reset = lambda *args, **kwargs: calls.append(kwargs) or reset(*args, **kwargs)
    actions = torch.from_numpy(np.random.default_rng(2).uniform(-0.5, 0.5, (6, 40, env.num_followers, 4)))
    td, td_twin = env.reset(), twin.reset()
    for k, a in enumerate(actions.float()):
        if k == 3:
            mask = torch.zeros((40, 1), dtype=torch.bool)
            mask[[1, 38]] = True
            td.set("_reset", mask)
            td = env.reset(td)
            expected = twin.task.reset(teams=mask[:, 0].numpy())
            assert np.array_equal(td[GROUP, "observation"].numpy(), expected.astype(np.float32))
            assert calls[-1].get("others_current") is True
            td_twin = twin._output(expected, None, {k: td[k] for k in ("done", "terminated", "truncated")})
        td[GROUP, "action"], td_twin[GROUP, "action"] = a, a
        td, td_twin = env.step(td)["next"], twin.step(td_twin)["next"]
        assert torch.equal(td[GROUP, "observation"], td_twin[GROUP, "observation"]), k
        assert torch.equal(td[GROUP, "reward"], td_twin[GROUP, "reward"]), k


def test_termination_is_flagged_with_its_reason_bits():
    env = FormationTorchRLEnv(num_teams=2, seed=0, yaw_accel_limit=50.0)

    def spin(td):
        action = torch.zeros(2, env.num_followers, 4)
        action[..., 3] = 1.0
        td.set((GROUP, "action"), action)
        return td

    data = env.rollout(10, policy=spin)  # stops at the first done
    last = data[:, -1]
    assert last["next", "terminated"].all() and not last["next", "truncated"].any()
    from quadform_env.sim.team import Termination

    assert (last["next", "termination"] & int(Termination.RATE) != 0).all()
    assert (last["next", GROUP, "reward"] < -40).all()  # the termination penalty w_T = 50


def test_seeding_reproduces_rollouts_and_bad_actions_raise():
    def initial(seed=None, set_seed=None):
        env = FormationTorchRLEnv(num_teams=2, seed=seed)
        if set_seed is not None:
            env.set_seed(set_seed)
        return env.reset()[GROUP, "observation"]

    assert torch.equal(initial(seed=5), initial(seed=5))
    assert torch.equal(initial(set_seed=11), initial(set_seed=11))
    assert not torch.equal(initial(seed=5), initial(seed=6))

    env = FormationTorchRLEnv(num_teams=2, seed=0)
    td = env.reset()
    td[GROUP, "action"] = torch.full((2, 6, 4), float("nan"))
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(td)
    with pytest.raises(ValueError, match="num_teams"):
        FormationTorchRLEnv(num_teams=0)
    with pytest.raises(TypeError, match="unknown option"):
        FormationTorchRLEnv(num_teams=1, bogus=3)
    assert INFO_KEYS[0] == "slot_error_m"


def test_the_route_benchmark_runs_both_routes(capsys, tmp_path):
    """The benchmark script itself (timings are its output, not asserted here): TorchRL's own
    PettingZoo wrapper takes the env as it is (numbers-only infos, float32 observations, the
    termination code as a number leaf); float64 observations need DoubleToFloat."""
    from quadform_env.benchmarks import torchrl_route

    out = tmp_path / "route.json"
    argv = ["--teams", "1", "2", "--wrapper-teams", "1", "--min-time", "0.01", "--out", str(out)]
    assert torchrl_route.main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("command: python -m quadform_env.benchmarks.torchrl_route --teams 1 2")
    routes = [line.split()[0] for line in lines[3:9]]
    assert routes == ["task", "native", "task", "native", "wrapper", "wrapper+float64"]
    data = json.loads(out.read_text())  # what the guide's generated table reads
    assert data["command"] == lines[0].removeprefix("command: ") and data["machine"] and data["date"]
    assert [(r["route"], r["teams"]) for r in data["rows"]] == [
        ("task", 1), ("native", 1), ("task", 2), ("native", 2), ("wrapper", 1), ("wrapper+float64", 1)
    ]  # fmt: skip
    assert all(r["env_steps_per_s"] > 0 for r in data["rows"]) and data["followers"] == 6
    with pytest.raises(SystemExit):
        torchrl_route.main(["--out", str(tmp_path / "route.txt")])
    _, env = torchrl_route.wrapper(1, float64=False)
    td = env.rollout(2)
    group = env.action_keys[0][0]
    assert td[group, "observation"].dtype == torch.float32 and td[group, "observation"].shape == (2, 6, 78)
    assert (
        td["next", group, "info", "termination"].shape == (2, 6) and not td["next", group, "info", "termination"].any()
    )
    _, env = torchrl_route.wrapper(1, float64=True)
    assert env.rollout(2)[group, "observation"].dtype == torch.float32
