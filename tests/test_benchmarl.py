"""BenchMARL on the formation task: the shipped tasks, and a MAPPO and an IPPO smoke run."""

import math

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("benchmarl")

from benchmarl.algorithms import IppoConfig, MappoConfig  # noqa: E402
from benchmarl.experiment import Callback, Experiment, ExperimentConfig  # noqa: E402
from benchmarl.models.mlp import MlpConfig  # noqa: E402

from quadform_env.envs.benchmarl import QuadformTask  # noqa: E402
from quadform_env.envs.torchrl import GROUP  # noqa: E402


class Record(Callback):
    def __init__(self):
        super().__init__()
        self.batches, self.losses, self.evaluations = [], [], []

    def on_batch_collected(self, batch):
        self.batches.append(batch.clone())

    def on_train_end(self, training_td, group):
        self.losses.append(training_td.clone())

    def on_evaluation_end(self, rollouts):
        self.evaluations.append([r.clone() for r in rollouts])


def _config(tmp_path, frames, evaluation):
    config = ExperimentConfig.get_from_yaml()
    config.max_n_frames = frames  # frames are team-steps
    config.on_policy_collected_frames_per_batch = 200
    config.on_policy_n_envs_per_worker = 4  # teams in the one batched env
    config.on_policy_n_minibatch_iters = 2
    config.on_policy_minibatch_size = 100
    config.evaluation = evaluation
    config.evaluation_interval = 200
    config.evaluation_episodes = 2
    config.loggers = ["csv"]
    config.render = False
    config.checkpoint_at_end = False
    config.save_folder = str(tmp_path)
    return config


def _policy_parameters(experiment):
    return torch.cat([p.detach().flatten().clone() for p in experiment.policy.parameters()])


def test_tasks_build_their_envs_from_preset_and_config(tmp_path):
    task = QuadformTask.FORMATION_RESIDUAL.get_task({"num_followers": 3, "max_cycles": 20})
    env = task.get_env_fun(num_envs=5, continuous_actions=True, seed=0, device="cpu")()
    assert env.batch_size == torch.Size([5]) and env.num_followers == 3 and env.task.action_mode == "residual"
    assert task.max_steps(env) == 20 and task.group_map(env) == {GROUP: ["follower_0", "follower_1", "follower_2"]}
    assert task.observation_spec(env)[GROUP, "observation"].shape == (3, env.task.layout.size)
    assert task.action_spec(env)[GROUP, "action"].shape == (3, 4)
    assert task.state_spec(env)["state"].shape == (env.task.state_size,)
    assert set(task.info_spec(env)[GROUP, "info"].keys()) >= {"slot_error_m"}
    assert QuadformTask.PAPER.get_task().get_env_fun(1, True, 0, "cpu")().max_cycles == 10_000
    with pytest.raises(ValueError, match="continuous actions only"):
        task.get_env_fun(num_envs=1, continuous_actions=False, seed=0, device="cpu")
    with pytest.raises(TypeError, match="unknown option"):
        QuadformTask.FORMATION.get_task({"bogus": 1}).get_env_fun(1, True, 0, "cpu")()
    path = tmp_path / "task.yaml"
    path.write_text("num_followers: 2\nmax_cycles: 7\n")
    assert QuadformTask.FORMATION.get_from_yaml(str(path)).config == {"num_followers": 2, "max_cycles": 7}
    assert QuadformTask.FORMATION.get_from_yaml().config == {}


