r"""Rollouts of a policy on a suite, and the per-episode metrics (pure functions of the record).

All episodes of a scenario run as one batch of teams (one physics call per step for all of
them), each team drawn from its own seed, so the same policy gives the same numbers.

**Per-episode metrics** (:func:`episode_metrics`): formation RMSE over the episode
(RMS over time and followers of ‖p_i − p_L − d_iL‖), final error (largest at the end),
settling time (first time after which the largest error stays below 5 cm; ``None`` if
never), mean |yaw error|, control effort (mean ‖r_i/ℓ‖² per follower and step), collision,
termination reason, the mean follower return and the episode cost J = −(mean follower
return) ≥ 0 (which includes the termination penalty). In worlds with obstacles also: whether
an obstacle was hit, the least clearance (surface distance of any follower to any obstacle
over the episode, m), whether the episode completed (ran to its horizon), whether the team
re-formed (completed with its largest slot error below :data:`REFORM_THRESHOLD_M` at the end; a
follower left in a deadlock behind an obstacle is not) and, for a policy
with a CBF safety filter (:mod:`baselines.safety`), the follower-steps where its QP was
infeasible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from quadform_env.control.cbf import INFEASIBLE
from quadform_env.sim.metrics import settle_time
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task
from quadform_env.task.task import check_actions

from .suites import EvalScenario, policy_options, suite

#: The largest slot error [m] below which a team counts as settled.
SETTLE_THRESHOLD_M = 0.05
#: Among obstacles: the largest slot error [m] at the horizon below which a team that completed
#: its episode counts as re-formed (a follower left behind an obstacle, deadlock, does not).
REFORM_THRESHOLD_M = 0.5


@dataclass
class ScenarioResult:
    """Episodes of one scenario for one policy."""

    name: str
    episodes: list[dict] = field(default_factory=list)

    @property
    def total_cost(self) -> float:
        return float(sum(e["cost"] for e in self.episodes))

    def summary(self) -> dict:
        def mean(key):
            values = [e[key] for e in self.episodes if e[key] is not None]
            return float(np.mean(values)) if values else None

        settled = [e["settle_time_s"] for e in self.episodes]
        return {
            "episodes": len(self.episodes),
            "cost": self.total_cost,
            "mean_return": mean("mean_return"),
            "formation_rmse_m": mean("formation_rmse_m"),
            "final_error_m": mean("final_error_m"),
            "settle_time_s": mean("settle_time_s"),
            "settled_fraction": float(np.mean([s is not None for s in settled])),
            "mean_yaw_error_rad": mean("mean_yaw_error_rad"),
            "control_effort": mean("control_effort"),
            "collisions": int(sum(e["collision"] for e in self.episodes)),
            "terminations": sorted({e["termination"] for e in self.episodes if e["termination"]}),
            "terminated_fraction": float(np.mean([bool(e["termination"]) for e in self.episodes])),
        } | self._obstacle_summary()

    def _obstacle_summary(self) -> dict:
        """Collisions, clearance, completion and infeasible QP steps, in worlds with obstacles."""
        episodes = [e for e in self.episodes if "min_clearance_m" in e]
        if not episodes:
            return {}
        unsafe = [e["obstacle_hit"] or e["collision"] for e in episodes]
        infeasible = [e["infeasible_steps"] for e in episodes]
        out = {
            "obstacle_hits": int(sum(e["obstacle_hit"] for e in episodes)),
            "unsafe_fraction": float(np.mean(unsafe)),
            "min_clearance_m": float(min(e["min_clearance_m"] for e in episodes)),
            "mean_min_clearance_m": float(np.mean([e["min_clearance_m"] for e in episodes])),
            "completed_fraction": float(np.mean([e["completed"] for e in episodes])),
            "reformed_fraction": float(np.mean([e["reformed"] for e in episodes])),
        }
        if all(count is not None for count in infeasible):
            out["infeasible_steps"] = int(sum(infeasible))
            out["unsafe_while_feasible"] = int(sum(u and n == 0 for u, n in zip(unsafe, infeasible, strict=True)))
        return out


def episode_metrics(
    times, slot_distance, yaw_error, effort, rewards, termination: int, clearance=None, infeasible=None
) -> dict:
    """Metrics of one recorded episode (pure function of the recorded arrays).

    Args:
        times: (T,) time after each step [s].
        slot_distance: (T, N) ‖p_i − p_L − d_iL‖ after each step [m].
        yaw_error: (T, N) |ψ_i − ψ_L| after each step [rad].
        effort: (T, N) ‖r_i/ℓ‖² of each step's command.
        rewards: (T, N) rewards.
        termination: :class:`~quadform_env.sim.team.Termination` bits at the end (0 if none).
        clearance: (T,) least surface distance of a follower to an obstacle after each step [m]
            (worlds with obstacles), or None.
        infeasible: follower-steps of the episode with an infeasible safety QP, or None.
    """
    largest = slot_distance.max(axis=1)
    settle = settle_time(times, largest, SETTLE_THRESHOLD_M, completed=termination == 0)
    mean_return = float(rewards.sum(axis=0).mean())
    reason = Termination(int(termination)).describe() if termination else ""
    return {
        "steps": len(times),
        "formation_rmse_m": float(np.sqrt(np.mean(slot_distance**2))),
        "final_error_m": float(largest[-1]),
        "settle_time_s": settle,
        "mean_yaw_error_rad": float(np.mean(yaw_error)),
        "control_effort": float(np.mean(effort)),
        "collision": bool(termination & int(Termination.COLLISION)),
        "termination": reason,
        "mean_return": mean_return,
        "cost": -mean_return,
    } | _obstacle_metrics(clearance, infeasible, termination, float(largest[-1]))


def _obstacle_metrics(clearance, infeasible, termination: int, final_error: float) -> dict:
    if clearance is None:
        return {}
    return {
        "obstacle_hit": bool(termination & int(Termination.OBSTACLE)),
        "min_clearance_m": float(np.min(clearance)),
        "completed": termination == 0,
        "reformed": termination == 0 and final_error < REFORM_THRESHOLD_M,
        "infeasible_steps": None if infeasible is None else int(infeasible),
    }


@dataclass
class RolloutRecord:
    """What a rollout records at every control step, for B teams of N followers over
    T = ``max_cycles`` control steps (entries after a team's episode ended are 0).

    Attributes:
        times: (T,) time after each control step [s].
        slot_distance: (T, B, N) ‖p_i − p_L − d_iL‖ [m].
        yaw_error: (T, B, N) |ψ_i − ψ_L| [rad].
        effort: (T, B, N) ‖r_i/ℓ‖² of each control step's command.
        rewards: (T, B, N) each control step's reward.
        lengths: (B,) control steps of each team's episode.
        termination: (B,) :class:`~quadform_env.sim.team.Termination` bits at the end (0 if none).
        decisions: calls of the policy's ``predict`` (one per ``action_period`` control steps).
        clearance: (T, B) least surface distance of a follower to an obstacle [m], or None
            (no obstacles).
        infeasible: (B,) follower-steps with an infeasible safety QP (a policy with a
            ``last_status``, :class:`~baselines.safety.CBFFilter`), or None.
    """

    times: np.ndarray
    slot_distance: np.ndarray
    yaw_error: np.ndarray
    effort: np.ndarray
    rewards: np.ndarray
    lengths: np.ndarray
    termination: np.ndarray
    decisions: int
    clearance: np.ndarray | None = None
    infeasible: np.ndarray | None = None


def record_rollout(
    policy, scenario: EvalScenario, env_options: dict | None = None, team_policy: bool = False, progress=None
) -> RolloutRecord:
    """Run ``policy`` on every seed of ``scenario`` at once (one batch of teams) and record every
    control step (arguments as for :func:`rollout_scenario`).

    With ``action_period`` K in the options the policy decides every K control steps (at steps
    0, K, 2K, … of the episode) and its action is held in between, as the environments hold it;
    the scorer drives the hold itself (K calls of
    :meth:`~quadform_env.task.task.FormationTask.control_step`), so that every control step is
    recorded and the metrics stay integrals over control steps whatever K.
    """
    task = build_task(batch_size=len(scenario.seeds), **(policy_options(env_options) | scenario.options))
    bind = getattr(policy, "bind", None)
    if callable(bind):  # a policy that depends on the scenario (its control period) adapts to it
        bind(task)
    b, n = task.batch_size, task.num_followers
    for team, seed in enumerate(scenario.seeds):
        task.reset([seed], teams=[team])
    obs = task.observations()
    steps, period = task.max_cycles, task.action_period
    slot = np.zeros((steps, b, n))
    yaw = np.zeros((steps, b, n))
    effort = np.zeros((steps, b, n))
    rewards = np.zeros((steps, b, n))
    lengths = np.full(b, steps)
    final_flags = np.zeros(b, dtype=np.int64)
    alive = np.ones(b, dtype=bool)
    state = None
    episode_start = np.ones(b * n if not team_policy else b, dtype=bool)
    decisions = 0
    obstacles = task.team.obstacles
    clearance = None if obstacles is None else np.zeros((steps, b))
    counts_infeasible = hasattr(policy, "last_status")
    infeasible = np.zeros(b, dtype=np.int64) if counts_infeasible else None
    for t in range(steps):
        if t % period == 0:
            batch_obs = obs.reshape(b, -1) if team_policy else obs.reshape(b * n, -1)
            actions, state = policy.predict(batch_obs, state, episode_start, deterministic=True)
            decisions += 1
            episode_start[:] = False
            a = task.action_size  # the predict() layout of each kind of policy
            expected = (b, a * n) if team_policy else (b * n, a)
            actions = check_actions(actions, expected, "the policy's actions").reshape(b, n, a)
            if counts_infeasible:
                status = np.asarray(policy.last_status).reshape(b, -1)
                infeasible += np.where(alive, np.count_nonzero(status == INFEASIBLE, axis=1), 0)
        result = task.control_step(actions)
        q = task.team.quantities
        slot[t], yaw[t] = q.slot_distance, np.abs(q.yaw_error)
        effort[t] = np.sum((result.commands / task.command_limits) ** 2, axis=-1)
        rewards[t] = np.where(alive[:, None], result.rewards, 0.0)
        if clearance is not None:
            clearance[t] = np.where(alive, obstacles.clearance[:, :n].min(axis=1), 0.0)
        ended = alive & (result.terminated | result.truncated)
        lengths[ended] = t + 1
        final_flags[ended & result.terminated] = q.termination[ended & result.terminated]
        alive &= ~ended
        obs = result.observations
        if progress is not None:
            progress.update(1)
        if not alive.any():
            break
    times = (np.arange(steps) + 1) * task.scenario.control_period
    return RolloutRecord(times, slot, yaw, effort, rewards, lengths, final_flags, decisions, clearance, infeasible)


def rollout_scenario(
    policy, scenario: EvalScenario, env_options: dict | None = None, team_policy: bool = False, progress=None
) -> ScenarioResult:
    """Run ``policy`` on every seed of ``scenario`` at once (one batch of teams); the episodes'
    metrics (:func:`episode_metrics` of :func:`record_rollout`'s record).

    Args:
        policy: anything with SB3's ``predict(obs, state, episode_start, deterministic)``; if it
            has a ``bind(task)`` method (e.g. :class:`~baselines.analytic.IntegralPolicy`, whose
            accumulator steps by the decision period), that is called with the scenario's task first.
        scenario: options and seeds.
        env_options: the options the policy was built for (``action_mode``,
            ``num_followers``, ``action_period``, …; see :data:`~baselines.suites.POLICY_OPTIONS`).
        team_policy: the policy takes the whole team's observation (N D,) and returns (4 N,)
            (as trained on ``quadform/Formation-v0``) instead of one follower's.
        progress: optional tqdm bar advanced by the control steps done.
    """
    record = record_rollout(policy, scenario, env_options, team_policy, progress)
    out = ScenarioResult(scenario.name)
    for team in range(len(scenario.seeds)):
        k = record.lengths[team]
        out.episodes.append(
            episode_metrics(
                record.times[:k],
                record.slot_distance[:k, team],
                record.yaw_error[:k, team],
                record.effort[:k, team],
                record.rewards[:k, team],
                int(record.termination[team]),
                None if record.clearance is None else record.clearance[:k, team],
                None if record.infeasible is None else record.infeasible[team],
            )
            | {"seed": scenario.seeds[team]}
        )
    return out


def evaluate(
    policy, suite_name: str = "standard", env_options: dict | None = None, team_policy: bool = False, progress=False
) -> dict[str, ScenarioResult]:
    """Run a whole suite; returns the results keyed by scenario name."""
    scenarios = suite(suite_name)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = sum(build_task(**(policy_options(env_options) | s.options)).max_cycles for s in scenarios)
        bar = tqdm(total=total, desc="evaluation", unit="step", leave=False)
    try:
        return {s.name: rollout_scenario(policy, s, env_options, team_policy, bar) for s in scenarios}
    finally:
        if bar is not None:
            bar.close()
