"""Random search of a residual on an analytic law: the update, the policy, the run folder."""

import json

import numpy as np
import pytest
import yaml

from baselines.evaluation import report, resolve_policy
from baselines.residual import ResidualPolicy
from baselines.rollout import rollout_scenario
from baselines.suites import EvalScenario
from training.ars import ars_step, build_parser, main, train_ars, validation_scenarios

SHORT = {"max_cycles": 60}


def test_ars_step_climbs_a_noisy_quadratic_with_common_noise():
    """r(W) = −‖W − W*‖² + ε, the same ε for both members of a pair (common random numbers):
    the update must bring W within a tenth of ‖W*‖, and a pair that cannot tell ± apart moves
    nothing."""
    rng = np.random.default_rng(0)
    target = rng.standard_normal((4, 5))
    weights = np.zeros((4, 5))
    for _ in range(300):
        deltas = rng.standard_normal((16, 4, 5))
        common = rng.normal(0.0, 5.0, 16)
        plus = -np.sum((weights + 0.05 * deltas - target) ** 2, axis=(1, 2)) + common
        minus = -np.sum((weights - 0.05 * deltas - target) ** 2, axis=(1, 2)) + common
        weights = ars_step(weights, deltas, plus, minus, 0.05, 8)
    assert np.linalg.norm(weights - target) < 0.1 * np.linalg.norm(target)
    same = np.ones(16)
    assert np.array_equal(ars_step(weights, deltas, same, same, 0.05, 8), weights)


def _base():
    base, _, options, _ = resolve_policy("tuned-integral:robust")
    return base, options


def test_zero_residual_is_exactly_the_base_law_and_a_population_acts_per_team():
    base, options = _base()
    scenario = EvalScenario("train", SHORT, (11, 12))
    alone = [e["cost"] for e in rollout_scenario(base, scenario, options).episodes]
    features = ResidualPolicy.feature_count("errors", 78, base)
    assert features == 17
    zero = ResidualPolicy(base, np.zeros((4, features)), np.zeros(features), np.ones(features))
    assert [e["cost"] for e in rollout_scenario(zero, scenario, options).episodes] == alone
    weights = np.random.default_rng(1).normal(0.0, 0.5, (4, features))
    single = ResidualPolicy(base, weights, np.zeros(features), np.ones(features))
    changed = [e["cost"] for e in rollout_scenario(single, scenario, options).episodes]
    assert all(abs(c - a) > 1e-6 * a for c, a in zip(changed, alone, strict=True))
    population = ResidualPolicy(base, np.stack([weights, np.zeros_like(weights)]), np.zeros(features),
                                np.ones(features), followers=6)  # fmt: skip
    mixed = [e["cost"] for e in rollout_scenario(population, scenario, options).episodes]
    assert mixed == pytest.approx([changed[0], alone[1]], rel=1e-12)
    from quadform_env import formation_v0

    env = formation_v0.parallel_env(observation_dtype="float64")
    observations, _ = env.reset(seed=3)
    single.base.reset()
    as_dict, _ = single.predict(observations)
    single.base.reset()
    as_rows, _ = single.predict(np.stack(list(observations.values())))
    assert list(as_dict) == list(observations)
    np.testing.assert_array_equal(np.stack(list(as_dict.values())), as_rows)


def test_errors_features_are_the_mean_consensus_error_and_the_accumulator():
    """For the base law with integral action, after one step from reset Z_i = dt C_i(S¹), and
    the features hold C_i/K_i: so Z_i = dt K_i × (the position features)."""
    from baselines.consensus import _layout_for
    from quadform_env.task.config import build_task

    base, _ = _base()
    task = build_task(batch_size=1)
    task.reset(4)
    obs = task.observations().reshape(6, -1)
    policy = ResidualPolicy(base, np.zeros((4, 17)), np.zeros(17), np.ones(17))
    policy.bind(task)
    policy.predict(obs, None, np.ones(6, dtype=bool))
    x = policy.raw_features(obs)
    view = _layout_for(obs.shape[-1]).unpack(obs)[0]
    k = view.leader_weight + view.neighbour_weight.sum(axis=-1)
    assert np.all(k > 0) and np.abs(x[:, :3]).max() > 0.1
    np.testing.assert_allclose(x[:, 14:], task.scenario.control_period * k[:, None] * x[:, :3], rtol=1e-12)


def _args(run_dir, seed=0, *extra):
    return build_parser().parse_args(
        ["--disturbances", "none", "--max-cycles", "60", "--iterations", "3", "--directions", "4", "--top", "2",
         "--validate-every", "1", "--validation-seeds", "2", "--step-size", "0.05", "--noise", "0.05",
         "--seed", str(seed), "--run-dir", str(run_dir), "--no-progress", *extra]
    )  # fmt: skip


