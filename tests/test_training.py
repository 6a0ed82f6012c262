"""Training: a short PPO run improves its return; the run folder is complete and loadable."""

import json

import numpy as np
import yaml

from baselines.evaluation import report, resolve_policy
from training.train import build_parser, load_hyperparams, parse_assignments, train


def test_hyperparameter_files_cover_every_registered_id():
    import quadform_env

    for algo in ("ppo", "sac"):
        for env_id in ("quadform/Formation-v0", "quadform/FormationResidual-v0"):
            assert "policy" in load_hyperparams(algo, env_id)
    assert parse_assignments(["a=1", "b=[2, 3]", "c=tanh"]) == {"a": 1, "b": [2, 3], "c": "tanh"}
    assert quadform_env.registration.GYMNASIUM_IDS


def test_short_ppo_run_improves_its_return(tmp_path):
    """One follower, 5 s episodes, a wide initial policy (std 1) and a reward of control
    effort only: PPO must learn to command less, so the training return rises clearly. (With
    the slot-error terms a run this short does not improve: see the README's results.)"""
    run = tmp_path / "run"
    options = ["num_followers=1", "topology='ring'", "formation='line'", "max_cycles=100",
               "reward_weights={'position': 0.0, 'velocity': 0.0, 'yaw': 0.0, 'effort': 1.0}"]  # fmt: skip
    hyperparams = ["num_teams=16", "n_steps=128", "batch_size=1024", "n_epochs=10", "learning_rate=1e-3",
                   "policy_kwargs={'net_arch': [64, 64], 'log_std_init': 0.0}"]  # fmt: skip
    args = build_parser().parse_args(
        ["--algo", "ppo", "--timesteps", "80000", "--seed", "3", "--run-dir", str(run), "--no-progress",
         "--eval-freq", "1000000000", "--eval-suite", "quick", "--env-kwargs", *options, "--set", *hyperparams]
    )  # fmt: skip
    train(args)
    import csv

    rows = [r for r in csv.DictReader((run / "progress.csv").open()) if r.get("rollout/ep_rew_mean")]
    returns = [float(r["rollout/ep_rew_mean"]) for r in rows]
    assert len(returns) >= 5
    early, late = np.mean(returns[:2]), np.mean(returns[-2:])
    assert late > early + 0.2 * abs(early), (early, late)
    for name in ("config.yaml", "model.zip", "vecnormalize.pkl", "evaluations.json", "learning_curve.png"):
        assert (run / name).exists(), name
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["env_kwargs"]["num_followers"] == 1 and config["finished"]["timesteps_done"] >= 80000
    assert json.loads((run / "evaluations.json").read_text())[0]["timesteps"] == 0
    policy, name, options, team = resolve_policy(str(run))
    assert options["num_followers"] == 1 and not team
    result = report(policy, name, "quick", options)
    assert result["score"] is not None and result["score"] > 0
