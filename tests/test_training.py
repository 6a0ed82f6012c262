"""Training: a short PPO run improves its return; the run folder is complete and loadable."""

import json
from pathlib import Path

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
    the slot-error terms a run this short does not improve: see docs/guide/leaderboard.md.)"""
    run = tmp_path / "run"
    options = ["num_followers=1", "topology='ring'", "formation='line'", "max_cycles=100",
               "reward_weights={'position': 0.0, 'velocity': 0.0, 'yaw': 0.0, 'effort': 1.0}"]  # fmt: skip
    hyperparams = ["num_teams=16", "n_steps=128", "batch_size=1024", "n_epochs=10", "learning_rate=1e-3",
                   "policy_kwargs={'net_arch': [64, 64], 'log_std_init': 0.0}"]  # fmt: skip
    args = build_parser().parse_args(
        ["--algo", "ppo", "--timesteps", "80000", "--seed", "3", "--run-dir", str(run), "--no-progress",
         "--eval-freq", "1000000000", "--eval-suite", "validation", "--env-kwargs", *options, "--set", *hyperparams]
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


def test_leaderboard_scores_final_models_of_several_seeds_reproducibly(tmp_path, capsys):
    """Two tiny runs in the robust world (gains mode, link ages in the observations) are scored
    on the nominal quick suite: each seed's number is what `quadform eval` gives its folder,
    the entry holds their mean and sample std, and a band figure is drawn."""
    import pytest

    from training.leaderboard import main as leaderboard

    runs = []
    for seed in (0, 1):
        run = tmp_path / f"run_s{seed}"
        args = build_parser().parse_args(
            ["--env", "quadform/FormationRobustGains-v0", "--timesteps", "1536", "--seed", str(seed),
             "--run-dir", str(run), "--no-progress", "--eval-freq", "1000000000", "--eval-suite", "validation",
             "--env-kwargs", "max_cycles=20", "--set", "num_teams=2", "n_steps=64", "batch_size=256", "n_epochs=1"]
        )  # fmt: skip
        train(args)
        runs.append(run)
    assert yaml.safe_load((runs[0] / "config.yaml").read_text())["env_kwargs"]["link_ages"] is True
    out = tmp_path / "board" / "leaderboard.json"
    assert (
        leaderboard(["--entry", "tiny", *map(str, runs), "--suites", "quick", "--out", str(out), "--no-progress"]) == 0
    )
    board = json.loads(out.read_text())
    entry = board["entries"]["tiny"]
    assert entry["seeds"] == [0, 1] and entry["budget"]["transitions"]["mean"] >= 1536
    quick = entry["suites"]["quick"]
    direct = []
    for run in runs:
        policy, name, options, team = resolve_policy(str(run))
        direct.append(report(policy, name, "quick", options, team)["score"])
    assert [r["score"] for r in quick["per_seed"]] == pytest.approx(direct, abs=1e-12)
    assert quick["score"]["mean"] == pytest.approx(np.mean(direct), abs=1e-12)
    assert quick["score"]["std"] == pytest.approx(np.std(direct, ddof=1), abs=1e-12)
    assert set(quick["against_best_per_scenario"]) == {"train", "circle"}
    assert (out.parent / "tiny_learning.png").stat().st_size > 10_000
    assert "| **tiny** | 2 |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        leaderboard(["--entry", "nothing", "--out", str(out)])


def test_credit_signal_sees_an_action_that_costs_at_once():
    """Residual actions, a reward of the agent's own effort only (no termination penalty: a
    collision of the scattered start would dominate the sums), its own reward, exploration
    around μ = ±0.5: the return falls with |a|, so the noise a − μ correlates with the
    return-to-go with the sign of −μ, clearly; around μ = 0 there is no slope."""
    from training.signal import credit_signal

    effort = {"position": 0.0, "velocity": 0.0, "yaw": 0.0, "effort": 1.0, "termination": 0.0}
    options = {"team_reward": False, "max_cycles": 100, "reward_weights": effort}
    up = credit_signal("residual", teams=4, std=0.3, gamma=0.5, mean=0.5, **options)
    down = credit_signal("residual", teams=4, std=0.3, gamma=0.5, mean=-0.5, **options)
    still = credit_signal("residual", teams=4, std=0.3, gamma=0.5, mean=0.0, **options)
    assert up["samples"] == 4 * 6 * 100
    assert all(t < -10 for t in up["t"]) and all(t > 10 for t in down["t"])
    assert all(abs(t) < 4 for t in still["t"])


def test_critic_warmup_trains_only_the_critic_until_its_budget():
    """PPO and SAC: while the warm-up lasts the actor's parameters stay exactly as built and
    the critic's move; a warm-up shorter than the run lets the actor move after it."""
    import pytest
    import torch

    from training.callbacks import CriticWarmup, actor_parameters
    from training.train import build_model, make_vec_env

    options = {"num_followers": 2, "topology": "ring", "formation": "line", "max_cycles": 40}
    small = {"ppo": {"n_steps": 32, "batch_size": 64, "n_epochs": 2}, "sac": {"learning_starts": 16, "batch_size": 32}}
    for algo in ("ppo", "sac"):
        actor = critic = None
        for warmup, actor_moves in ((10**9, False), (64, True)):
            env, _ = make_vec_env("quadform/Formation-v0", 2, 0, False, options, 0.99)
            model = build_model(algo, env, {"policy_kwargs": {"net_arch": [16, 16]}, **small[algo]}, 0, "cpu")
            actor_ids = {id(p) for p in actor_parameters(model)}
            critic_params = [p for p in model.policy.parameters() if id(p) not in actor_ids]
            others = [n for n, p in model.policy.named_parameters() if id(p) not in actor_ids]
            critic_prefixes = (
                ("critic.", "critic_target.") if algo == "sac" else ("value_net.", "mlp_extractor.value_net.")
            )
            assert all(n.startswith(critic_prefixes) for n in others), (algo, others)  # nothing of the actor left out
            actor, critic = (
                [p.detach().clone() for p in actor_parameters(model)],
                [p.detach().clone() for p in critic_params],
            )
            assert actor and critic
            model.learn(total_timesteps=256, callback=CriticWarmup(warmup))
            moved = [not torch.equal(a, p) for a, p in zip(actor, actor_parameters(model), strict=True)]
            assert any(moved) == actor_moves, (algo, warmup)
            assert any(not torch.equal(c, p) for c, p in zip(critic, critic_params, strict=True)), (algo, warmup)
            assert all(p.requires_grad for p in actor_parameters(model))  # unfrozen at the end
    with pytest.raises(ValueError, match="critic_warmup must be an integer >= 0"):
        from training.train import check_hyperparams

        check_hyperparams("ppo", {"critic_warmup": -1})


