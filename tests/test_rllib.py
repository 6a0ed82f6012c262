"""RLlib backend: batched sampling agrees with the SB3 VecEnv; training on a real two-node cluster.

Needs the ``[rllib]`` extra; skipped cleanly where Ray is absent. The cluster is two Ray nodes
on this machine (``ray.cluster_utils.Cluster``: a head and a worker, one CPU each), joined by
address as a user's cluster would be, and shut down even when a test fails.
"""

from __future__ import annotations

import csv
import json
import socket
from pathlib import Path

import numpy as np
import pytest
import yaml

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from baselines.evaluation import report, resolve_policy  # noqa: E402
from baselines.exported import ExportedPolicy  # noqa: E402
from quadform_env.cli import main as cli_main  # noqa: E402
from quadform_env.envs.sb3 import FormationVecEnv  # noqa: E402
from training.rllib.config import build_config  # noqa: E402
from training.rllib.env_runner import FormationEnvRunner  # noqa: E402
from training.rllib.normalizer import SharedObservationNormalizer  # noqa: E402
from training.rllib.policy import RLlibPolicy, register  # noqa: E402
from training.rllib.train import init_ray  # noqa: E402

TINY_MODEL = {"fcnet_hiddens": [16, 16], "vf_share_layers": False, "free_log_std": True, "log_std_init": -0.5}


def tiny_hyperparams(batch: int, normalize: bool = True) -> dict:
    return {
        "normalize": normalize,
        "train_batch_size": batch,
        "minibatch_size": batch // 2,
        "num_epochs": 1,
        "lr": 1e-3,
        "vf_clip_param": float("inf"),
        "model": TINY_MODEL,
    }


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ----------------------------------------------------------------------------- no cluster
def test_rllib_hyperparameters_cover_every_training_id():
    from training.rllib.config import check_hyperparams
    from training.train import load_hyperparams

    for env_id in ("quadform/Formation-v0", "quadform/FormationResidual-v0"):
        hyperparams = load_hyperparams("rllib_ppo", env_id)
        check_hyperparams(hyperparams)
        assert hyperparams["train_batch_size"] % hyperparams["minibatch_size"] == 0
    residual = load_hyperparams("rllib_ppo", "quadform/FormationResidual-v0")["model"]
    assert residual["zero_init_actions"] is True


def test_zero_initialised_residual_policy_is_exactly_the_baseline():
    """zero_init_actions: the first deterministic action is 0, so residual actions start at the law."""
    import gymnasium as gym
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from training.rllib.module import FormationPPOModule

    spec = RLModuleSpec(
        module_class=FormationPPOModule,
        observation_space=gym.spaces.Box(-10.0, 10.0, (78,), np.float32),
        action_space=gym.spaces.Box(-1.0, 1.0, (4,), np.float32),
        model_config={"fcnet_hiddens": [16], "zero_init_actions": True, "log_std_init": -3.0},
    )
    policy = RLlibPolicy(spec.build())
    obs = np.random.default_rng(0).normal(size=(5, 78))
    np.testing.assert_array_equal(policy.predict(obs)[0], np.zeros((5, 4), np.float32))
    stochastic = policy.predict(obs, deterministic=False)[0]
    assert 0 < np.abs(stochastic).max() < 0.3  # std e^-3 ≈ 0.05


def test_a_policy_whose_normaliser_saw_nothing_exports_its_identity_statistics(tmp_path):
    """A run stopped before its first iteration: its normaliser has no statistics and
    normalises x as x / √(1 + ε); the export writes exactly that and acts as the policy does."""
    import gymnasium as gym
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec

    from training.rllib.export import export_policy
    from training.rllib.module import FormationPPOModule

    spec = RLModuleSpec(
        module_class=FormationPPOModule,
        observation_space=gym.spaces.Box(-10.0, 10.0, (78,), np.float32),
        action_space=gym.spaces.Box(-1.0, 1.0, (4,), np.float32),
        model_config={"fcnet_hiddens": [16], "log_std_init": -3.0},
    )
    policy = RLlibPolicy(spec.build(), SharedObservationNormalizer())
    exported = ExportedPolicy.load(export_policy(policy, tmp_path))
    obs = np.random.default_rng(1).normal(0.0, 3.0, size=(5, 78))
    np.testing.assert_allclose(exported.predict(obs)[0], policy.predict(obs)[0], atol=2e-6)
    assert np.abs(policy.predict(obs)[0]).max() > 1e-3  # a non-trivial actor


