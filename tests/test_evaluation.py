"""Scoring against the reference law."""

import json

import numpy as np
import pytest

from baselines import RandomPolicy, ZeroPolicy
from baselines.evaluation import ScenarioResult, episode_metrics, report, resolve_policy, score
from quadform_env.cli import main


def test_baseline_scores_exactly_one_and_zero_less():
    policy, name, _, _ = resolve_policy("feedforward")
    reference = report(policy, name, suite="quick")
    assert reference["score"] == 1.0
    assert all(v == 1.0 for v in reference["score_per_scenario"].values())
    zero = report(ZeroPolicy(), "zero", suite="quick")
    assert 0.0 < zero["score"] < 0.5
    random = report(RandomPolicy(seed=0), "random", suite="quick")
    assert random["score"] < 0.5
    assert random["scenarios"]["train"]["terminated_fraction"] > 0.5


def test_residual_mode_reference_and_zero_residual():
    residual = {"action_mode": "residual"}
    reference = report(resolve_policy("feedforward", "residual")[0], "feedforward", "quick", residual)
    assert reference["score"] == 1.0
    zero = report(ZeroPolicy(), "zero", suite="quick", env_options=residual)
    assert zero["score"] == pytest.approx(1.0, abs=1e-12)  # a zero residual is the baseline


def test_episode_metrics_on_a_hand_made_episode():
    times = np.arange(1, 11) * 0.1
    slot = np.linspace(1.0, 0.0, 10)[:, None] * np.array([[1.0, 0.5]])
    metrics = episode_metrics(times, slot, np.zeros((10, 2)), np.ones((10, 2)), -np.ones((10, 2)), 0)
    assert metrics["final_error_m"] == 0.0
    assert metrics["settle_time_s"] == pytest.approx(1.0)  # the largest error is 0.111 at 0.9 s
    assert metrics["formation_rmse_m"] == pytest.approx(np.sqrt(np.mean(slot**2)))
    assert metrics["mean_return"] == -10.0 and metrics["cost"] == 10.0
    assert metrics["control_effort"] == 1.0


def results(**costs):
    """ScenarioResults whose episodes have the given costs."""
    return {name: ScenarioResult(name, [{"cost": c} for c in values]) for name, values in costs.items()}


def test_score_is_a_cost_ratio_with_a_geometric_mean():
    reference = results(a=[1.0, 3.0], b=[8.0])
    policy = results(a=[1.0, 1.0], b=[16.0])  # a: 4/2 = 2, b: 8/16 = 0.5
    scored = score(policy, reference)
    assert scored["per_scenario"] == {"a": 2.0, "b": 0.5}
    assert scored["score"] == pytest.approx(1.0)  # sqrt(2 * 0.5)
    scored = score(results(a=[2.0], b=[2.0]), reference)  # 2 and 4
    assert scored["score"] == pytest.approx(np.sqrt(8.0))
    free = score(results(a=[0.0], b=[2.0]), reference)
    assert free["per_scenario"]["a"] == np.inf and free["score"] is None


def test_eval_command_writes_json(tmp_path, capsys):
    out = tmp_path / "zero.json"
    assert main(["eval", "--policy", "zero", "--suite", "quick", "--out", str(out), "--no-progress"]) == 0
    data = json.loads(out.read_text())
    assert data["policy"] == "zero" and data["score"] < 1.0
    assert data["command"] == f"quadform eval --policy zero --suite quick --out {out}"
    assert "cores" in data["machine"] and data["date"].endswith("Z")
    assert "score" in capsys.readouterr().out
    assert main(["eval", "--policy", "no/such/model.zip"]) == 2
