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

    ``infos`` holds arrays: the per-follower metrics (B, N), ``follower_rewards`` (B, N) (each
    follower's own reward; the reward is their mean) and ``termination`` (B,), the
    :class:`~quadform_env.sim.team.Termination` bits (:meth:`describe` names them).
    ``num_followers`` is N; observations are (B, N D) and actions (B, A N) (A = 4, or 6 and 10
    in the ``gains`` and ``setpoint`` modes), follower ``i``'s entries at ``[:, i D : (i + 1) D]``
    and ``[:, i A : (i + 1) A]``. Observations are float32 unless ``observation_dtype="float64"``.
    Actions must have exactly the shape of ``action_space``; stepping before :meth:`reset`
    raises ``RuntimeError``.

    Autoreset (``autoreset_mode``, an :class:`~gymnasium.vector.AutoresetMode` or its value;
    ``metadata["autoreset_mode"]`` tells which), as Gymnasium's ``SyncVectorEnv`` does it:

    * ``NEXT_STEP`` (default): the step after a team's episode ends resets it (its action is
      ignored) and returns its first observation with reward 0 and both flags False.
    * ``SAME_STEP``: the step in which a team's episode ends returns its reward and flags, the
      first observation of its next episode, and in ``infos`` the episode's last observation
      ``infos["final_obs"]`` (an object array (B,): the (N D,) observation of a team that
      ended, ``None`` for the others; mask ``infos["_final_obs"]``) and its last infos
      ``infos["final_info"]`` (the keys above as arrays (B, …), zero for the teams that go on,
      each with its mask ``"_" + key``; mask ``infos["_final_info"]``). The other ``infos``
      describe the returned observations (``time_s`` 0 and ``termination`` 0 for a new
      episode); ``follower_rewards`` are the step's, whose mean is the reward.

    ``gymnasium.make_vec(id, num_envs=B, autoreset_mode=AutoresetMode.SAME_STEP)`` passes it
    through (``vector_kwargs`` are for Gymnasium's own vector envs and refused by its
    ``vector_entry_point`` route).

    ``pickle`` and ``copy.deepcopy`` copy the full state of all B teams, mid-episode included:
    the pending autoresets and the random generator (initial states, disturbances' per-step
    draws), so the copy goes on bit for bit like the original under the same actions.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self, num_envs: int = 1, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **options
    ) -> None:
        self.autoreset_mode = check_autoreset_mode(autoreset_mode)
        self.metadata = dict(self.metadata, autoreset_mode=self.autoreset_mode)
        options.setdefault("observation_dtype", "float32")
        self.task = build_task(batch_size=check_count(num_envs, "num_envs"), **options)
        self.observation_dtype = self.task.observation_dtype
        self.num_envs = self.task.batch_size
        n = self.num_followers = self.task.num_followers
        self.single_observation_space = observation_space(self.task, self.observation_dtype, repeat=n)
        self.single_action_space = gymnasium.spaces.Box(-1.0, 1.0, (self.task.action_size * n,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._np_random = None
        self._locate = follower_locator(n, flat=True, size=self.task.action_size)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if isinstance(seed, (list, tuple)):  # one seed per team
            if len(seed) != self.num_envs:
                raise ValueError(f"seed must hold one seed per sub-env ({self.num_envs}), got {len(seed)}")
            seeds = [check_seed(s, f"seed[{k}]") for k, s in enumerate(seed)]
            if any(s is None for s in seeds):  # Gymnasium: a list of None is no seed
                if any(s is not None for s in seeds):
                    raise ValueError("seed must hold an int >= 0 for every sub-env, or None for all")
                seeds = None
            first = None if seeds is None else seeds[0]
        else:
            seeds = first = check_seed(seed)  # an int >= 0 or None: True is not the seed 1
        if first is not None or self._np_random is None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(first)
        obs = self.task.reset(seeds)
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
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            return self._same_step(obs, follower_rewards, terminated, truncated)
        if self._autoreset.any():
            obs = self.task.reset(teams=self._autoreset, out=obs)
            follower_rewards[self._autoreset] = 0.0
            terminated[self._autoreset] = False
            truncated[self._autoreset] = False
        self._follower_rewards = follower_rewards
        rewards = follower_rewards.mean(axis=1)
        self._autoreset = terminated | truncated
        return self._published(obs), rewards, terminated, truncated, self._infos()

    def _same_step(self, obs, follower_rewards, terminated, truncated):
        """The rest of a ``SAME_STEP`` step: the teams that ended are reset now, their last
        observation and infos go into ``final_obs`` and ``final_info``."""
        self._follower_rewards = follower_rewards
        rewards = follower_rewards.mean(axis=1)
        ended = terminated | truncated
        if not ended.any():
            return self._published(obs), rewards, terminated, truncated, self._infos()
        final_info = {}
        for key, value in self._infos().items():
            kept = np.zeros_like(value)
            kept[ended] = value[ended]
            final_info[key], final_info["_" + key] = kept, ended.copy()
        final_obs = np.full(self.num_envs, None, dtype=object)
        last = self._published(obs)
        for team in np.flatnonzero(ended):
            final_obs[team] = last[team].copy()  # the reset writes its rows into obs
        obs = self.task.reset(teams=ended, out=obs)
        infos = self._infos()
        infos.update(final_obs=final_obs, _final_obs=ended.copy(), final_info=final_info, _final_info=ended.copy())
        return self._published(obs), rewards, terminated, truncated, infos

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


#: The autoreset modes :class:`FormationVectorEnv` implements.
AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def check_autoreset_mode(value) -> AutoresetMode:
    """``value`` (an :class:`~gymnasium.vector.AutoresetMode` or its value, e.g. ``"SameStep"``)
    as a mode of :data:`AUTORESET_MODES`, or ``ValueError`` naming ``autoreset_mode``."""
    names = ", ".join(f"AutoresetMode.{mode.name} ({mode.value!r})" for mode in AUTORESET_MODES)
    try:
        mode = value if isinstance(value, AutoresetMode) else AutoresetMode(value)
    except (ValueError, TypeError):
        raise ValueError(f"unknown autoreset_mode {value!r}; choose {names}") from None
    if mode not in AUTORESET_MODES:
        raise ValueError(f"autoreset_mode {mode} is not supported; choose {names}")
    return mode