def test_normalizer_merges_runner_statistics_into_the_pooled_ones():
    rng = np.random.default_rng(0)
    central, runner_a, runner_b = (SharedObservationNormalizer() for _ in range(3))
    a, b = rng.normal(2.0, 3.0, (500, 5)), rng.normal(-1.0, 0.5, (300, 5))
    runner_a.normalize(a)
    runner_b.normalize(b)
    merged = central.merge_states([runner_a.get_state(), runner_b.get_state()])
    pooled = np.concatenate([a, b])
    mean, var, count = central.statistics()
    assert count == 800
    np.testing.assert_allclose(mean, pooled.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(var, pooled.var(axis=0), rtol=1e-12)
    runner_a.set_state(merged)  # the broadcast: every runner now normalises alike
    x = rng.normal(size=(4, 5))
    expected = np.clip((x - pooled.mean(axis=0)) / np.sqrt(pooled.var(axis=0) + 1e-8), -10, 10)
    np.testing.assert_allclose(runner_a.normalize(x, update=False), expected, rtol=1e-6)
    # a second round adds only what was seen since the broadcast
    c = rng.normal(5.0, 1.0, (200, 5))
    runner_a.normalize(c)
    central.merge_states([runner_a.get_state()])
    np.testing.assert_allclose(central.statistics()[0], np.concatenate([pooled, c]).mean(axis=0), rtol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        runner_a.normalize(np.zeros(5))


def _local_runner(envs: int, seed: int, env_options: dict, normalize: bool) -> FormationEnvRunner:
    config = build_config(
        env_options,
        tiny_hyperparams(envs * 6 * 8, normalize),
        num_env_runners=1,
        envs_per_runner=envs,
        num_learners=0,
        seed=seed,
    )
    config.env_runners(num_env_runners=0)  # the runner lives in this process
    return FormationEnvRunner(config=config)


def _team_series(episodes_per_call, team: int, agent: str, what: str) -> np.ndarray:
    chunks = []
    for episodes in episodes_per_call:
        for episode in episodes:
            if episode.custom_data["team"] == team:
                sa = episode.agent_episodes[agent]
                chunks.append(getattr(sa, f"get_{what}")(slice(0, len(sa))))
    return np.concatenate(chunks)


@pytest.mark.parametrize("action_mode", ["snap", "residual", "gains", "setpoint"])
def test_batched_runner_gives_the_sb3_vecenv_rewards_for_the_same_seed(action_mode):
    """Same seed, same actions: the same per-step rewards, observations and episode ends as
    FormationVecEnv, through two sample() calls and the auto-resets of short episodes."""
    options = {"max_cycles": 25, "action_mode": action_mode}
    runner = _local_runner(envs=3, seed=11, env_options=options, normalize=False)
    calls = [runner.sample(num_timesteps=3 * 6 * 40), runner.sample(num_timesteps=3 * 6 * 20)]
    agents = [f"follower_{i}" for i in range(6)]
    steps = 60
    actions = np.stack(
        [np.stack([_team_series(calls, b, a, "actions") for a in agents], axis=1) for b in range(3)], axis=1
    )  # (T, B, N, A)
    rewards = np.stack(
        [np.stack([_team_series(calls, b, a, "rewards") for a in agents], axis=1) for b in range(3)], axis=1
    )
    size = {"snap": 4, "residual": 4, "gains": 6, "setpoint": 10}[action_mode]
    assert actions.shape == (steps, 3, 6, size) and rewards.shape == (steps, 3, 6)
    venv = FormationVecEnv(num_teams=3, seed=runner._seed, **options)  # the runner's seed: config seed + index
    first = venv.reset().reshape(3, 6, -1)
    obs0 = np.stack([calls[0][0].agent_episodes[a].get_observations(0) for a in agents])
    np.testing.assert_array_equal(obs0, first[calls[0][0].custom_data["team"]].astype(np.float32))
    vec_rewards, vec_dones = [], []
    for t in range(steps):
        _, r, done, _ = venv.step(actions[t].reshape(18, size))
        vec_rewards.append(r.reshape(3, 6))
        vec_dones.append(done.reshape(3, 6)[:, 0])
    np.testing.assert_array_equal(rewards, np.array(vec_rewards, dtype=np.float32))
    assert abs(rewards).max() > 0 and np.array(vec_dones).sum() >= 6  # 25-step episodes ended twice per team
    ended = [e for es in calls for e in es if e.is_done]
    assert {e.env_t for e in ended} == {25} and all(e.is_truncated and not e.is_terminated for e in ended)


def test_bad_input_is_one_clear_line(capsys):
    port = free_port()
    assert cli_main(["train", "--backend", "rllib", "--address", f"127.0.0.1:{port}", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"127.0.0.1:{port}: no Ray cluster listens there" in err[0]
    for option in ("--num-env-runners", "--envs-per-runner"):  # refused by the parser, before any work
        with pytest.raises(SystemExit) as stop:
            cli_main(["train", "--backend", "rllib", option, "0"])
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"argument {option}: expected an integer >= 1, got '0'" in err[0]
    assert cli_main(["train", "--num-env-runners", "2"]) == 2
    assert "only apply with --backend rllib" in capsys.readouterr().err
    assert cli_main(["train", "--backend", "rllib", "--address", "nowhere"]) == 2
    assert "--address must be" in capsys.readouterr().err
    assert cli_main(["train", "--backend", "rllib", "--set", "learning_rate=1e-3"]) == 2
    assert "unknown RLlib hyperparameter(s) ['learning_rate']" in capsys.readouterr().err


# --------------------------------------------------------------------------- the cluster
@pytest.fixture(scope="module")
def cluster(request):
    """A head node and a worker node on this machine, one CPU and a small object store each,
    on a loopback address (Ray would turn 127.0.0.1 into this machine's network address)."""
    from ray.cluster_utils import Cluster

    small = {"num_cpus": 1, "object_store_memory": 80 * 1024**2, "node_ip_address": "127.0.0.2"}
    nodes = Cluster(initialize_head=True, head_node_args=small | {"include_dashboard": False})

    def shutdown():
        ray.shutdown()
        nodes.shutdown()

    request.addfinalizer(shutdown)  # runs even when a test or the set-up below fails
    nodes.add_node(**small)
    nodes.wait_for_nodes()
    return nodes


def _train(run_dir, address, timesteps, *extra):
    batch = 2 * 2 * 6 * 10  # 2 runners x 2 teams x 6 followers x 10 steps
    hyperparams = [f"{k}={v!r}" for k, v in tiny_hyperparams(batch).items()]
    argv = ["train", "--backend", "rllib", "--address", address, "--num-env-runners", "2", "--envs-per-runner", "2",
            "--timesteps", str(timesteps), "--seed", "5", "--run-dir", str(run_dir), "--no-progress",
            "--eval-suite", "validation", "--eval-freq", "1000000", "--checkpoint-freq", "240",
            "--env-kwargs", "max_cycles=50", "--set", *hyperparams, *extra]  # fmt: skip
    assert cli_main(argv) == 0


def _rows(run_dir):
    return list(csv.DictReader((run_dir / "progress.csv").open()))


def test_cluster_training_checkpoint_restore_resume(cluster, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # run folders given relative, as users do
    run = Path("run")
    _train(run, cluster.address, 480)
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert len(cluster.list_all_nodes()) == 2
    assert config["env_runner_nodes"] == 2, "the two env runners must run on the two nodes"
    rows = _rows(run)
    assert [int(r["time/iterations"]) for r in rows] == [1, 2]
    assert [int(r["time/total_timesteps"]) for r in rows] == [240, 480]
    assert all(np.isfinite(float(r["train/value_loss"])) for r in rows)
    for name in ("checkpoint", "checkpoints/step_0000000240", "evaluations.json", "learning_curve.png"):
        assert (run / name).exists(), name
    assert config["finished"]["timesteps_done"] == 480

    # scored on the validation suite, the loaded checkpoint is the policy trained last
    register()
    policy, name, options, team = resolve_policy(str(run))
    assert isinstance(policy, RLlibPolicy) and options["action_mode"] == "snap" and not team
    result = report(policy, name, "validation", options)
    history = json.loads((run / "evaluations.json").read_text())
    assert [e["timesteps"] for e in history] == [0, 480]
    assert result["score"] == pytest.approx(history[-1]["score"], rel=1e-12)
    mean, var, count = policy.normalizer.statistics()
    assert count == 480 + 2 * 2 * 6  # every observation of both runners (and each team's first), merged
    assert np.all(var[:3] > 0)  # own positions vary
    # the exported actor (policy_export.npz) acts as the checkpoint does, without Ray
    exported = ExportedPolicy.load(run)
    probe = np.random.default_rng(2).normal(scale=3.0, size=(64, mean.size))
    np.testing.assert_allclose(exported.predict(probe)[0], policy.predict(probe)[0], atol=2e-6)
    assert exported.env_options == policy.env_options and exported.obs_clip == policy.normalizer.clip

    # restore: the same weights and statistics in a new algorithm on the cluster
    init_ray(cluster.address)
    try:
        algo = build_config(
            {"max_cycles": 50}, tiny_hyperparams(240), num_env_runners=2, envs_per_runner=2, num_learners=0, seed=5
        ).build_algo()
        algo.restore_from_path(str((run / "checkpoint").resolve()))
        restored = RLlibPolicy.from_algorithm(algo)
        obs = np.random.default_rng(1).normal(size=(7, policy.normalizer.statistics()[0].size))
        np.testing.assert_array_equal(restored.predict(obs)[0], policy.predict(obs)[0])
        np.testing.assert_array_equal(restored.normalizer.statistics()[0], mean)
        assert algo.training_iteration == 2
        algo.stop()
    finally:
        ray.shutdown()

    # resume from the run: iterations and timesteps continue
    resumed = Path("resumed")
    _train(resumed, cluster.address, 720, "--resume", str(run))
    rows = _rows(resumed)
    assert [int(r["time/iterations"]) for r in rows] == [3]
    assert [int(r["time/total_timesteps"]) for r in rows] == [720]
    assert yaml.safe_load((resumed / "config.yaml").read_text())["resumed_from"] == str(run / "checkpoint")
