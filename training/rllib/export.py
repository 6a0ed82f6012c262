"""Export a trained RLlib policy to plain arrays (:mod:`baselines.exported`), so the main
environment scores it without Ray.

Usage::

    python -m training.rllib.export RUN_FOLDER [RUN_FOLDER ...]

writes ``policy_export.npz`` into each run folder, from its final ``checkpoint/``.
``quadform train --backend rllib`` writes it at the end of every run. The exported forward pass
is the actor of :class:`~training.rllib.module.FormationPPOModule`: the actor encoder's layers
and the policy head's, in order, with their activations. The frozen statistics and clip of the
shared observation normaliser come first, and the action is the Gaussian's mean clipped to
[−1, 1], which is what :meth:`~training.rllib.policy.RLlibPolicy.predict` returns
deterministically. Needs the ``[rllib]`` extra.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from baselines.exported import TORCH_ACTIVATIONS, ExportedPolicy


def sequential_layers(modules) -> tuple[list, list, list[str]]:
    """Weights, biases and activations of the ``torch.nn.Linear`` layers among ``modules`` (in
    forward order), each followed by the activation module after it, or ``identity``."""
    import torch

    weights, biases, activations = [], [], []
    for module in modules:
        if isinstance(module, torch.nn.Linear):
            weights.append(module.weight.detach().double().numpy().copy())
            biases.append(module.bias.detach().double().numpy().copy())
            activations.append("identity")
        elif type(module).__name__ in TORCH_ACTIVATIONS:
            if not weights or activations[-1] != "identity":
                raise ValueError(f"an activation {type(module).__name__} without a linear layer before it")
            activations[-1] = TORCH_ACTIVATIONS[type(module).__name__]
        elif not list(module.children()) and any(True for _ in module.parameters(recurse=False)):
            raise ValueError(f"cannot export a {type(module).__name__} layer (linear layers and activations only)")
    return weights, biases, activations


def export_policy(policy, path) -> Path:
    """Write the actor of an :class:`~training.rllib.policy.RLlibPolicy` to ``path`` (a run
    folder or a file); returns the file."""
    module = policy.module
    encoder = getattr(module.encoder, "actor_encoder", None) or module.encoder.encoder  # shared layers
    weights, biases, activations = sequential_layers([*encoder.modules(), *module.pi.modules()])
    mean = std = None
    clip = np.inf
    if policy.normalizer is not None:
        from .normalizer import EPSILON

        mean, var, count = policy.normalizer.statistics()
        if count == 0:  # no observation seen yet (a run stopped before its first iteration): x / √(1 + ε)
            mean, var = np.zeros(weights[0].shape[1]), np.ones(weights[0].shape[1])
        std, clip = np.sqrt(var + EPSILON), float(policy.normalizer.clip)
    size = int(module.action_space.shape[0])
    exported = ExportedPolicy(weights, biases, activations, size, "clip", mean, std, clip, policy.env_options)
    return exported.save(path)


def export_run(run) -> Path:
    """Export the final checkpoint of an RLlib run folder into it."""
    from .policy import RLlibPolicy

    return export_policy(RLlibPolicy.load(run), Path(run))


def main(argv: list[str] | None = None) -> int:
    runs = sys.argv[1:] if argv is None else argv
    if not runs:
        print("usage: python -m training.rllib.export RUN_FOLDER [RUN_FOLDER ...]", file=sys.stderr)
        return 2
    for run in runs:
        try:
            print(export_run(run))
        except (ValueError, FileNotFoundError) as error:
            print(f"error: {run}: {error}", file=sys.stderr)
            return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
