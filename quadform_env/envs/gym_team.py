"""Gymnasium environment over the whole team (joint observation, joint action), for
single-agent algorithms."""

from __future__ import annotations

import gymnasium
import numpy as np

from quadform_env._validation import check_seed
from quadform_env.task.config import build_task
from quadform_env.task.task import check_actions, follower_locator

from .render import RENDER_MODES, TeamRenderingMixin
from .spaces import observation_space


class FormationTeamEnv(TeamRenderingMixin, gymnasium.Env):
    """The formation task as one Gymnasium environment: the team is the agent.

    Observation: the N followers' observations (see
    :class:`~quadform_env.envs.FormationParallelEnv`) concatenated, ``Box(low, high,
    (N D,), float32)`` (the follower's bounds tiled N times; ``observation_dtype="float64"``
    for float64). Action: the N followers'
    actions concatenated, ``Box(-1, 1, (4 N,), float32)`` (6 N or 10 N in the ``gains`` and
    ``setpoint`` modes). Reward: the mean of the
    followers' rewards. ``info`` holds the per-follower metrics as arrays and
    ``termination``, the :class:`~quadform_env.sim.team.Termination` bits as an int (0 if
    none; :func:`~quadform_env.task.task.termination_reason` names them), so that infos hold
    numbers only. Keyword options as for the PettingZoo
    environment; ``gymnasium.make("quadform/Formation-v0")`` builds it.

    The action must have exactly the shape (4 N,) (a (N, 4) array is refused, not reshaped).
    Stepping before :meth:`reset`, or after the episode ended, raises ``RuntimeError``.
    ``num_followers`` is N. Video: ``env.unwrapped.start_video(path)`` on ``gymnasium.make``'s
    env (see :meth:`~quadform_env.envs.render.TeamRenderingMixin.start_video`).

    ``pickle`` and ``copy.deepcopy`` (of this env or of ``gymnasium.make``'s wrapped one) copy
    the full state, mid-episode included, with ``np_random``: under the same actions the copy
    returns the same values bit for bit, through later resets without a seed (the renderer and
    a video being recorded are not copied; see :class:`~quadform_env.envs.FormationParallelEnv`).
    """

    metadata = {"render_modes": list(RENDER_MODES)}

    def __init__(self, render_mode: str | None = None, **options) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose one of {list(RENDER_MODES)}")
        options.setdefault("observation_dtype", "float32")
        self.task = build_task(batch_size=1, **options)
        self.observation_dtype = self.task.observation_dtype
        self.render_mode = render_mode
        n = self.num_followers = self.task.num_followers
        self.observation_space = observation_space(self.task, self.observation_dtype, repeat=n)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (self.task.action_size * n,), np.float32)
        self.metadata = dict(self.metadata, render_fps=max(1, round(1.0 / self.task.decision_period)))
        self._locate = follower_locator(n, flat=True, batched=False, size=self.task.action_size)
        self._status = "not reset"  # "running" between reset() and the episode's end, then "ended"

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=check_seed(seed))  # an int >= 0 or None: True is not the seed 1
        obs = self.task.reset(seed)[0].reshape(-1)
        self._status = "running"
        self._render_after_reset()
        return obs, self._info()

    def step(self, action):
        """One decision of the team, held for ``action_period`` control steps (default 1):
        ``action`` (4 N,) in [−1, 1]; returns the Gymnasium 5-tuple (observation (N D,), mean
        follower reward, terminated, truncated, info)."""
        if self._status != "running":
            raise RuntimeError(
                "call reset() before step()"
                if self._status == "not reset"
                else "the episode has ended (terminated or truncated): call reset() before step()"
            )
        n, size = self.task.num_followers, self.task.action_size
        array = check_actions(action, (size * n,), "action", self._locate)
        result = self.task.step_checked(array.reshape(1, n, size))
        obs = result.observations[0].reshape(-1)
        reward = float(result.rewards[0].mean())
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        if terminated or truncated:
            self._status = "ended"
        self._render_after_step()
        return obs, reward, terminated, truncated, self._info()

    def _info(self) -> dict:
        metrics = self.task.step_infos()
        info = {key: value[0] for key, value in metrics.items()}
        info["termination"] = int(info["termination"])
        return info
