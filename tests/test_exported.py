"""Exported policy networks (baselines.exported): the forward pass, the file, the loader and the scorer."""

import itertools

import numpy as np
import pytest
import yaml

from baselines.exported import EXPORT_FILE, ExportedPolicy, has_export
from baselines.loading import resolve_policy
from baselines.rollout import rollout_scenario
from baselines.suites import EvalScenario


def _network(rng, sizes=(78, 16, 16, 8)):
    weights = [rng.normal(scale=0.3, size=(o, i)) for i, o in itertools.pairwise(sizes)]
    biases = [rng.normal(scale=0.1, size=o) for o in sizes[1:]]
    return weights, biases


def test_the_forward_pass_is_the_documented_one_and_survives_the_file(tmp_path):
    rng = np.random.default_rng(0)
    weights, biases = _network(rng)
    mean, std = rng.normal(size=78), rng.uniform(0.5, 2.0, 78)
    policy = ExportedPolicy(weights, biases, ["tanh", "relu", "identity"], 4, "clip", mean, std, 5.0)
    obs = rng.normal(scale=4.0, size=(7, 78))
    z = np.clip((obs - mean) / std, -5.0, 5.0)
    z = np.maximum(np.tanh(z @ weights[0].T + biases[0]) @ weights[1].T + biases[1], 0.0)
    expected = np.clip((z @ weights[2].T + biases[2])[:, :4], -1.0, 1.0)
    np.testing.assert_allclose(policy.actions(obs), expected, rtol=1e-12)
    assert np.any(np.abs(expected) == 1.0) and np.any(np.abs(expected) < 1.0)  # the clip is exercised
    tanh = ExportedPolicy(weights, biases, ["tanh", "relu", "identity"], 4, "tanh", mean, std, 5.0)
    np.testing.assert_allclose(tanh.actions(obs), np.tanh((z @ weights[2].T + biases[2])[:, :4]), rtol=1e-12)
    with_options = ExportedPolicy(weights, biases, ["tanh", "relu", "identity"], 4, "clip", mean, std, 5.0, {"a": 1})
    file = with_options.save(tmp_path)
    assert file == tmp_path / EXPORT_FILE and has_export(tmp_path) and has_export(file)
    loaded = ExportedPolicy.load(tmp_path)
    np.testing.assert_array_equal(loaded.actions(obs), policy.actions(obs))
    assert loaded.env_options == {"a": 1} and loaded.predict(obs[0])[0].shape == (4,)
    assert loaded.predict(obs)[0].dtype == np.float32


def test_bad_networks_are_refused_naming_what_is_wrong():
    rng = np.random.default_rng(1)
    weights, biases = _network(rng)
    acts = ["tanh", "tanh", "identity"]
    with pytest.raises(ValueError, match="as many"):
        ExportedPolicy(weights, biases[:2], acts, 4)
    with pytest.raises(ValueError, match="unknown activations"):
        ExportedPolicy(weights, biases, ["tanh", "gelu", "identity"], 4)
    with pytest.raises(ValueError, match="layer 2 takes 16 inputs, layer 1 gives 8"):
        ExportedPolicy([weights[0], weights[2], weights[1]], [biases[0], biases[2], biases[1]], acts, 4)
    with pytest.raises(ValueError, match="action_size"):
        ExportedPolicy(weights, biases, acts, 9)
    with pytest.raises(ValueError, match="output must be"):
        ExportedPolicy(weights, biases, acts, 4, "softmax")
    with pytest.raises(ValueError, match="obs_std"):
        ExportedPolicy(weights, biases, acts, 4, obs_std=np.zeros(78))
    bad = [w.copy() for w in weights]
    bad[0][0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ExportedPolicy(bad, biases, acts, 4)
    with pytest.raises(ValueError, match=r"shape \(K, 78\)"):
        ExportedPolicy(weights, biases, acts, 4).actions(np.zeros((2, 77)))


def test_a_run_folder_with_an_export_is_scored_like_the_network_it_holds(tmp_path):
    rng = np.random.default_rng(2)
    weights, biases = _network(rng)
    weights[-1] *= 0.01  # a small residual on the law
    residual = {"action_mode": "residual"}
    ExportedPolicy(weights, biases, ["tanh", "tanh", "identity"], 4, env_kwargs=residual).save(tmp_path)
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"algo": "mappo", "env_kwargs": {"action_mode": "residual"}}))
    policy, _name, options, team = resolve_policy(str(tmp_path))
    assert isinstance(policy, ExportedPolicy) and options["action_mode"] == "residual" and not team
    scenario = EvalScenario("x", {"max_cycles": 60}, (3, 4))
    scored = [e["cost"] for e in rollout_scenario(policy, scenario, options).episodes]
    direct = ExportedPolicy(weights, biases, ["tanh", "tanh", "identity"], 4)
    assert scored == [e["cost"] for e in rollout_scenario(direct, scenario, {"action_mode": "residual"}).episodes]
    ExportedPolicy(*_network(rng, (50, 8, 4)), ["tanh", "identity"], 4).save(tmp_path / "x.npz")
    (tmp_path / "x.npz").rename(tmp_path / EXPORT_FILE)
    with pytest.raises(ValueError, match="takes 50 inputs"):
        resolve_policy(str(tmp_path))


def test_the_cli_scores_an_rllib_run_from_its_export_where_ray_is_missing(tmp_path):
    """``quadform eval --policy <RLlib run folder>`` without Ray: the run's exported actor is
    loaded (the RLlib loader is registered only where Ray is installed); a checkpoint without an
    export still says what to install."""
    import argparse
    import importlib.util
    import shutil
    from pathlib import Path

    from quadform_env.cli import _policy

    if importlib.util.find_spec("ray") is not None:
        pytest.skip("Ray is installed here: the RLlib loader reads the checkpoint")
    run = Path(__file__).resolve().parents[1] / "training" / "results" / "rllib_ppo_residual_s0"
    policy, _, options, team = _policy(argparse.Namespace(policy=str(run), action_mode="snap"))
    assert isinstance(policy, ExportedPolicy) and options["action_mode"] == "residual" and not team
    bare = tmp_path / "bare"
    shutil.copytree(run / "checkpoint", bare / "checkpoint")
    with pytest.raises(ValueError, match=r"needs Ray RLlib, pip install -e '\.\[rllib\]'"):
        _policy(argparse.Namespace(policy=str(bare), action_mode="snap"))
