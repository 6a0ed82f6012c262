"""Gymnasium vector environment: B teams stepped in one batched call (``gymnasium.make_vec``)."""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from quadform_env._validation import check_count, check_seed
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task
from quadform_env.task.task import check_actions, follower_locator

from .spaces import observation_space


class FormationVectorEnv(VectorEnv):
    """``num_envs`` teams of :class:`~quadform_env.envs.gym_team.FormationTeamEnv`, stepped
    together (one physics call for all B (N + 1) quadrotors).

    Autoreset follows Gymnasium's ``NEXT_STEP`` mode: the step after a team's episode ends
    resets it (its action is ignored) and returns its first observation with reward 0.
    ``infos`` holds arrays: the per-follower metrics (B, N), ``follower_rewards`` (B, N) (each
    follower's own reward; the reward is their mean) and ``termination`` (B,), the
    :class:`~quadform_env.sim.team.Termination` bits (:meth:`describe` names them).
    Observations are float32 unless ``observation_dtype="float64"``. Actions must have exactly the shape
    (B, 4 N) of ``action_space``; stepping before :meth:`reset` raises ``RuntimeError``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, **options) -> None:
        options.setdefault("observation_dtype", "float32")
        self.task = build_task(batch_size=check_count(num_envs, "num_envs"), **options)
        self.observation_dtype = self.task.observation_dtype
        self.num_envs = self.task.batch_size
        n = self.task.num_followers
        self.single_observation_space = observation_space(self.task, self.observation_dtype, repeat=n)
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, (self.task.action_size * n,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._np_random = None
        self._locate = follower_locator(n, flat=True, size=self.task.action_size)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if isinstance(seed, (list, tuple)):  # one seed per team: the batch draws from the first
            if not seed:
                raise ValueError("seed must be an int >= 0, None or a non-empty list of them, got []")
            seeds = [check_seed(s, f"seed[{k}]") for k, s in enumerate(seed)]
            seed = seeds[0]
        else:
            seed = check_seed(seed)  # an int >= 0 or None: True is not the seed 1
        if seed is not None or self._np_random is None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(seed)
        obs = self.task.reset(self._np_random)
        self._autoreset[:] = False
        self._follower_rewards = np.zeros((self.num_envs, self.task.num_followers))
        return self._published(obs), self._infos()

    def step(self, actions):
        if self._np_random is None:
            raise RuntimeError("call reset() before step()")
        b, n = self.num_envs, self.task.num_followers
        size = self.task.action_size
        array = check_actions(actions, (b, size * n), "actions", self._locate)
        result = self.task.step_checked(array.reshape(b, n, size))
        follower_rewards = result.rewards  # the task's fresh array: ours to change
        terminated, truncated = result.terminated.copy(), result.truncated.copy()
        obs = result.observations
        if self._autoreset.any():
            obs = self.task.reset(self._np_random, teams=self._autoreset)
            follower_rewards[self._autoreset] = 0.0
            terminated[self._autoreset] = False
            truncated[self._autoreset] = False
        self._follower_rewards = follower_rewards
        rewards = follower_rewards.mean(axis=1)
        self._autoreset = terminated | truncated
        return self._published(obs), rewards, terminated, truncated, self._infos()

    def _published(self, obs: np.ndarray) -> np.ndarray:
        return obs.reshape(self.num_envs, -1)

    def _infos(self) -> dict:
        infos = dict(self.task.step_infos())
        infos["termination"] = infos["termination"].astype(np.int64)
        infos["follower_rewards"] = self._follower_rewards
        return infos

    @staticmethod
    def describe(termination_bits: int) -> str:
        """Reason text for an entry of ``infos["termination"]``."""
        return Termination(int(termination_bits)).describe()
