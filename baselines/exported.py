r"""A trained policy network exported to plain arrays, scored without the library that trained it.

Policies trained by other libraries (RLlib, BenchMARL) need those libraries, each in its own
virtual environment, to load their checkpoints. Their training scripts also write the policy's
deterministic forward pass to ``policy_export.npz`` in the run folder (:meth:`ExportedPolicy.save`), and
:class:`ExportedPolicy` evaluates it with numpy, so ``quadform eval`` and the leaderboard score
every run in one environment. The forward pass, for observations x (K, D):

.. math::

    z_0 = \mathrm{clip}\big((x − μ) / σ, −c, c\big), \qquad
    z_{l+1} = f_l(W_l z_l + b_l), \qquad
    a = \mathrm{out}\big(z_L[:, :A]\big),

with μ, σ, c the observation normaliser's frozen statistics and clip (or μ = 0, σ = 1, c = ∞
without one), f_l each layer's activation (``tanh``, ``relu`` or ``identity``), A the action
size (the last layer may also emit log standard deviations, dropped) and ``out`` the
deterministic action of the policy's distribution: ``clip`` (a Gaussian's mean, clipped to
[−1, 1]) or ``tanh`` (a tanh-Gaussian's tanh(loc)). Each exporter is tested against its
library's own deterministic action.

The file holds ``W_l`` as ``weight_<l>`` (out, in), ``b_l`` as ``bias_<l>``, the activations,
the statistics, ``output``, ``action_size`` and the run's env options (``env_kwargs``, JSON).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .consensus import predict_agents

#: The file name of an exported policy in a run folder.
EXPORT_FILE = "policy_export.npz"
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda z: np.maximum(z, 0.0), "identity": lambda z: z}
#: The names of :data:`ACTIVATIONS` by the class names of torch's activation modules (for exporters).
TORCH_ACTIVATIONS = {"Tanh": "tanh", "ReLU": "relu"}
OUTPUTS = ("clip", "tanh")


class ExportedPolicy:
    """The exported forward pass of the module docstring, with SB3's ``predict`` protocol.

    Args:
        weights: L arrays W_l (out_l, in_l), in_0 = D and in_{l+1} = out_l.
        biases: L arrays b_l (out_l,).
        activations: L names of :data:`ACTIVATIONS`, one after each layer.
        action_size: A ≤ out_{L−1}.
        output: ``clip`` or ``tanh`` (:data:`OUTPUTS`).
        obs_mean, obs_std: (D,) normaliser statistics (σ > 0), or None for none.
        obs_clip: c, the bound of the normalised observations (∞ for none).
        env_kwargs: the env options the policy was trained with (``action_mode`` …).
    """

    def __init__(
        self,
        weights,
        biases,
        activations,
        action_size: int,
        output: str = "clip",
        obs_mean=None,
        obs_std=None,
        obs_clip: float = np.inf,
        env_kwargs: dict | None = None,
    ) -> None:
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        self.activations = [str(a) for a in activations]
        if not self.weights or not (len(self.weights) == len(self.biases) == len(self.activations)):
            raise ValueError(
                f"weights, biases and activations must be as many (one per layer, at least one), got "
                f"{len(self.weights)}, {len(self.biases)} and {len(self.activations)}"
            )
        unknown = sorted(set(self.activations) - set(ACTIVATIONS))
        if unknown:
            raise ValueError(f"unknown activations {unknown}; choose from {sorted(ACTIVATIONS)}")
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            if w.ndim != 2 or b.shape != (w.shape[0],):
                raise ValueError(f"layer {k}: weight (out, in) and bias (out,) expected, got {w.shape} and {b.shape}")
            if k and w.shape[1] != self.weights[k - 1].shape[0]:
                raise ValueError(
                    f"layer {k} takes {w.shape[1]} inputs, layer {k - 1} gives {self.weights[k - 1].shape[0]}"
                )
            if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
                raise ValueError(f"layer {k}: weights and biases must be finite")
        self.input_size = self.weights[0].shape[1]
        self.action_size = int(action_size)
        if not 1 <= self.action_size <= self.weights[-1].shape[0]:
            raise ValueError(f"action_size must be in 1 … {self.weights[-1].shape[0]}, got {action_size!r}")
        if output not in OUTPUTS:
            raise ValueError(f"output must be one of {list(OUTPUTS)}, got {output!r}")
        self.output = output
        d = self.input_size
        self.obs_mean = np.zeros(d) if obs_mean is None else np.asarray(obs_mean, dtype=np.float64)
        self.obs_std = np.ones(d) if obs_std is None else np.asarray(obs_std, dtype=np.float64)
        if self.obs_mean.shape != (d,) or self.obs_std.shape != (d,):
            raise ValueError(
                f"obs_mean and obs_std must have shape ({d},), got {self.obs_mean.shape}, {self.obs_std.shape}"
            )
        if not (np.all(np.isfinite(self.obs_mean)) and np.all(np.isfinite(self.obs_std)) and np.all(self.obs_std > 0)):
            raise ValueError("obs_mean must be finite and obs_std finite and > 0")
        self.obs_clip = float(obs_clip)
        if not self.obs_clip > 0:
            raise ValueError(f"obs_clip must be > 0 (inf for none), got {obs_clip!r}")
        self.env_options = dict(env_kwargs or {})

    @classmethod
    def load(cls, path) -> ExportedPolicy:
        """From an exported file, or a run folder holding :data:`EXPORT_FILE`."""
        path = Path(path)
        if path.is_dir():
            path = path / EXPORT_FILE
        if not path.is_file():
            raise FileNotFoundError(f"no exported policy at {path}")
        with np.load(path, allow_pickle=False) as data:
            layers = len(data["activations"])
            missing = [k for k in ("action_size", "output", "obs_mean", "obs_std", "obs_clip") if k not in data]
            if missing:
                raise ValueError(f"{path} is not an exported policy: it has no {missing}")
            return cls(
                [data[f"weight_{k}"] for k in range(layers)],
                [data[f"bias_{k}"] for k in range(layers)],
                data["activations"].tolist(),
                int(data["action_size"]),
                str(data["output"]),
                data["obs_mean"],
                data["obs_std"],
                float(data["obs_clip"]),
                json.loads(str(data["env_kwargs"])) if "env_kwargs" in data else {},
            )

    def save(self, path) -> Path:
        """Write the policy (module docstring) to ``path`` (a folder gets :data:`EXPORT_FILE`);
        returns the file."""
        path = Path(path)
        if path.is_dir():
            path = path / EXPORT_FILE
        layers = {f"weight_{k}": w for k, w in enumerate(self.weights)}
        layers |= {f"bias_{k}": b for k, b in enumerate(self.biases)}
        np.savez(
            path,
            **layers,
            activations=np.array(self.activations),
            action_size=np.array(self.action_size),
            output=np.array(self.output),
            obs_mean=self.obs_mean,
            obs_std=self.obs_std,
            obs_clip=np.array(self.obs_clip),
            env_kwargs=np.array(json.dumps(self.env_options)),
        )
        return path

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """The deterministic actions (K, A) for observations (K, D)."""
        if obs.ndim != 2 or obs.shape[1] != self.input_size:
            raise ValueError(f"observations must have shape (K, {self.input_size}), got {obs.shape}")
        z = np.clip((obs - self.obs_mean) / self.obs_std, -self.obs_clip, self.obs_clip)
        for w, b, name in zip(self.weights, self.biases, self.activations, strict=True):
            z = ACTIVATIONS[name](z @ w.T + b)
        mean = z[:, : self.action_size]
        return np.tanh(mean) if self.output == "tanh" else np.clip(mean, -1.0, 1.0)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (K, A) float32 for observations (K, D), (A,) for (D,), or a PettingZoo dict."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        actions = self.actions(obs[None] if single else obs).astype(np.float32)
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        sizes = [self.input_size] + [w.shape[0] for w in self.weights]
        return f"ExportedPolicy({'-'.join(map(str, sizes))}, {'/'.join(self.activations)}, output={self.output})"


def has_export(path) -> bool:
    """Whether ``path`` is an exported policy file or a run folder that holds one."""
    path = Path(path)
    return (path / EXPORT_FILE).is_file() if path.is_dir() else path.name == EXPORT_FILE and path.is_file()


__all__ = ["ACTIVATIONS", "EXPORT_FILE", "OUTPUTS", "TORCH_ACTIVATIONS", "ExportedPolicy", "has_export"]