def test_ars_run_folder_is_complete_and_its_selection_reproduces(tmp_path):
    """The selected policy's validation score is the best recorded one, and rescoring the saved
    policy on the validation seeds gives exactly that number; `quadform eval` loads the folder."""
    from baselines.scoring import score

    run = train_ars(_args(tmp_path / "run"))
    for name in ("config.yaml", "policy.npz", "final_policy.npz", "progress.csv", "evaluations.json",
                 "learning_curve.png"):  # fmt: skip
        assert (run / name).is_file(), name
    config = yaml.safe_load((run / "config.yaml").read_text())
    history = json.loads((run / "evaluations.json").read_text())
    assert config["algo"] == "ars" and config["base"] == "tuned-integral:robust"
    assert history[0]["score"] == 1.0 and [h["iteration"] for h in history] == [0, 1, 2, 3]
    assert config["finished"]["selected_validation_score"] == max(h["score"] for h in history)
    assert config["finished"]["selected_validation_score"] > 1.0  # not W = 0: the rescoring below can tell
    assert config["finished"]["timesteps_done"] == 3 * 2 * 4 * 6 * 60
    policy, name, options, team = resolve_policy(str(run))
    assert isinstance(policy, ResidualPolicy) and not team and options["action_mode"] == "snap"
    base, base_options = _base()
    seeds = validation_scenarios(2)[0].seeds
    scenario = [EvalScenario("train", SHORT, seeds)]
    rescored = score(
        {s.name: rollout_scenario(policy, s, options) for s in scenario},
        {s.name: rollout_scenario(base, s, base_options) for s in scenario},
    )["score"]
    assert rescored == pytest.approx(config["finished"]["selected_validation_score"], rel=1e-12)
    assert report(policy, name, "quick", options)["score"] > 0


def test_leaderboard_takes_random_search_runs(tmp_path, capsys):
    from training.leaderboard import main as leaderboard

    runs = [
        train_ars(_args(tmp_path / "ars_s0", 0)),
        train_ars(_args(tmp_path / "ars_s1", 1, "--seeds-per-direction", "2")),
    ]
    finished = yaml.safe_load((runs[1] / "config.yaml").read_text())["finished"]
    assert finished["timesteps_done"] == 3 * 2 * (4 * 2) * 6 * 60  # iterations, signs, teams, followers, steps
    out = tmp_path / "board.json"
    assert (
        leaderboard(["--entry", "ars", *map(str, runs), "--suites", "quick", "--out", str(out), "--no-progress"]) == 0
    )
    board = json.loads(out.read_text())
    assert board["command"] == f"python -m training.leaderboard --entry ars {runs[0]} {runs[1]} --suites quick"
    assert "cores" in board["machine"] and board["date"].endswith("Z")  # the machine and date beside the command
    entry = board["entries"]["ars"]
    direct = [report(*resolve_policy(str(run))[:2], "quick", resolve_policy(str(run))[2])["score"] for run in runs]
    assert [r["score"] for r in entry["suites"]["quick"]["per_seed"]] == pytest.approx(direct, abs=1e-12)
    assert entry["budget"]["per_run"][0]["algo"] == "ars" and entry["action_mode"] == "snap"
    zero = report(*resolve_policy("zero")[:2], "quick", {"action_mode": "snap"})
    assert board["zero_action"]["snap"]["quick"]["score"] == pytest.approx(zero["score"], rel=1e-12)
    assert board["zero_action"]["snap"]["quick"]["score"] < 0.5  # doing nothing is far below the law
    # two worker processes score the same numbers
    parallel = tmp_path / "board2.json"
    argv = ["--entry", "ars", *map(str, runs), "--suites", "quick", "--out", str(parallel), "--no-progress"]
    assert leaderboard([*argv, "--jobs", "2"]) == 0
    again = json.loads(parallel.read_text())
    assert again["entries"]["ars"]["suites"] == entry["suites"] and again["command"].endswith("--jobs 2")
    with pytest.raises(SystemExit):
        leaderboard([*argv, "--jobs", "0"])
    # --update rescores only its entries: "solo" retrained (another run folder), "ars" kept as scored
    two = tmp_path / "two.json"
    common = ["--suites", "quick", "--out", str(two), "--no-progress"]
    assert leaderboard(["--entry", "ars", *map(str, runs), "--entry", "solo", str(runs[1]), *common]) == 0
    before = json.loads(two.read_text())
    assert leaderboard(["--entry", "solo", str(runs[0]), "--update", *common]) == 0
    updated = json.loads(two.read_text())
    assert list(updated["entries"]) == ["ars", "solo"] and updated["entries"]["ars"] == before["entries"]["ars"]
    solo = updated["entries"]["solo"]["suites"]["quick"]["per_seed"][0]
    assert solo["run"] == str(runs[0]) and solo["score"] == pytest.approx(direct[0], abs=1e-12)
    rebuilt = tmp_path / "rebuilt.json"
    assert leaderboard([*updated["command"].split()[3:], "--out", str(rebuilt), "--no-progress"]) == 0
    assert json.loads(rebuilt.read_text())["entries"] == updated["entries"]  # its command rebuilds it whole
    assert "solo were rescored with --update" in updated["provenance_note"] and "(ars)" in updated["provenance_note"]
    with pytest.raises(SystemExit):  # another list of suites than the board's
        leaderboard(["--entry", "solo", str(runs[0]), "--update", *common[:-3], "standard", *common[-3:]])
    assert "holds the suites ['quick']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        leaderboard(["--entry", "solo", str(runs[0]), "--update", "--out", str(tmp_path / "none.json")])