def test_mappo_smoke_run_collects_trains_and_evaluates(tmp_path):
    record = Record()
    task = QuadformTask.FORMATION.get_task({"max_cycles": 25})
    experiment = Experiment(
        task=task,
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=_config(tmp_path, frames=400, evaluation=True),
        callbacks=[record],
    )
    before = _policy_parameters(experiment)
    experiment.run()
    assert experiment.total_frames == 400 and experiment.n_iters_performed == 2
    batch = record.batches[0]
    assert batch.batch_size == torch.Size([4, 50])
    rewards = batch["next", GROUP, "reward"]
    assert rewards.shape == (4, 50, 6, 1) and torch.isfinite(rewards).all() and (rewards < 0).all()
    ends = batch["next", "done"][..., 0].sum(dim=1)
    assert (ends >= 2).all()  # 50 steps with a 25-cycle horizon end every team's episode at least twice
    assert (batch["next", "truncated"] | batch["next", "terminated"]).eq(batch["next", "done"]).all()
    for losses in record.losses:
        assert torch.isfinite(losses["loss_objective"]).all() and torch.isfinite(losses["loss_critic"]).all()
    assert not torch.equal(before, _policy_parameters(experiment))  # the policy was trained
    assert record.evaluations and len(record.evaluations[0]) == 2
    assert all(r.batch_size[0] <= 25 for r in record.evaluations[0])
    scalars = next(tmp_path.glob("*/*/scalars"))
    slot_error = float((scalars / "collection_followers_info_slot_error_m.csv").read_text().split()[-1].split(",")[-1])
    assert math.isfinite(slot_error) and slot_error > 0


def test_ippo_smoke_run(tmp_path):
    record = Record()
    experiment = Experiment(
        task=QuadformTask.FORMATION.get_task({"num_followers": 3, "topology": "path", "max_cycles": 25}),
        algorithm_config=IppoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=1,
        config=_config(tmp_path, frames=200, evaluation=False),
        callbacks=[record],
    )
    experiment.run()
    assert experiment.n_iters_performed == 1
    assert record.batches[0]["next", GROUP, "reward"].shape == (4, 50, 3, 1)
    assert torch.isfinite(record.losses[0]["loss_objective"]).all()


def test_the_exported_actor_is_benchmarls_deterministic_action(tmp_path):
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from training.marl import exported_actor

    experiment = Experiment(
        task=QuadformTask.FORMATION_RESIDUAL.get_task({"max_cycles": 25}),
        algorithm_config=MappoConfig.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=_config(tmp_path, frames=200, evaluation=False),
    )
    experiment.run()  # one iteration: trained weights, not the initial ones
    actor = experiment.group_policies[GROUP]
    obs = torch.randn(5, 6, 78, generator=torch.Generator().manual_seed(0)) * 2.0
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = actor(TensorDict({(GROUP, "observation"): obs}, batch_size=[5]))
    expected = out[GROUP, "action"].numpy().reshape(-1, 4)
    exported = exported_actor(actor, 4, {"action_mode": "residual"})
    actions = exported.predict(obs.numpy().reshape(-1, 78))[0]
    assert abs(expected).max() > 0.05  # not a trivially small action
    assert actions == pytest.approx(expected, abs=2e-6)
    assert exported.output == "tanh" and [w.shape for w in exported.weights] == [(256, 78), (256, 256), (8, 256)]


def test_training_marl_stops_at_its_budget_and_its_run_folder_is_scored_without_benchmarl(tmp_path):
    import csv
    import json

    import numpy as np
    import yaml

    from baselines.evaluation import report, resolve_policy
    from baselines.exported import ExportedPolicy
    from training.marl import main

    run = tmp_path / "mappo"
    argv = ["--algo", "ippo", "--env", "quadform/FormationResidual-v0", "--env-kwargs", "residual_scale=0.1"]
    argv += ["--max-minutes", "0.05", "--validate-every", "100", "--run-dir", str(run), "--no-progress"]
    argv += ["--set", "experiment.on_policy_collected_frames_per_batch=256", "experiment.on_policy_n_minibatch_iters=1"]
    assert main(argv) == 0
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["algo"] == "ippo" and config["backend"] == "benchmarl" and config["finished"]["stopped_by_budget"]
    rows = list(csv.DictReader((run / "progress.csv").open()))
    assert len(rows) == config["finished"]["iterations"] >= 1
    assert int(rows[-1]["time/total_timesteps"]) == config["finished"]["timesteps_done"] == 256 * 6 * len(rows)
    assert float(rows[-1]["time/wall_seconds"]) >= 3.0  # 0.05 min
    history = json.loads((run / "evaluations.json").read_text())
    assert len(history) == 1 and history[0]["timesteps"] == config["finished"]["timesteps_done"]  # at the budget
    policy, name, options, _ = resolve_policy(str(run))
    assert isinstance(policy, ExportedPolicy) and options["action_mode"] == "residual"
    assert options["residual_scale"] == 0.1
    assert report(policy, name, "validation", options)["score"] == pytest.approx(history[0]["score"], rel=1e-12)
    assert np.all(np.isfinite(policy.weights[0]))
    assert main(["--algo", "qmix", "--run-dir", str(tmp_path / "x")]) == 2
    assert main(["--set", "critic.lr=1", "--run-dir", str(tmp_path / "x")]) == 2
    assert main(["--set", "experiment.bogus=1", "--run-dir", str(tmp_path / "y")]) == 2


