"""Trivial reference policies with SB3's ``predict`` protocol: zero and uniform random."""

from __future__ import annotations

import numpy as np


class ZeroPolicy:
    """Always zero: in ``snap`` mode the followers drift with what they have; in
    ``residual`` mode this *is* the reference baseline."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if isinstance(observation, dict):
            return {agent: np.zeros(4) for agent in observation}, state
        obs = np.asarray(observation)
        return np.zeros(obs.shape[:-1] + (4,)), state

    def __repr__(self) -> str:
        return "ZeroPolicy()"


class RandomPolicy:
    """Uniform actions in [−1, 1]⁴, seeded."""

    def __init__(self, seed: int | None = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if isinstance(observation, dict):
            return {agent: self.rng.uniform(-1.0, 1.0, 4) for agent in observation}, state
        obs = np.asarray(observation)
        return self.rng.uniform(-1.0, 1.0, obs.shape[:-1] + (4,)), state

    def __repr__(self) -> str:
        return "RandomPolicy()"
