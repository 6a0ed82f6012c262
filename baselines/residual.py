r"""A learned residual on top of an analytic law: the policy that :mod:`training.ars` trains.

The base law B (any built-in policy of :mod:`baselines.loading`, e.g. ``tuned-integral:robust``)
acts from the observation as it does alone; a linear map of the normalised features, squashed,
is added to its normalised action (``snap`` mode):

.. math::

    a_i = \mathrm{clip}_{[-1, 1]}\big(a^B_i + ρ \tanh(W φ_i)\big), \qquad
    φ_i = \mathrm{clip}_{[-5, 5]}\big((x_i − μ) ⊘ σ\big),

with features x_i of one of two kinds (``features``):

- ``errors`` (default): x_i = (C_i/K_i, Z_i), the follower's mean consensus error of every flat
  quantity (14: position, velocity, acceleration, jerk [m, m/s, m/s², m/s³], yaw [rad], yaw rate
  [rad/s]; :func:`~quadform_env.control.consensus.consensus_error`, K_i its link weight, 0 where
  every link is down) — what the law itself feeds back — and, for a base law with integral action,
  its accumulator Z_i (3,) [m s]: F = 17;
- ``observation``: x_i = (o_i, Z_i), the whole observation o_i (D,) and Z_i: F = D + 3;

μ, σ (F,) the feature statistics of the
base law's own rollouts on training seeds (frozen with the policy); W (4, F) the learned weights
and ρ the ``residual_scale`` (a fraction of the limits ℓ, so the residual snap is at most ρ s_max).
W = 0 is exactly the base law. There is no bias: a constant snap offset α¹ ε moves the
steady slot error by ε (:mod:`quadform_env.task.task`), so the residual can only respond to
deviations of the features from their base-law mean.

A *population* of P policies shares one base law: W of shape (P, 4, F) acts on P teams of N
followers at once (the rows of ``predict`` are team-major, row = team N + follower), so one
batched rollout scores P weight vectors on the same scenario (what random search needs).

Saved as ``policy.npz`` (plain arrays, no pickle) beside a ``config.yaml`` naming the base law.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from quadform_env.control.consensus import mean_consensus

from .consensus import _layout_for, predict_agents

#: The kinds of features (module docstring).
FEATURE_KINDS = ("errors", "observation")
#: Largest |normalised feature| (as SB3's ``VecNormalize`` clips observations).
FEATURE_CLIP = 5.0
#: Floor of a feature's standard deviation (a constant feature then normalises to 0).
STD_FLOOR = 1e-6


class ResidualPolicy:
    """Base law plus a learned linear residual (see the module docstring).

    Args:
        base: the base law (``predict`` protocol, snap mode); a ``bind(task)`` and an
            ``accumulator`` property are used when it has them.
        weights: W, (4, F) or a population (P, 4, F).
        feature_mean, feature_std: μ and σ, (F,) each (σ > 0).
        residual_scale: ρ > 0.
        base_name: the base law's name (recorded in saved policies).
        followers: N, the followers per team (needed for a population).
        features: ``errors`` or ``observation`` (module docstring).
    """

    def __init__(
        self,
        base,
        weights,
        feature_mean,
        feature_std,
        residual_scale: float = 0.1,
        base_name: str = "",
        followers: int | None = None,
        features: str = "errors",
    ) -> None:
        if features not in FEATURE_KINDS:
            raise ValueError(f"features must be one of {list(FEATURE_KINDS)}, got {features!r}")
        self.features = features
        self._degree = None
        self.base = base
        self.base_name = base_name
        self.weights = np.asarray(weights, dtype=np.float64)
        if self.weights.ndim not in (2, 3) or self.weights.shape[-2] != 4:
            raise ValueError(f"weights must have shape (4, F) or (P, 4, F), got {self.weights.shape}")
        features = self.weights.shape[-1]
        self.feature_mean = np.asarray(feature_mean, dtype=np.float64)
        self.feature_std = np.asarray(feature_std, dtype=np.float64)
        for name, value in (("feature_mean", self.feature_mean), ("feature_std", self.feature_std)):
            if value.shape != (features,) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be {features} finite numbers (the weights' F), got shape {value.shape}")
        if np.any(self.feature_std <= 0):
            raise ValueError("feature_std must be > 0")
        if not np.all(np.isfinite(self.weights)):
            raise ValueError("weights must be finite")
        self.residual_scale = float(residual_scale)
        if not (np.isfinite(self.residual_scale) and self.residual_scale > 0):
            raise ValueError(f"residual_scale must be a finite number > 0, got {residual_scale!r}")
        if self.weights.ndim == 3 and not (isinstance(followers, int) and followers >= 1):
            raise ValueError("a population of weights (P, 4, F) needs followers (N per team)")
        self.followers = followers

    @property
    def population(self) -> int | None:
        """P for a population of weights, None for one policy."""
        return self.weights.shape[0] if self.weights.ndim == 3 else None

    def bind(self, task) -> None:
        """Let the base law adopt ``task`` (the scorer calls this before each scenario)."""
        self._degree = task.scenario.topology.max_degree
        bind = getattr(self.base, "bind", None)
        if callable(bind):
            bind(task)

    @staticmethod
    def feature_count(features: str, observation_size: int, base) -> int:
        """F for ``features`` on observations of ``observation_size`` under ``base``."""
        own = 14 if features == "errors" else observation_size
        return own + (3 if hasattr(base, "accumulator") else 0)

    def raw_features(self, obs: np.ndarray) -> np.ndarray:
        """x: (K, F) for observations (K, D), after the base law acted on them."""
        if self.features == "errors":
            errors, _, linked = mean_consensus(_layout_for(obs.shape[-1], self._degree).unpack(obs)[0])
            own = np.where(linked[:, None], errors, 0.0)
        else:
            own = obs
        accumulator = getattr(self.base, "accumulator", None)
        if accumulator is None:
            return own
        return np.concatenate([own, accumulator.reshape(obs.shape[0], -1)], axis=-1)

    def residual(self, obs: np.ndarray) -> np.ndarray:
        """ρ tanh(W φ), (K, 4), for observations (K, D) (the base law must have acted on them)."""
        x = self.raw_features(obs)
        if x.shape[-1] != self.weights.shape[-1]:
            raise ValueError(f"the policy takes {self.weights.shape[-1]} features, the observations give {x.shape[-1]}")
        phi = np.clip((x - self.feature_mean) / self.feature_std, -FEATURE_CLIP, FEATURE_CLIP)
        if self.weights.ndim == 2:
            z = phi @ self.weights.T
        else:
            p, n = self.weights.shape[0], self.followers
            if phi.shape[0] != p * n:
                raise ValueError(
                    f"a population of {p} policies acts on {p} teams of {n}: {p * n} rows, got {phi.shape[0]}"
                )
            z = np.einsum("pnf,pof->pno", phi.reshape(p, n, -1), self.weights).reshape(p * n, 4)
        return self.residual_scale * np.tanh(z)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """SB3's protocol: actions (K, 4) for observations (K, D), (4,) for (D,), or a PettingZoo
        dict ``{agent: action}`` for ``{agent: observation}``."""
        if isinstance(observation, dict):
            return predict_agents(self.predict, observation, state, episode_start)
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs[None] if single else obs
        base, state = self.base.predict(obs, state, episode_start, deterministic=True)
        actions = np.clip(np.asarray(base, dtype=np.float64) + self.residual(obs), -1.0, 1.0)
        return (actions[0] if single else actions), state

    # ----------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write W, μ, σ and ρ to ``path`` (``.npz``; one policy, not a population)."""
        if self.weights.ndim != 2:
            raise ValueError("save one policy, not a population")
        path = Path(path)
        np.savez(
            path,
            weights=self.weights,
            feature_mean=self.feature_mean,
            feature_std=self.feature_std,
            residual_scale=np.float64(self.residual_scale),
            features=np.str_(self.features),
        )
        return path

    @classmethod
    def load(cls, path: str | Path, base, base_name: str = "") -> ResidualPolicy:
        """The policy saved at ``path`` on top of ``base``; a file that is not one raises
        ``ValueError`` naming it."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in ("weights", "feature_mean", "feature_std", "residual_scale", "features")}
        except (OSError, ValueError, KeyError) as error:
            raise ValueError(f"{path} is not a saved residual policy: {error}") from None
        return cls(
            base,
            arrays["weights"],
            arrays["feature_mean"],
            arrays["feature_std"],
            float(arrays["residual_scale"]),
            base_name,
            features=str(arrays["features"]),
        )

    def __repr__(self) -> str:
        shape = "x".join(str(s) for s in self.weights.shape)
        return (
            f"ResidualPolicy(base={self.base_name or self.base!r}, {self.features} features, weights {shape}, "
            f"rho={self.residual_scale})"
        )


__all__ = ["FEATURE_CLIP", "FEATURE_KINDS", "ResidualPolicy"]
