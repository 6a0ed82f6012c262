r"""Observation normalisation shared by every follower, as an RLlib env-to-module connector.

One running mean and variance over all followers' observations (as SB3's ``VecNormalize``
in the SB3 path; RLlib's own ``MeanStdFilter`` keeps one per agent id, which would give the
shared policy differently scaled inputs per follower). Each observation x ∈ ℝᴰ becomes

.. math::

    \hat x = \operatorname{clip}\big((x − μ) / \sqrt{σ² + ε},\ −c,\ c\big),

with μ, σ² the running mean and (population) variance per entry, ε = 1e-8 and c the clip
value (10). Before any data, μ = 0 and σ² = 1.

**Across env runners.** Each runner keeps the statistics last broadcast to it (the *base*)
and what it has seen since (the *delta*); it normalises with base ⊕ delta. RLlib's sync
after every training iteration calls :meth:`merge_states` on the central copy, which adds
every runner's delta to the base (Chan et al.'s parallel update), and broadcasts the result;
the deltas start again from zero. A checkpoint holds base and delta, so a restored run and
an evaluation see exactly the statistics that training used.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from ray.rllib.connectors.connector_v2 import ConnectorV2

EPSILON = 1e-8


def combine(a: tuple, b: tuple) -> tuple:
    """Merge two summaries ``(count, mean (D,), m2 (D,))``, m2 = Σ (x − mean)² (Chan et al.)."""
    na, mean_a, m2_a = a
    nb, mean_b, m2_b = b
    if nb == 0:
        return a
    if na == 0:
        return b
    n = na + nb
    delta = mean_b - mean_a
    return n, mean_a + delta * (nb / n), m2_a + m2_b + delta**2 * (na * nb / n)


def summarize(x: np.ndarray) -> tuple:
    """``(count, mean, m2)`` of the rows of ``x`` (k, D)."""
    mean = x.mean(axis=0)
    return x.shape[0], mean, ((x - mean) ** 2).sum(axis=0)


class SharedObservationNormalizer(ConnectorV2):
    """Env-to-module connector: one running mean/std for all followers (see the module docstring).

    Args:
        clip: c, the bound of the normalised entries.
        update: whether observations update the statistics (``False`` to freeze them).

    :meth:`normalize` works on arrays (k, D) and is what the batched env runner calls;
    ``__call__`` normalises the newest observation of every agent's episode, as RLlib's
    stock env runner requires (and writes it back into the episode, so the learner trains on
    what the policy saw).
    """

    def __init__(self, *, clip: float = 10.0, update: bool = True, **kwargs) -> None:
        super().__init__(**kwargs)
        if not clip > 0:
            raise ValueError(f"clip must be > 0, got {clip}")
        self.clip = float(clip)
        self.update = bool(update)
        self._size: int | None = None
        self._base: tuple = (0, None, None)
        self._delta: tuple = (0, None, None)

    # ------------------------------------------------------------------ spaces
    def recompute_output_observation_space(self, input_observation_space, input_action_space):
        def normalised(space):
            if not isinstance(space, gym.spaces.Box):
                raise TypeError(f"{type(self).__name__} normalises Box observations, got {space}")
            return gym.spaces.Box(-self.clip, self.clip, space.shape, np.float32)

        if isinstance(input_observation_space, gym.spaces.Dict):
            return gym.spaces.Dict({k: normalised(s) for k, s in input_observation_space.spaces.items()})
        return normalised(input_observation_space)

    # -------------------------------------------------------------- statistics
    def _zeros(self, size: int) -> tuple:
        return 0, np.zeros(size), np.zeros(size)

    def _ensure(self, size: int) -> None:
        if self._size is None:
            self._size = size
            self._base, self._delta = self._zeros(size), self._zeros(size)
        elif size != self._size:
            raise ValueError(f"observations have {size} entries, the normaliser was built for {self._size}")

    def statistics(self) -> tuple[np.ndarray, np.ndarray, int]:
        """``(mean (D,), variance (D,), count)`` that :meth:`normalize` uses now."""
        n, mean, m2 = combine(self._base, self._delta)
        if self._size is None or n == 0:
            size = self._size or 0
            return np.zeros(size), np.ones(size), 0
        return mean, m2 / n, int(n)

    def normalize(self, observations: np.ndarray, update: bool | None = None) -> np.ndarray:
        """Normalise ``observations`` (k, D) → float32 (k, D); first add them to the statistics
        if ``update`` (default: the constructor's ``update``)."""
        x = np.asarray(observations, dtype=np.float64)
        if x.ndim != 2:
            raise ValueError(f"observations must have shape (k, D), got {x.shape}")
        self._ensure(x.shape[1])
        if (self.update if update is None else update) and x.shape[0]:
            self._delta = combine(self._delta, summarize(x))
        mean, var, _ = self.statistics()
        out = (x - mean) / np.sqrt(var + EPSILON)
        return np.clip(out, -self.clip, self.clip, out=out).astype(np.float32)

    # -------------------------------------------------------- connector protocol
    def __call__(self, *, rl_module, batch, episodes, explore=None, persistent_data=None, **kwargs) -> Any:
        for sa_episode in self.single_agent_episode_iterator(episodes):
            obs = sa_episode.get_observations(indices=-1)
            sa_episode.set_observations(at_indices=-1, new_data=self.normalize(np.asarray(obs)[None])[0])
            sa_episode.observation_space = (
                self.observation_space[sa_episode.agent_id]
                if isinstance(self.observation_space, gym.spaces.Dict)
                else self.observation_space
            )
        return batch

    def get_state(self, components=None, *, not_components=None, **kwargs) -> dict:
        if self._size is None:
            return {"size": None, "clip": self.clip}
        return {
            "size": self._size,
            "clip": self.clip,
            "base": _summary_state(self._base),
            "delta": _summary_state(self._delta),
        }

    def set_state(self, state: dict) -> None:
        if not state or state.get("size") is None:
            return
        self._size = int(state["size"])
        self.clip = float(state["clip"])
        self._base = _summary_from(state["base"])
        self._delta = _summary_from(state["delta"])

    def merge_states(self, states: list[dict]) -> dict:
        """Add every runner's delta to this (central) copy's base; returns the merged state
        (its delta zero), which RLlib then broadcasts to the runners."""
        merged = combine(self._base, self._delta)
        for state in states:
            if state and state.get("size") is not None:
                self._ensure(int(state["size"]))
                merged = combine(merged, _summary_from(state["delta"]))
        if self._size is not None:
            self._base, self._delta = merged, self._zeros(self._size)
        return self.get_state()

    def reset_state(self) -> None:
        if self._size is not None:
            self._base, self._delta = self._zeros(self._size), self._zeros(self._size)


def _summary_state(summary: tuple) -> dict:
    n, mean, m2 = summary
    return {"count": int(n), "mean": np.asarray(mean, dtype=np.float64), "m2": np.asarray(m2, dtype=np.float64)}


def _summary_from(state: dict) -> tuple:
    return int(state["count"]), np.asarray(state["mean"], dtype=np.float64), np.asarray(state["m2"], dtype=np.float64)


def find_normalizer(pipeline) -> SharedObservationNormalizer | None:
    """The :class:`SharedObservationNormalizer` of an env-to-module pipeline (``None`` if it has none)."""
    if pipeline is None:
        return None
    for connector in getattr(pipeline, "connectors", []):
        if isinstance(connector, SharedObservationNormalizer):
            return connector
    return None