def test_bad_options_get_one_line(capsys):
    assert main(["--directions", "4", "--top", "8"]) == 2
    assert capsys.readouterr().err.strip() == "error: --top (8) must be at most --directions (4)"
    assert main(["--base", "random"]) == 2
    assert "--base must be zero or an analytic law" in capsys.readouterr().err
    assert main(["--horizons", "40", "0"]) == 2
    assert capsys.readouterr().err.strip().startswith("error: --horizons")
    assert main(["--disturbances", "storm"]) == 2
    assert "--disturbances must be one of" in capsys.readouterr().err
    with pytest.raises(ValueError, match="weights must have shape"):
        ResidualPolicy(None, np.zeros((3, 5)), np.zeros(5), np.ones(5))
    with pytest.raises(ValueError, match="needs followers"):
        ResidualPolicy(None, np.zeros((2, 4, 5)), np.zeros(5), np.ones(5))


def test_optuna_search_records_each_trial_as_its_run_folder_says(tmp_path, capsys):
    """Two tiny trials: every value is the last W's validation score of its own run folder, the
    parameters lie in the searched ranges, the best is the largest value, and a figure is drawn."""
    pytest.importorskip("optuna")
    from training.search import DIRECTIONS, RESIDUAL_SCALES, SEEDS_PER_DIRECTION
    from training.search import main as search

    out = tmp_path / "search"
    argv = ["--trials", "2", "--jobs", "1", "--minutes", "0.001", "--disturbances", "none", "--max-cycles", "40",
            "--validation-seeds", "2", "--out", str(out)]  # fmt: skip
    assert search(argv) == 0
    summary = json.loads((out / "search.json").read_text())
    assert summary["command"] == "python -m training.search " + " ".join(argv)
    assert "cores" in summary["machine"] and summary["date"].endswith("Z")
    assert [t["number"] for t in summary["trials"]] == [0, 1]
    for trial in summary["trials"]:
        finished = yaml.safe_load((tmp_path / trial["run"] / "config.yaml").read_text())["finished"]
        history = json.loads((tmp_path / trial["run"] / "evaluations.json").read_text())
        assert trial["value"] == finished["final_validation_score"] == history[-1]["score"]
        assert history[-1]["iteration"] == finished["iterations"] >= 1
        p = trial["params"]
        assert 3e-4 <= p["step_size"] <= 1e-2 and 0.01 <= p["noise"] <= 0.1
        assert p["directions"] in DIRECTIONS and p["top"] == p["directions"] // 2
        assert p["residual_scale"] in RESIDUAL_SCALES and p["seeds_per_direction"] in SEEDS_PER_DIRECTION
    assert summary["best"]["value"] == max(t["value"] for t in summary["trials"])
    assert (out / "search.png").stat().st_size > 10_000
    assert main(["--directions", "4", "--top", "2", "--noise", "nan"]) == 2
    assert search(["--minutes", "0"]) == 2
    assert "--minutes must be" in capsys.readouterr().err


def test_from_scratch_starts_at_no_action_scores_against_the_papers_law_and_follows_its_curriculum(tmp_path):
    """--base zero: W = 0 is no action at all, scored against the paper's law (far below 1); the
    first two iterations train on 20-step episodes, the third on the run's 60 steps."""
    run = train_ars(
        _args(tmp_path / "scratch", 0, "--base", "zero", "--residual-scale", "1", "--horizons", "20",
              "--horizon-iterations", "2", "--step-size", "0.001", "--noise", "0.001")
    )  # fmt: skip
    config = yaml.safe_load((run / "config.yaml").read_text())
    history = json.loads((run / "evaluations.json").read_text())
    assert config["validation_reference"] == "feedforward" and config["hyperparams"]["horizons"] == [20]
    assert config["finished"]["timesteps_done"] == 2 * 2 * 4 * 6 * 20 + 1 * 2 * 4 * 6 * 60
    from baselines.scoring import score

    scenario = [EvalScenario("train", SHORT, validation_scenarios(2)[0].seeds)]
    zero, _, options, _ = resolve_policy("zero")
    paper = resolve_policy("feedforward")[0]
    expected = score(
        {s.name: rollout_scenario(zero, s, options) for s in scenario},
        {s.name: rollout_scenario(paper, s, options) for s in scenario},
    )["score"]
    assert history[0]["score"] == pytest.approx(expected, rel=1e-12) and expected < 1.0
    policy, _, options, _ = resolve_policy(str(run))
    assert isinstance(policy.base, type(resolve_policy("zero")[0])) and options["action_mode"] == "snap"
    with np.load(run / "policy.npz") as saved:
        assert np.all(saved["feature_mean"] == 0.0) and np.all(saved["feature_std"] == 1.0)
