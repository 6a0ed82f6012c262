"""Stable-Baselines3 VecEnv in which every follower of B teams is one sub-environment, so one
policy is shared by all followers (parameter sharing)."""

from __future__ import annotations

import gymnasium
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from quadform_env._validation import check_count, check_seed
from quadform_env.task.config import build_task
from quadform_env.task.task import check_actions

from .spaces import observation_space


class NoNews(dict):
    """The info of a follower whose team goes on: an empty dict, read-only, and one object
    shared by all such followers of a step. Building 6 144 empty dicts a step took 0.5 ms of
    a 3.3 ms step of 1 024 teams; SB3 and its wrappers only read these infos (they write into
    the infos of finished episodes, which are dicts of their own). Copy one to change it:
    ``dict(info)``."""

    __slots__ = ()

    def _read_only(self, *args, **kwargs):
        raise TypeError(
            "the info of a follower whose team goes on is one empty dict shared by all of them, and "
            "read-only; copy it to change it: dict(info)"
        )

    __setitem__ = __delitem__ = __ior__ = clear = pop = popitem = setdefault = update = _read_only


#: The one :class:`NoNews` every step hands out.
NO_NEWS = NoNews()


class FormationVecEnv(VecEnv):
    """B teams × N followers = B N sub-environments, stepped in one batched call.

    Each sub-environment is one follower: its observation (D,) and its action (4,) (6 or 10 in the ``gains``
    and ``setpoint`` modes) as in the
    PettingZoo environment, its own reward. Sub-environment ``b N + i`` is follower ``i`` of
    team ``b``. A team's followers end their episodes together; the team is then reset at
    once (SB3's auto-reset): ``infos[k]["terminal_observation"]`` holds the last observation,
    ``infos[k]["TimeLimit.truncated"]`` tells truncation from termination, and
    ``infos[k]["termination"]`` the :class:`~quadform_env.sim.team.Termination` bits as an int
    (:func:`~quadform_env.task.task.termination_reason` names them). The infos of the followers
    whose team goes on are :data:`NO_NEWS`, one empty, read-only dict. Observations are float32
    unless ``observation_dtype="float64"``. Works under ``VecNormalize`` and ``VecMonitor``.

    Actions must have exactly the shape (B N, 4) (nothing is reshaped); stepping before
    :meth:`reset` raises ``RuntimeError``. Rewards are returned as float32; the task bounds
    every output by ``OUTPUT_BOUND`` (far inside float32's range), ending the episode of a
    team that exceeds it, so the cast never produces inf.

    ``pickle`` and ``copy.deepcopy`` copy the full state of all teams, mid-episode included,
    with the random generator of the resets (and of the disturbances' per-step draws): the
    copy goes on bit for bit like the original under the same actions.

    Args:
        num_teams: B.
        seed: seed of the initial-state sampler (``VecEnv.seed`` also works).
        team_reward: give every follower its team's mean reward (the score's cost, J = −mean
            follower return) instead of its own; the credit then matches the team objective.
        **options: as for :class:`~quadform_env.envs.FormationParallelEnv`.
    """

    def __init__(self, num_teams: int = 8, seed: int | None = None, team_reward: bool = False, **options) -> None:
        if not isinstance(team_reward, (bool, np.bool_)):
            raise TypeError(f"team_reward must be True or False, got {team_reward!r}")
        self.team_reward = bool(team_reward)
        options.setdefault("observation_dtype", "float32")
        self.task = build_task(batch_size=check_count(num_teams, "num_teams"), **options)
        self.observation_dtype = self.task.observation_dtype
        self.num_teams = self.task.batch_size
        self.num_followers = self.task.num_followers
        self.render_mode = None
        action_space = gymnasium.spaces.Box(-1.0, 1.0, (self.task.action_size,), np.float32)
        space = observation_space(self.task, self.observation_dtype)
        super().__init__(self.num_teams * self.num_followers, space, action_space)
        self._seed = check_seed(seed)  # the first reset's seed
        self._actions: np.ndarray | None = None
        self._was_reset = False

    def seed(self, seed: int | None = None) -> list:
        """Seed the next :meth:`reset` (SB3's ``VecEnv.seed``): ``seed`` an int >= 0 or None
        (a bool, a float or a negative int raise, naming it)."""
        return super().seed(check_seed(seed))

    def reset(self):
        seed, self._seed = (self._seeds[0] if self._seeds[0] is not None else self._seed), None
        self._reset_seeds()
        self._reset_options()
        obs = self.task.reset(seed)
        self._was_reset = True
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        if not self._was_reset:
            raise RuntimeError("call reset() before step()")
        size = self.task.action_size
        if type(actions) is np.ndarray and actions.shape == (self.num_envs, size):
            array = actions  # SB3's (B N, A) array; the task checks dtype and finiteness
        else:
            n = self.num_followers
            locate = lambda i: f"team {i[0] // n}, follower_{i[0] % n} entry {i[1]}"  # noqa: E731
            array = check_actions(actions, (self.num_envs, size), "actions", locate)
        self._actions = array.reshape(self.num_teams, self.num_followers, size)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        result = self.task.step(actions)
        b, n = self.num_teams, self.num_followers
        done_teams = result.terminated | result.truncated
        obs = result.observations
        infos = [NO_NEWS] * self.num_envs
        if done_teams.any():
            codes = {int(t): int(self.task.team.quantities.termination[t]) for t in np.flatnonzero(done_teams)}
            final = {team: obs[team].copy() for team in codes}  # the reset writes its rows into obs
            obs = self.task.reset(teams=done_teams, out=obs)
            for team, code in codes.items():
                truncated = bool(result.truncated[team])
                for i in range(n):
                    infos[team * n + i] = {
                        "terminal_observation": final[team][i],
                        "TimeLimit.truncated": truncated,
                        "termination": code,
                    }
        rewards = result.rewards
        if self.team_reward:
            rewards = np.repeat(rewards.mean(axis=1, keepdims=True), n, axis=1)
        # the task's guard bounds the rewards by OUTPUT_BOUND, so the float32 cast stays finite
        return obs.reshape(b * n, -1), rewards.reshape(-1).astype(np.float32), np.repeat(done_teams, n), infos

    def close(self) -> None:
        pass

    # SB3 calls these on sub-environments; every follower shares this object's attributes.
    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)
