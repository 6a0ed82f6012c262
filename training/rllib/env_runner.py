"""An RLlib env runner that samples B teams of the formation task in one batched call per step.

RLlib's stock ``MultiAgentEnvRunner`` steps a vector of ``MultiAgentEnv`` sub-envs in a Python
loop, with per-agent dicts, per-agent episode bookkeeping and connector passes at every step
(about 5 ms per team step here, while the task itself takes ~0.1 ms). This runner keeps
RLlib's contract (it *is* a ``MultiAgentEnvRunner``: the same config, RLModule, weights sync,
connector states, metrics, checkpoints, and it returns ``MultiAgentEpisode`` chunks that the
stock learner connectors and PPO consume unchanged) but samples differently:

- ``config.num_envs_per_env_runner`` = B teams live in one
  :class:`~training.rllib.envs.BatchedTeams` (one :class:`~quadform_env.task.FormationTask`),
  stepped with one call for all B N followers;
- one forward pass of the shared RLModule on the (B N, D) observations per step (every
  follower maps to :data:`~training.rllib.envs.SHARED_MODULE`), actions drawn from the
  module's action distribution exactly as RLlib's ``GetActions`` connector does;
- observations are normalised by the pipeline's
  :class:`~training.rllib.normalizer.SharedObservationNormalizer` on the whole array;
- trajectories are kept in (T, B, N, ·) arrays and cut into one ``MultiAgentEpisode`` per
  team and episode segment only once per ``sample()`` call (``episode.custom_data["team"]``
  is the team's index; chunks are returned team by team, in time order).

The per-step callbacks of RLlib's ``RLlibCallback`` (``on_episode_start/step/end``) are not
called (they are per-episode Python by design); ``on_sample_end`` is. Other env-to-module
connectors than the normaliser are not run: the module sees the normalised observation.

Seeding: the runner's RLlib seed (``config.seed + worker_index``) seeds
:class:`~training.rllib.envs.BatchedTeams`, which reproduces the SB3 VecEnv's teams for the
same seed.
"""

from __future__ import annotations

import math
import uuid

import gymnasium as gym
import numpy as np
import torch
from ray.rllib.core.columns import Columns
from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner
from ray.rllib.env.multi_agent_episode import MultiAgentEpisode
from ray.rllib.env.single_agent_episode import SingleAgentEpisode
from ray.rllib.env.utils.infinite_lookback_buffer import InfiniteLookbackBuffer
from ray.rllib.utils.metrics import (
    NUM_AGENT_STEPS_SAMPLED,
    NUM_AGENT_STEPS_SAMPLED_LIFETIME,
    NUM_ENV_STEPS_SAMPLED,
    NUM_ENV_STEPS_SAMPLED_LIFETIME,
    NUM_EPISODES,
    NUM_EPISODES_LIFETIME,
    NUM_MODULE_STEPS_SAMPLED,
    NUM_MODULE_STEPS_SAMPLED_LIFETIME,
    RLMODULE_INFERENCE_TIMER,
    WEIGHTS_SEQ_NO,
)

from .envs import SHARED_MODULE, BatchedTeams
from .normalizer import find_normalizer


class BatchedTeamsEnv:
    """What the runner's RLlib parent class needs of ``self.env``: B teams and their spaces.

    ``single_observation_space`` / ``single_action_space`` are ``Dict`` spaces keyed by the
    follower ids, as for RLlib's vectorised multi-agent envs.
    """

    def __init__(self, num_teams: int, seed: int | None, options: dict) -> None:
        self.teams = BatchedTeams(num_teams, seed, **options)
        self.num_envs = self.teams.num_teams
        self.possible_agents = list(self.teams.agent_ids)
        box = gym.spaces.Box(-np.inf, np.inf, (self.teams.observation_size,), np.float64)
        action = gym.spaces.Box(-1.0, 1.0, (self.teams.action_size,), np.float32)
        self.single_observation_spaces = {agent: box for agent in self.possible_agents}
        self.single_action_spaces = {agent: action for agent in self.possible_agents}
        self.single_observation_space = gym.spaces.Dict(self.single_observation_spaces)
        self.single_action_space = gym.spaces.Dict(self.single_action_spaces)
        self.observation_space = self.single_observation_space
        self.action_space = self.single_action_space

    @property
    def unwrapped(self):
        return self

    def get_observation_space(self, agent_id):
        return self.single_observation_spaces[agent_id]

    def get_action_space(self, agent_id):
        return self.single_action_spaces[agent_id]

    def close(self) -> None:
        pass