def test_optuna_search_of_ppo_sets_each_trials_values_over_the_recipe(tmp_path, capsys):
    """Two tiny PPO trials: each trial's run folder trained with the sampled values over the env
    id's recipe (network and log std merged into its policy_kwargs, minibatches as batch_size),
    its value is that run's final validation score, the residual mode's span ρ went to the env,
    and options of the other learner fail."""
    import pytest

    pytest.importorskip("optuna")
    from training.search import NETWORKS
    from training.search import main as search

    out = tmp_path / "search"
    argv = ["--algo", "ppo", "--env", "quadform/FormationResidual-v0", "--trials", "2", "--jobs", "1",
            "--minutes", "0.001", "--max-cycles", "20", "--startup-trials", "1", "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    summary = json.loads((out / "search.json").read_text())
    recipe = load_hyperparams("ppo", "quadform/FormationResidual-v0")
    for trial in summary["trials"]:
        config = yaml.safe_load((Path(trial["run"]) / "config.yaml").read_text())
        history = json.loads((Path(trial["run"]) / "evaluations.json").read_text())
        assert config["eval"]["suite"] == "validation" and trial["value"] == history[-1]["score"]
        p, used = trial["params"], config["hyperparams"]
        assert used["learning_rate"] == p["learning_rate"] and 3e-6 <= p["learning_rate"] <= 3e-4
        assert used["batch_size"] == p["n_steps"] * recipe["num_teams"] * 6 // p["minibatches"]
        assert used["policy_kwargs"] == recipe["policy_kwargs"] | {
            "net_arch": NETWORKS[p["network"]], "log_std_init": p["log_std_init"],
        }  # fmt: skip
        assert used["team_reward"] is p["team_reward"] and used["critic_warmup"] == p["critic_warmup"]
        assert config["seed"] == 500 + trial["number"]
        assert config["env_kwargs"]["residual_scale"] == p["residual_scale"] and "residual_scale" not in used
    assert (out / "search.png").stat().st_size > 10_000
    assert search(["--algo", "sac", "--validate-every", "5"]) == 2
    assert search(["--env", "quadform/Formation-v0"]) == 2
    assert search(["--algo", "ppo", "--env", "quadform/Nope-v0"]) == 2
    err = capsys.readouterr().err
    assert "--validate-every only apply with --algo ars" in err and "--env does not apply to --algo ars" in err
    assert "unknown env id 'quadform/Nope-v0'" in err


def test_a_recipe_trial_flies_the_recipe_exactly_and_a_recipe_outside_the_space_is_refused(tmp_path, capsys):
    """--recipe-trial: trial 0 of a PPO search trains with exactly the env id's recipe (every
    hyperparameter as ppo.yml has it), is marked as the recipe, and the next trial is sampled;
    a recipe the space cannot represent is refused before any trial runs, naming the value."""
    import pytest

    pytest.importorskip("optuna")
    from training.search import main as search

    out = tmp_path / "search"
    argv = ["--algo", "ppo", "--env", "quadform/FormationGains-v0", "--recipe-trial", "--trials", "2", "--jobs",
            "1", "--minutes", "0.001", "--max-cycles", "20", "--startup-trials", "1", "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    summary = json.loads((out / "search.json").read_text())
    recipe = load_hyperparams("ppo", "quadform/FormationGains-v0")
    first, second = summary["trials"]
    assert first["recipe"] and not second["recipe"] and first["params"] != second["params"]
    used = yaml.safe_load((Path(first["run"]) / "config.yaml").read_text())["hyperparams"]
    assert used.pop("critic_warmup") == recipe.get("critic_warmup", 0) == 0  # the trainer's default, explicit
    assert {k: v for k, v in used.items() if k != "n_timesteps"} == {
        k: v for k, v in recipe.items() if k != "n_timesteps"
    }
    assert search(["--algo", "ppo", "--env", "quadform/FormationResidual-v0", "--recipe-trial"]) == 2
    assert search(["--algo", "ars", "--recipe-trial"]) == 2
    err = capsys.readouterr().err
    assert "the recipe of quadform/FormationResidual-v0 in ppo.yml (residual mode) has n_epochs = 4" in err
    assert "--recipe-trial applies to --algo ppo, sac, episodic-ppo, episodic-sac" in err


def test_a_sac_recipe_trial_flies_sac_yml_and_the_snap_recipe_keeps_sb3s_log_std(tmp_path):
    """SAC's recipe trial in the snap mode trains with exactly sac.yml's Formation-v0 entry (no
    log_std_init: SB3's own start, the value None), and a sampled trial's log std, where it has one,
    goes into policy_kwargs; an episodic SAC recipe trial flies training.episodic's SAC defaults."""
    import pytest

    pytest.importorskip("optuna")
    from training.episodic import DEFAULT_HYPERPARAMS
    from training.search import SAC_SPACES
    from training.search import main as search

    out = tmp_path / "sac"
    argv = ["--algo", "sac", "--env", "quadform/Formation-v0", "--recipe-trial", "--trials", "3", "--jobs", "1",
            "--minutes", "0.001", "--max-cycles", "20", "--startup-trials", "1", "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    trials = json.loads((out / "search.json").read_text())["trials"]
    recipe = load_hyperparams("sac", "quadform/Formation-v0")
    used = [yaml.safe_load((Path(t["run"]) / "config.yaml").read_text())["hyperparams"] for t in trials]
    assert trials[0]["recipe"] and trials[0]["params"]["log_std_init"] is None
    assert (used[0].pop("critic_warmup"), used[0].pop("target_entropy")) == (0, "auto")  # explicit defaults
    assert {k: v for k, v in used[0].items() if k != "n_timesteps"} == {
        k: v for k, v in recipe.items() if k != "n_timesteps"
    }
    for trial, hyperparams in zip(trials[1:], used[1:], strict=True):
        log_std = trial["params"]["log_std_init"]
        assert log_std in SAC_SPACES["snap"]["log_std_init"]
        assert hyperparams["policy_kwargs"].get("log_std_init") == log_std
    out = tmp_path / "episodic_sac"
    argv = ["--algo", "episodic-sac", "--recipe-trial", "--trials", "1", "--jobs", "1", "--minutes", "0.001",
            "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    (trial,) = json.loads((out / "search.json").read_text())["trials"]
    config = yaml.safe_load((Path(trial["run"]) / "config.yaml").read_text())
    defaults = DEFAULT_HYPERPARAMS["sac"]
    assert config["algo"] == "sac" and config["hyperparams"] == defaults
    assert trial["params"] == {"learning_rate": defaults["learning_rate"], "batch_size": defaults["batch_size"],
                               "gradient_steps": defaults["gradient_steps"],
                               "log_std_init": defaults["policy_kwargs"]["log_std_init"], "num_teams": 32}  # fmt: skip
    assert config["num_teams"] == 32


def test_an_episodic_search_trains_each_trial_with_its_values_over_the_fixed_options(tmp_path, capsys):
    """Two tiny episodic PPO trials of the linear snap law: the recipe trial flies
    training.episodic's defaults with the entry's log std, each trial's run folder has its
    values and the fixed options, its value is its final validation, and options the search
    sets itself, or that training.episodic refuses, fail in one line."""
    import pytest

    pytest.importorskip("optuna")
    from training.episodic import DEFAULT_HYPERPARAMS
    from training.search import EPISODIC_LOG_STDS
    from training.search import main as search

    out = tmp_path / "search"
    argv = ["--algo", "episodic-ppo", "--episodic-options", "--policy linear-snap --init random-stable",
            "--recipe-trial", "--trials", "2", "--jobs", "1", "--minutes", "0.001", "--startup-trials", "1",
            "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    summary = json.loads((out / "search.json").read_text())
    for trial in summary["trials"]:
        config = yaml.safe_load((Path(trial["run"]) / "config.yaml").read_text())
        history = json.loads((Path(trial["run"]) / "evaluations.json").read_text())
        p, used = trial["params"], config["hyperparams"]
        assert trial["value"] == history[-1]["score"] and config["policy"] == "linear-snap"
        assert config["init"] == "random-stable" and config["seed"] == 500 + trial["number"]
        assert config["num_teams"] == p["num_teams"] == used["batch_size"]
        assert (used["learning_rate"], used["n_epochs"], used["clip_range"]) == (
            p["learning_rate"], p["n_epochs"], p["clip_range"],
        )  # fmt: skip
        assert used["policy_kwargs"] == {"net_arch": {"pi": [], "vf": []}, "log_std_init": p["log_std_init"]}
        assert p["log_std_init"] in EPISODIC_LOG_STDS["linear-snap"]
        assert f"--seed {500 + trial['number']}" in config["command"]
    recipe = summary["trials"][0]
    defaults = DEFAULT_HYPERPARAMS["ppo"]
    assert recipe["recipe"] and recipe["params"] == {
        "learning_rate": defaults["learning_rate"], "n_epochs": defaults["n_epochs"],
        "clip_range": defaults["clip_range"], "log_std_init": -1.5, "num_teams": 64,
    }  # fmt: skip
    assert search(["--algo", "episodic-ppo", "--episodic-options", "--seed 3"]) == 2
    assert search(["--algo", "episodic-ppo", "--episodic-options", "--policy linear-snap --segments 3"]) == 2
    assert search(["--algo", "episodic-ppo", "--episodic-options", "--bogus 1"]) == 2
    assert search(["--algo", "ppo", "--episodic-options", "--policy gains"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert "error: --episodic-options: the search sets --seed itself" in err
    assert "error: --segments apply to the gains and linear-integral policies, not 'linear-snap'" in err
    assert "error: --episodic-options: unknown --bogus 1" in err
    assert "error: --episodic-options apply to --algo episodic-ppo and episodic-sac" in err


def _fake_run(run_dir: Path, score: float) -> Path:
    """A finished run folder as a trainer leaves it (config ``finished``, one validation)."""
    run_dir.mkdir(parents=True, exist_ok=True)
    finished = {"timesteps_done": 10, "wall_seconds": 1.0}
    (run_dir / "config.yaml").write_text(yaml.safe_dump({"finished": finished}))
    (run_dir / "evaluations.json").write_text(json.dumps([{"score": score}]))
    return run_dir


def test_marl_and_rllib_recipe_trials_set_exactly_their_recipes(tmp_path, monkeypatch):
    """The MAPPO/IPPO and RLlib PPO trials' command lines, read as training.marl and
    training.train read them: the recipe trial's overrides leave each recipe as its file has it
    (ρ = 0.1, the residual entries' span; 0.05 for RLlib, its search's), and a sampled trial's
    values land on the right keys. The trainers are replaced by stand-ins that record their
    arguments (no BenchMARL or Ray)."""
    import optuna

    import training.marl
    import training.train as sb3_train
    from training.marl import apply_overrides, load_recipe
    from training.search import recipe_params, run_marl_trial, run_rllib_trial, suggest_trial

    env = "quadform/FormationRobustResidual-v0"
    seen = {}

    def fake_marl(args):
        seen["marl"] = args
        return _fake_run(Path(args.run_dir), 0.5)

    def fake_rllib(args):
        seen["rllib"] = args
        return _fake_run(Path(args.run_dir), 0.7)

    monkeypatch.setattr(training.marl, "train_marl", fake_marl)
    monkeypatch.setattr(sb3_train, "train", fake_rllib)
    marl_options = {"algo": "mappo", "env": env, "action_mode": "residual", "out": str(tmp_path), "minutes": 1.0}
    record = run_marl_trial(0, recipe_params(marl_options), marl_options)
    args = seen["marl"]
    assert record["value"] == 0.5 and args.algo == "mappo" and args.seed == 500
    assert apply_overrides(load_recipe(env), args.set) == load_recipe(env)
    assert args.env_kwargs == ["residual_scale=0.1"] and args.max_minutes == 1.0
    rllib_options = marl_options | {"algo": "rllib-ppo"}
    record = run_rllib_trial(1, recipe_params(rllib_options), rllib_options)
    args = seen["rllib"]
    recipe = load_hyperparams("rllib_ppo", env)
    assert record["value"] == 0.7 and args.backend == "rllib" and args.seed == 501
    assert recipe | parse_assignments(args.set) == recipe and args.env_kwargs == ["residual_scale=0.05"]
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=3)).ask()
    params = suggest_trial(trial, rllib_options)
    run_rllib_trial(2, params, rllib_options)
    used = recipe | parse_assignments(seen["rllib"].set)
    assert used["lr"] == params["learning_rate"] and used["lambda"] == params["gae_lambda"]
    assert used["minibatch_size"] * params["minibatches"] == used["train_batch_size"] == params["train_batch_size"]
    assert used["model"] == recipe["model"] | {"log_std_init": params["log_std_init"]}
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=4)).ask()
    params = suggest_trial(trial, marl_options)
    run_marl_trial(3, params, marl_options)
    used = apply_overrides(load_recipe(env), seen["marl"].set)
    assert used["experiment"]["lr"] == params["learning_rate"] and used["algorithm"]["lmbda"] == params["gae_lambda"]
    assert used["algorithm"]["clip_epsilon"] == params["clip_range"]
    assert seen["marl"].env_kwargs == [f"residual_scale={params['residual_scale']}"]
    # outside the residual mode: no ρ, and the TanhNormal's initial scale as its scale_mapping
    for env, mode in (("quadform/FormationGains-v0", "gains"), ("quadform/FormationSetpoint-v0", "setpoint"),
                      ("quadform/Formation-v0", "snap")):  # fmt: skip
        options = marl_options | {"env": env, "action_mode": mode}
        recipe = recipe_params(options)
        assert "residual_scale" not in recipe and recipe["initial_scale"] in (0.6, 0.05, 0.37)
        run_marl_trial(4, recipe, options)
        assert apply_overrides(load_recipe(env), seen["marl"].set) == load_recipe(env)
        assert seen["marl"].env_kwargs == []
        trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=5)).ask()
        params = suggest_trial(trial, options)
        run_marl_trial(5, params, options)
        used = apply_overrides(load_recipe(env), seen["marl"].set)
        assert used["algorithm"]["scale_mapping"] == f"biased_softplus_{params['initial_scale']:g}"
        rllib = options | {"algo": "rllib-ppo"}
        run_rllib_trial(6, recipe_params(rllib), rllib)
        recipe = load_hyperparams("rllib_ppo", env)
        assert recipe | parse_assignments(seen["rllib"].set) == recipe and seen["rllib"].env_kwargs is None


def test_a_marl_recipe_merges_its_algorithms_own_overrides(tmp_path):
    """benchmarl.yml's entry is MAPPO's and IPPO's recipe, with an algorithm's own key merged
    over it (IPPO's searched learning rate); an override with an unknown section is refused."""
    import pytest

    from training.marl import load_recipe

    env = "quadform/FormationRobustResidual-v0"
    mappo, ippo = load_recipe(env, algo="mappo"), load_recipe(env, algo="ippo")
    assert mappo == load_recipe(env) and mappo["experiment"]["lr"] == pytest.approx(8.124e-5, rel=1e-3)
    assert ippo["experiment"]["lr"] == pytest.approx(8.819e-4, rel=1e-3)
    assert {k: v for k, v in ippo["experiment"].items() if k != "lr"} == {
        k: v for k, v in mappo["experiment"].items() if k != "lr"
    }
    assert ippo["algorithm"] == mappo["algorithm"] and ippo["model"] == mappo["model"]
    bad = tmp_path / "recipe.yml"
    bad.write_text("quadform/Formation-v0:\n  experiment: {lr: 1.0e-4}\n  ippo:\n    optimiser: {lr: 1.0}\n")
    with pytest.raises(ValueError, match=r"unknown sections \['optimiser'\]"):
        load_recipe("quadform/Formation-v0", bad, algo="ippo")


def test_training_selects_only_on_validation_seeds():
    """--eval-suite offers exactly the validation suites, whose seeds are training seeds that no
    evaluation suite uses, and the default follows the env's world."""
    from baselines.suites import SUITES, VALIDATION_SEEDS, VALIDATION_SUITES, validation_suite

    (action,) = [a for a in build_parser()._actions if a.dest == "eval_suite"]
    assert tuple(action.choices) == VALIDATION_SUITES and action.default is None
    evaluation = {
        s for name in ("standard", "quick", "robust", "obstacles") for scenario in SUITES[name] for s in scenario.seeds
    }
    for name in VALIDATION_SUITES:
        seeds = {s for scenario in SUITES[name] for s in scenario.seeds}
        assert seeds <= set(VALIDATION_SEEDS) and not seeds & evaluation
    assert validation_suite({"disturbances": "robust"}) == "robust-validation"
    assert validation_suite({"action_mode": "gains"}) == "validation"
    assert validation_suite({"obstacles": "mixed", "disturbances": "wind"}) == "obstacles-validation"


def test_sac_starts_at_its_recipes_log_std_without_gsde():
    """SB3's SAC reads ``log_std_init`` only with gSDE; training.train's SAC starts at it anyway
    (log σ(s) = the value for every s), and gSDE keeps SB3's own use of it."""
    import torch

    from training.train import build_model, make_vec_env

    env, _ = make_vec_env("quadform/FormationResidual-v0", 1, 0, False, {"max_cycles": 10}, 0.99)
    kwargs = {"net_arch": [16], "log_std_init": -4.0}
    model = build_model("sac", env, {"policy_kwargs": kwargs, "learning_starts": 1}, seed=0, device="cpu")
    observation = torch.as_tensor(np.random.default_rng(1).normal(size=(5, env.observation_space.shape[0])))
    _, log_std, _ = model.policy.actor.get_action_dist_params(observation.float())
    np.testing.assert_array_equal(log_std.detach().numpy(), -4.0)
    sde = build_model("sac", env, {"policy_kwargs": kwargs, "use_sde": True}, seed=0, device="cpu")
    np.testing.assert_array_equal(sde.policy.actor.log_std.detach().numpy(), -4.0)  # SB3's gSDE parameter


def test_action_statistics_average_every_follower_decision_of_the_suite(capsys):
    """training.actions: a constant action has its own value as mean and no spread, over every
    follower and control step of every scenario; a law's actions spread; a bad run is one line."""
    from baselines.suites import suite
    from quadform_env.task.config import build_task
    from training.actions import action_statistics, main

    class Constant:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.tile(value, (len(observation), 1)), state

    value = np.array([0.3, -0.2, 0.1, 0.0, 0.5, -0.7])
    options = {"action_mode": "gains"}
    stats = action_statistics(Constant(), options, suite="quick")
    steps = sum(len(s.seeds) * build_task(**(options | s.options)).max_cycles for s in suite("quick"))
    assert stats["decisions"] == steps * 6  # nothing ends early under these gains
    np.testing.assert_allclose(stats["mean"], value, atol=1e-12)
    np.testing.assert_allclose(stats["std"], 0.0, atol=1e-12)
    assert main(["feedforward", "--suite", "quick"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[2:6]]
    assert len(rows) == 4 and all(float(r[2]) > 0.01 for r in rows)  # snap commands of a flying law
    assert main(["no/such/run"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_training_marl_gives_the_residual_span_to_residual_ids_only():
    """training.marl's env options: residual_scale=0.1 by default on a residual id, nothing added
    on the others (which refuse a residual scale), and explicit --env-kwargs over the id's own."""
    from training.marl import env_options

    assert env_options("quadform/FormationRobustResidual-v0", None)["residual_scale"] == 0.1
    assert env_options("quadform/FormationResidual-v0", ["residual_scale=0.05"])["residual_scale"] == 0.05
    gains = env_options("quadform/FormationGains-v0", None)
    assert "residual_scale" not in gains and gains["action_mode"] == "gains" and gains["gain_box"] == "learning"
    assert env_options("quadform/Formation-v0", ["max_cycles=50"])["max_cycles"] == 50
    import pytest

    from training.marl import build_parser, train_marl

    args = build_parser().parse_args(["--set", "model.zero_init_actions=true"])  # a str, not True
    with pytest.raises(ValueError, match=r"model\.zero_init_actions must be True or False, got 'true'"):
        train_marl(args)
