"""A trained RLlib policy behind SB3's ``predict()``, so the standard suite scores it.

:class:`RLlibPolicy` holds the shared RLModule and the observation normaliser's statistics of
a checkpoint written by ``quadform train --backend rllib`` (or of a live algorithm during
training). ``quadform eval --policy <checkpoint or run folder>`` loads it through
:func:`baselines.evaluation.resolve_policy`, once :func:`register` has told it how.

A checkpoint folder is recognised by RLlib's ``rllib_checkpoint.json``; ours also holds
:data:`POLICY_FILE` (env id and env options of the run), and a run folder points to its final
``checkpoint/``. RLlib checkpoints contain pickles: load them only from sources you trust.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

POLICY_FILE = "quadform_policy.json"
RLLIB_MARKER = "rllib_checkpoint.json"


def checkpoint_folder(path: str | Path) -> Path | None:
    """The RLlib checkpoint folder that ``path`` names (itself, or a run folder's final
    ``checkpoint/``); ``None`` if ``path`` is neither."""
    path = Path(path)
    if (path / RLLIB_MARKER).is_file():
        return path
    if (path / "checkpoint" / RLLIB_MARKER).is_file():
        return path / "checkpoint"
    return None


def is_rllib_checkpoint(path: str | Path) -> bool:
    return checkpoint_folder(path) is not None


def _component_dir(checkpoint: Path, *candidates: str) -> Path | None:
    for candidate in candidates:
        if (checkpoint / candidate).is_dir():
            return checkpoint / candidate
    return None


class RLlibPolicy:
    """The shared RLModule of a run with SB3's ``predict()`` protocol.

    Args:
        module: the (single-agent) RLModule every follower uses.
        normalizer: the run's :class:`~training.rllib.normalizer.SharedObservationNormalizer`
            (its statistics are used frozen), or ``None`` if the run did not normalise.
        env_options: the env options the policy was trained with (``action_mode``, …).
    """

    def __init__(self, module, normalizer=None, env_options: dict | None = None) -> None:
        self.module = module
        self.normalizer = normalizer
        self.env_options = dict(env_options or {})

    @classmethod
    def load(cls, path: str | Path) -> RLlibPolicy:
        """From an RLlib checkpoint folder written by ``quadform train --backend rllib`` (or
        the run folder around it)."""
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ValueError(f"{path} is an RLlib checkpoint: loading it needs Ray RLlib, pip install -e '.[rllib]'")
        from ray.rllib.connectors.connector_pipeline_v2 import ConnectorPipelineV2
        from ray.rllib.core.rl_module.rl_module import RLModule

        from .envs import SHARED_MODULE
        from .normalizer import find_normalizer

        checkpoint = checkpoint_folder(path)
        if checkpoint is None:
            raise FileNotFoundError(f"{path} is not an RLlib checkpoint (no {RLLIB_MARKER}) nor a run folder with one")
        module_dir = checkpoint / "learner_group" / "learner" / "rl_module" / SHARED_MODULE
        if not module_dir.is_dir():
            raise FileNotFoundError(f"the checkpoint {checkpoint} has no RLModule {SHARED_MODULE!r} at {module_dir}")
        module = RLModule.from_checkpoint(module_dir.resolve())  # RLlib needs absolute paths
        normalizer = None
        connector_dir = _component_dir(checkpoint, "env_runner/env_to_module_connector", "env_to_module_connector")
        if connector_dir is not None:
            normalizer = find_normalizer(ConnectorPipelineV2.from_checkpoint(connector_dir.resolve()))
        options = {}
        if (checkpoint / POLICY_FILE).is_file():
            options = json.loads((checkpoint / POLICY_FILE).read_text()).get("env_kwargs", {})
        return cls(module, normalizer, options)

    @classmethod
    def from_algorithm(cls, algo, env_options: dict | None = None) -> RLlibPolicy:
        """The current policy of a live algorithm (weights of the env runners, merged statistics)."""
        import copy

        from .envs import SHARED_MODULE
        from .normalizer import find_normalizer

        module = copy.deepcopy(algo.get_module(SHARED_MODULE))
        runner = algo.env_runner_group.local_env_runner
        pipeline = getattr(runner, "_env_to_module", None) if runner is not None else None
        if find_normalizer(pipeline) is None:
            pipeline = algo.env_to_module_connector
        normalizer = find_normalizer(pipeline)
        return cls(module, copy.deepcopy(normalizer), env_options)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Actions (k, A) float32 in [−1, 1] for observations (k, D) (or one (D,))."""
        import torch
        from ray.rllib.core.columns import Columns

        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        if self.normalizer is not None:
            obs = self.normalizer.normalize(obs, update=False)
        with torch.no_grad():
            batch = {Columns.OBS: torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))}
            if deterministic:
                out = self.module.forward_inference(batch)
                dist = self.module.get_inference_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
                dist = dist.to_deterministic()
            else:
                out = self.module.forward_exploration(batch)
                dist = self.module.get_exploration_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
            actions = np.clip(dist.sample().numpy(), -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), state


def register() -> None:
    """Let :func:`baselines.loading.resolve_policy` (and so ``quadform eval`` and ``quadform
    video``) load RLlib checkpoints."""
    from baselines.loading import policy_options, register_policy_format

    def load(path, action_mode):
        policy = RLlibPolicy.load(path)
        return policy, {"action_mode": action_mode} | policy_options(policy.env_options), False

    register_policy_format("rllib", is_rllib_checkpoint, load)