class FormationEnvRunner(MultiAgentEnvRunner):
    """``MultiAgentEnvRunner`` with batched sampling of the formation task (see the module docstring).

    Configure with ``config.env_runners(env_runner_cls=FormationEnvRunner,
    num_envs_per_env_runner=B)``; ``config.env_config`` holds the env options.
    """

    # ------------------------------------------------------------------ setup
    def make_env(self) -> None:
        if getattr(self, "env", None) is not None:
            self.env.close()
        options = dict(self.config.env_config or {})
        self.env = BatchedTeamsEnv(self.config.num_envs_per_env_runner, self._seed, options)
        self.num_envs = self.env.num_envs
        self._needs_initial_reset = True

    def _setup_batched(self) -> None:
        """Lazily (after the parent's ``__init__``): module, normaliser, per-team episode ids."""
        if getattr(self, "_batched_ready", False):
            return
        if self.worker_index:  # a Ray actor: as many torch threads as CPUs reserved for it
            torch.set_num_threads(max(1, int(self.config.num_cpus_per_env_runner)))
        teams = self.env.teams
        self._b, self._n, self._d = teams.num_teams, teams.num_followers, teams.observation_size
        self._agents = list(teams.agent_ids)
        self._normalizer = find_normalizer(self._env_to_module)
        module_ids = {self.config.policy_mapping_fn(agent, None) for agent in self._agents}
        if module_ids != {SHARED_MODULE}:
            raise ValueError(
                f"{type(self).__name__} samples one RLModule shared by every follower: the policy-mapping "
                f"function must map every agent to {SHARED_MODULE!r}, got {sorted(map(str, module_ids))}"
            )
        # Inference only, here: eval mode once (RLlib's forward_* would toggle it every step).
        self.module[SHARED_MODULE].eval()
        self._obs_space = self.env.single_observation_spaces[self._agents[0]]
        if self._normalizer is not None:
            self._obs_space = self._normalizer.observation_space[self._agents[0]]
        self._act_space = self.env.single_action_spaces[self._agents[0]]
        self._obs: np.ndarray | None = None  # (B, N, D) module input of the next step
        self._team_t = np.zeros(self._b, dtype=np.int64)  # env steps of each team's ongoing episode
        self._episode_ids = [uuid.uuid4().hex for _ in range(self._b)]
        self._agent_episode_ids = [[uuid.uuid4().hex for _ in range(self._n)] for _ in range(self._b)]
        self._action_rng = np.random.default_rng(self._seed)  # random_actions=True
        self._batched_ready = True

    def _prepare(self, observations: np.ndarray) -> np.ndarray:
        """Module input (B, N, D) float32 from raw observations (normalised if configured)."""
        flat = observations.reshape(-1, self._d)
        if self._normalizer is not None:
            flat = self._normalizer.normalize(flat)
        return np.ascontiguousarray(flat, dtype=np.float32).reshape(self._b, self._n, self._d)

    def _reset_all(self) -> None:
        self._setup_batched()
        if self._needs_initial_reset and self._seed is not None:
            self.env.teams.seed(self._seed)
        self._obs = self._prepare(self.env.teams.reset())
        self._team_t[:] = 0
        self._episode_ids = [uuid.uuid4().hex for _ in range(self._b)]
        self._agent_episode_ids = [[uuid.uuid4().hex for _ in range(self._n)] for _ in range(self._b)]
        self._ongoing_episodes_for_metrics.clear()
        self._needs_initial_reset = False

    # --------------------------------------------------------------- sampling
    def _actions(self, obs: np.ndarray, explore: bool, random_actions: bool):
        """Actions (B N, A), their log-probabilities (B N,) and distribution inputs (B N, K)."""
        count = obs.shape[0]
        if random_actions:
            size = self.env.teams.action_size
            actions = self._action_rng.uniform(-1.0, 1.0, (count, size)).astype(np.float32)
            return actions, np.full(count, -size * math.log(2.0), np.float32), None
        module = self.module[SHARED_MODULE]
        with torch.no_grad(), self.metrics.log_time(RLMODULE_INFERENCE_TIMER):
            batch = {Columns.OBS: torch.from_numpy(obs)}
            if explore:
                out = module.forward_exploration(batch)
                dist = module.get_exploration_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
            else:
                out = module.forward_inference(batch)
                dist = module.get_inference_action_dist_cls().from_logits(out[Columns.ACTION_DIST_INPUTS])
                dist = dist.to_deterministic()
            actions = dist.sample()
            logp = dist.logp(actions)
        return actions.numpy(), logp.numpy(), out[Columns.ACTION_DIST_INPUTS].numpy()

    def _sample(
        self,
        *,
        num_timesteps: int | None = None,
        num_episodes: int | None = None,
        explore: bool,
        random_actions: bool = False,
        force_reset: bool = False,
    ) -> list[MultiAgentEpisode]:
        self._setup_batched()
        if force_reset or num_episodes is not None or self._needs_initial_reset or self._obs is None:
            self._reset_all()
        b, n, d = self._b, self._n, self._d
        by_agent_steps = self.config.count_steps_by == "agent_steps"
        if num_timesteps is not None:
            per_step = b * n if by_agent_steps else b
            horizon = max(1, math.ceil(num_timesteps / per_step))
        else:
            horizon = None
        capacity = horizon or 256
        obs = np.empty((capacity + 1, b, n, d), np.float32)
        actions = np.empty((capacity, b, n, self.env.teams.action_size), np.float32)
        logps = np.empty((capacity, b, n), np.float32)
        dist_inputs = None
        rewards = np.empty((capacity, b, n), np.float32)
        terminated = np.zeros((capacity, b), bool)
        truncated = np.zeros((capacity, b), bool)
        finals: dict[tuple[int, int], np.ndarray] = {}  # (t, team) -> last obs of an ended episode
        obs[0] = self._obs
        t, episodes_done = 0, 0
        while (t < horizon) if horizon is not None else (episodes_done < num_episodes):
            if t == capacity:  # episode mode: grow the buffers
                capacity *= 2
                obs, actions, logps, rewards, terminated, truncated = (
                    _grown(obs, capacity + 1), _grown(actions, capacity), _grown(logps, capacity),
                    _grown(rewards, capacity), _grown(terminated, capacity), _grown(truncated, capacity),
                )  # fmt: skip
                if dist_inputs is not None:
                    dist_inputs = _grown(dist_inputs, capacity)
            a, lp, di = self._actions(obs[t].reshape(b * n, d), explore, random_actions)
            if di is not None:
                if dist_inputs is None:
                    dist_inputs = np.empty((capacity, b, n, di.shape[-1]), np.float32)
                dist_inputs[t] = di.reshape(b, n, -1)
            actions[t], logps[t] = a.reshape(b, n, -1), lp.reshape(b, n)
            next_obs, final, r, term, trunc = self.env.teams.step(np.clip(actions[t], -1.0, 1.0))
            rewards[t], terminated[t], truncated[t] = r, term, trunc
            done = term | trunc
            if done.any():
                final_prepared = self._prepare_final(final, done)
                for team in np.flatnonzero(done):
                    finals[(t, int(team))] = final_prepared[team]
                episodes_done += int(done.sum())
            obs[t + 1] = self._prepare(next_obs)
            t += 1
        self._obs = obs[t]
        episodes = self._cut_episodes(t, obs, actions, logps, dist_inputs, rewards, terminated, truncated, finals)
        self._log_sampled(t, terminated[:t] | truncated[:t])
        if num_episodes is not None:
            self._needs_initial_reset = True
            episodes = [e for e in episodes if e.is_done]
        return episodes

    def _prepare_final(self, final: np.ndarray, done: np.ndarray) -> np.ndarray:
        """Module-space last observations of the teams that ended (the others are not used)."""
        prepared = np.zeros((self._b, self._n, self._d), np.float32)
        rows = final[done].reshape(-1, self._d)
        if self._normalizer is not None:
            rows = self._normalizer.normalize(rows)
        prepared[done] = np.asarray(rows, np.float32).reshape(-1, self._n, self._d)
        return prepared

    # ---------------------------------------------------------------- episodes
    def _cut_episodes(self, steps, obs, actions, logps, dist_inputs, rewards, terminated, truncated, finals):
        """One ``MultiAgentEpisode`` per team and episode segment of the ``steps`` sampled steps."""
        episodes = []
        done = terminated[:steps] | truncated[:steps]
        for team in range(self._b):
            ends = list(np.flatnonzero(done[:, team])) + ([steps - 1] if not done[steps - 1, team] else [])
            begin = 0
            for end in ends:
                end = int(end)
                is_done = bool(done[end, team])
                last = finals[(end, team)] if is_done else obs[end + 1, team]
                episode = self._episode(
                    team,
                    np.concatenate([obs[begin : end + 1, team], last[None]], axis=0),
                    actions[begin : end + 1, team],
                    logps[begin : end + 1, team],
                    None if dist_inputs is None else dist_inputs[begin : end + 1, team],
                    rewards[begin : end + 1, team],
                    bool(terminated[end, team]),
                    bool(truncated[end, team]) and not bool(terminated[end, team]),
                )
                episodes.append(episode)
                self._team_t[team] += end + 1 - begin
                if is_done:
                    self._done_episodes_for_metrics.append(episode)
                    self._team_t[team] = 0
                    self._episode_ids[team] = uuid.uuid4().hex
                    self._agent_episode_ids[team] = [uuid.uuid4().hex for _ in range(self._n)]
                else:
                    self._ongoing_episodes_for_metrics[episode.id_].append(episode)
                begin = end + 1
        return episodes

    def _episode(self, team, obs, actions, logps, dist_inputs, rewards, is_terminated, is_truncated):
        """A ``MultiAgentEpisode`` chunk from arrays: obs (L+1, N, D), actions (L, N, A), … ."""
        length = actions.shape[0]
        t0 = int(self._team_t[team])
        episode = MultiAgentEpisode(
            id_=self._episode_ids[team],
            observation_space=self.env.single_observation_space,
            action_space=self.env.single_action_space,
            agent_module_ids=dict.fromkeys(self._agents, SHARED_MODULE),
            agent_to_module_mapping_fn=self.config.policy_mapping_fn,
            env_t_started=t0,
        )
        seq_no = np.full(length, self._weights_seq_no, np.int64)
        infos = [{} for _ in range(length + 1)]
        for i, agent in enumerate(self._agents):
            extra = {Columns.ACTION_LOGP: logps[:, i], WEIGHTS_SEQ_NO: seq_no}
            if dist_inputs is not None:
                extra[Columns.ACTION_DIST_INPUTS] = dist_inputs[:, i]
            sa_episode = SingleAgentEpisode(
                id_=self._agent_episode_ids[team][i],
                agent_id=agent,
                module_id=SHARED_MODULE,
                multi_agent_episode_id=episode.id_,
                observations=np.ascontiguousarray(obs[:, i]),
                observation_space=self._obs_space,
                infos=list(infos),
                actions=np.ascontiguousarray(actions[:, i]),
                action_space=self._act_space,
                rewards=np.ascontiguousarray(rewards[:, i]),
                extra_model_outputs={k: np.ascontiguousarray(v) for k, v in extra.items()},
                terminated=is_terminated,
                truncated=is_truncated,
                t_started=t0,
                len_lookback_buffer=0,
            )
            episode.agent_episodes[agent] = sa_episode
            episode.agent_t_started[agent] = t0
            episode.env_t_to_agent_t[agent] = InfiniteLookbackBuffer(list(range(t0, t0 + length + 1)), lookback=0)
        episode.custom_data["team"] = int(team)
        episode.env_t = t0 + length
        episode.is_terminated = is_terminated
        episode.is_truncated = is_truncated
        episode.validate()
        return episode

    def _log_sampled(self, steps: int, done: np.ndarray) -> None:
        env_steps = steps * self._b
        agent_steps = env_steps * self._n
        if env_steps == 0:
            return
        self.metrics.log_value(NUM_ENV_STEPS_SAMPLED, env_steps, reduce="sum")
        self.metrics.log_value(NUM_ENV_STEPS_SAMPLED_LIFETIME, env_steps, reduce="lifetime_sum", with_throughput=True)
        episodes = int(done.sum())
        if episodes:
            self.metrics.log_value(NUM_EPISODES, episodes, reduce="sum")
            self.metrics.log_value(NUM_EPISODES_LIFETIME, episodes, reduce="lifetime_sum")
        per_agent = steps * self._b
        for agent in self._agents:
            self.metrics.log_value((NUM_AGENT_STEPS_SAMPLED, agent), per_agent, reduce="sum")
            self.metrics.log_value((NUM_AGENT_STEPS_SAMPLED_LIFETIME, agent), per_agent, reduce="lifetime_sum")
        self.metrics.log_value((NUM_MODULE_STEPS_SAMPLED, SHARED_MODULE), agent_steps, reduce="sum")
        self.metrics.log_value((NUM_MODULE_STEPS_SAMPLED_LIFETIME, SHARED_MODULE), agent_steps, reduce="lifetime_sum")
        self._log_env_steps(metric=self._metrics_num_env_steps_sampled, num_steps=env_steps)


def _grown(array: np.ndarray, length: int) -> np.ndarray:
    out = np.zeros((length,) + array.shape[1:], array.dtype)
    out[: array.shape[0]] = array
    return out