def test_a_recipe_search_trial_trains_ippo_with_the_recipe_as_its_file_has_it(tmp_path):
    """One IPPO trial of ``training.search --recipe-trial``: its run folder trained with exactly
    benchmarl.yml's recipe and ρ = 0.1, and the trial's value is the run's final validation."""
    import json

    import yaml

    from training.marl import load_recipe
    from training.search import main as search

    out = tmp_path / "search"
    argv = ["--algo", "ippo", "--recipe-trial", "--trials", "1", "--jobs", "1", "--minutes", "0.02", "--out", str(out)]
    assert search(argv) == 0
    (trial,) = json.loads((out / "search.json").read_text())["trials"]
    config = yaml.safe_load((tmp_path / "search" / "trials" / "t000" / "config.yaml").read_text())
    history = json.loads((tmp_path / "search" / "trials" / "t000" / "evaluations.json").read_text())
    assert trial["recipe"] and config["algo"] == "ippo" and config["seed"] == 500
    assert config["hyperparams"] == load_recipe("quadform/FormationRobustResidual-v0", algo="ippo")
    assert config["env_kwargs"]["residual_scale"] == 0.1 and trial["value"] == history[-1]["score"]
    assert math.isfinite(trial["value"]) and (tmp_path / "search" / "trials" / "t000" / "policy_export.npz").is_file()


def test_a_zero_initialised_actor_starts_at_the_law_with_its_initial_scale(tmp_path):
    """model.zero_init_actions: the actor's deterministic action is exactly zero (the law, in the
    setpoint mode) for any observation, its TanhNormal's scale the scale mapping's value, and the
    collector explores around zero with that scale (it acts with the zeroed parameters)."""
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from training.marl import exported_actor, zero_actor_output

    record = Record()
    algorithm = MappoConfig.get_from_yaml()
    algorithm.scale_mapping = "biased_softplus_0.05"
    experiment = Experiment(
        task=QuadformTask.FORMATION.get_task({"max_cycles": 25, "action_mode": "setpoint"}),
        algorithm_config=algorithm,
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=_config(tmp_path, frames=200, evaluation=False),
        callbacks=[record],
    )
    actor = experiment.group_policies[GROUP]
    obs = torch.randn(5, 6, 78, generator=torch.Generator().manual_seed(0)) * 2.0
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        before = actor(TensorDict({(GROUP, "observation"): obs}, batch_size=[5]))[GROUP, "action"]
    assert before.abs().max() > 0.01  # BenchMARL's own start: a random action
    zero_actor_output(actor)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        out = actor(TensorDict({(GROUP, "observation"): obs}, batch_size=[5]))
    assert out[GROUP, "action"].abs().max() == 0.0
    assert out[GROUP, "scale"] == pytest.approx(torch.full((5, 6, 10), 0.05), abs=1e-6)
    assert exported_actor(actor, 10, {"action_mode": "setpoint"}).predict(obs.numpy().reshape(-1, 78))[0].max() == 0
    experiment.run()  # one iteration: the collected actions explore around zero at scale 0.05
    actions = record.batches[0][GROUP, "action"]
    assert abs(float(actions.mean())) < 0.01 and 0.04 < float(actions.std()) < 0.06
