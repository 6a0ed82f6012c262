"""The formation task as RLlib sees it: a registered multi-agent env and B teams in one array.

Two routes feed RLlib's env runners:

- **per-agent dicts** (RLlib's stock ``MultiAgentEnvRunner``): the PettingZoo env
  :func:`quadform_env.formation_v0.parallel_env` wrapped in RLlib's ``ParallelPettingZooEnv``,
  registered as :data:`PETTINGZOO_ENV`; one team per sub-env, dicts in and out every step;
- **batched** (:class:`~training.rllib.env_runner.FormationEnvRunner`): :class:`BatchedTeams`,
  B teams of one :class:`~quadform_env.task.FormationTask` stepped in one call, arrays in and
  out, with the same auto-reset and seeding as the SB3 VecEnv
  (:class:`~quadform_env.envs.sb3.FormationVecEnv`), so the same seed gives the same teams.

``env_config`` (RLlib's ``config.environment(env_config=...)``) is the dict of env options,
the same keywords as ``formation_v0.parallel_env`` (``action_mode``, ``scenario``, …); they
are passed through unchanged, so every option and action mode of the task works on both routes.
"""

from __future__ import annotations

import numpy as np

from quadform_env._validation import check_seed
from quadform_env.envs.parallel import agent_names
from quadform_env.task.config import build_task

PETTINGZOO_ENV = "quadform_formation_pettingzoo"
#: The one RLModule that every follower maps to (parameter sharing).
SHARED_MODULE = "shared"


def shared_policy_mapping(agent_id, episode=None, **kwargs) -> str:
    """RLlib's policy-mapping function: every follower acts with :data:`SHARED_MODULE`."""
    return SHARED_MODULE


def pettingzoo_env_creator(env_config: dict):
    """RLlib env creator of the per-agent-dict route: ``ParallelPettingZooEnv(parallel_env(**env_config))``."""
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv

    from quadform_env import formation_v0

    return ParallelPettingZooEnv(formation_v0.parallel_env(**dict(env_config)))


def register_pettingzoo_env() -> str:
    """Register :data:`PETTINGZOO_ENV` with Ray Tune's env registry (per process); returns the name."""
    from ray.tune.registry import register_env

    register_env(PETTINGZOO_ENV, pettingzoo_env_creator)
    return PETTINGZOO_ENV


class BatchedTeams:
    """B teams of the formation task stepped in one call, with per-team auto-reset.

    The seeding and the reset order are those of
    :class:`~quadform_env.envs.sb3.FormationVecEnv`: one generator
    ``numpy.random.default_rng(seed)`` draws all B initial states at :meth:`reset`, then the
    teams that ended, in team order, after each :meth:`step`. Same seed and same actions:
    same observations and rewards as ``FormationVecEnv(num_teams=B, seed=seed, **options)``.

    Args:
        num_teams: B ≥ 1.
        seed: seed of the initial-state generator (``None``: fresh entropy).
        **options: env options, as for :func:`quadform_env.formation_v0.parallel_env`.

    Attributes:
        observation_size: D, entries of one follower's observation.
        action_size: A, entries of one follower's action (4 in the snap and residual modes, 6
            gains in the gains mode, 10 setpoint entries in the setpoint mode).
        agent_ids: ``follower_0 … follower_{N−1}``, as in the PettingZoo env.
    """

    def __init__(self, num_teams: int, seed: int | None = None, **options) -> None:
        if int(num_teams) < 1:
            raise ValueError(f"num_teams (envs per runner) must be >= 1, got {num_teams}")
        self.options = dict(options)
        self.task = build_task(batch_size=int(num_teams), **options)
        self.num_teams = self.task.batch_size
        self.num_followers = self.task.num_followers
        self.observation_size = self.task.layout.size
        self.action_size = self.task.action_size
        self.agent_ids = agent_names(self.num_followers)
        self.seed(seed)

    def seed(self, seed: int | None) -> None:
        """Seed the next :meth:`reset`: team b gets the stream of seed + b (an int >= 0, or None
        for fresh entropy; a bool, a float or a negative int raise, naming it)."""
        self._seed = check_seed(seed)

    def reset(self) -> np.ndarray:
        """New episodes for all teams; observations (B, N, D) float64."""
        seed, self._seed = self._seed, None
        return self.task.reset(seed)

    def step(self, actions: np.ndarray):
        """Apply actions (B, N, A) (float32 or float64, finite) to all teams.

        Returns ``(observations, final_observations, rewards, terminated, truncated)``:
        observations (B, N, D) to act on next (teams that ended are already reset),
        final_observations (B, N, D) the observations the step produced (before any reset;
        the last observation of the episodes that ended), rewards (B, N), terminated (B,)
        and truncated (B,) booleans.
        """
        result = self.task.step(actions)
        final = result.observations
        done = result.terminated | result.truncated
        observations = final
        if done.any():
            final = final.copy()
            observations = self.task.reset(teams=done)
        return observations, final, result.rewards, result.terminated, result.truncated

    def describe_termination(self, team: int) -> str:
        return self.task.describe_termination(team)
