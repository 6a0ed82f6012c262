"""Trivial reference policies with SB3's ``predict`` protocol: zero and uniform random."""

from __future__ import annotations

import numpy as np


class ZeroPolicy:
    """Always zero: in ``snap`` mode the followers drift with what they have; in the
    ``residual``, ``gains`` and ``setpoint`` modes this *is* the reference baseline.

    Args:
        action_size: entries of one follower's action (4; 6 in ``gains``, 10 in ``setpoint`` mode).
    """

    def __init__(self, action_size: int = 4) -> None:
        self.action_size = int(action_size)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if isinstance(observation, dict):
            return {agent: np.zeros(self.action_size) for agent in observation}, state
        obs = np.asarray(observation)
        return np.zeros(obs.shape[:-1] + (self.action_size,)), state

    def __repr__(self) -> str:
        return "ZeroPolicy()"


class RandomPolicy:
    """Uniform actions in [−1, 1]⁴, seeded."""

    def __init__(self, seed: int | None = 0, action_size: int = 4) -> None:
        self.rng = np.random.default_rng(seed)
        self.action_size = int(action_size)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        if isinstance(observation, dict):
            return {agent: self.rng.uniform(-1.0, 1.0, self.action_size) for agent in observation}, state
        obs = np.asarray(observation)
        return self.rng.uniform(-1.0, 1.0, obs.shape[:-1] + (self.action_size,)), state

    def __repr__(self) -> str:
        return "RandomPolicy()"
