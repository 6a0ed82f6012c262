r"""Scoring any policy with ``predict()`` against the reference consensus law.

**Suite.** A fixed, documented list of scenarios and seeds (:data:`SUITES`); the
``standard`` suite is

=========  ==========================================================  ==================
scenario   what                                                        seeds
=========  ==========================================================  ==================
train      the default training task (hovering leader, scatter 1 m)    1000 … 1019
circle     the same with the leader flying a 5 m circle in 60 s         2000 … 2009
paper      the paper's section V (fixed start, 100 s at 0.01 s)         0
=========  ==========================================================  ==================

All episodes of a scenario run as one batch of teams (one physics call per step for all of
them), each team drawn from its own seed, so the same policy gives the same numbers.

**Per-episode metrics** (:func:`episode_metrics`): formation RMSE over the episode
(RMS over time and followers of ‖p_i − p_L − d_iL‖), final error (largest at the end),
settling time (first time after which the largest error stays below 5 cm; ``None`` if
never), mean |yaw error|, control effort (mean ‖r_i/ℓ‖² per follower and step), collision,
termination reason, the mean follower return and the episode cost J = −(mean follower
return) ≥ 0 (which includes the termination penalty).

**Score.** Per scenario, ``score = Σ_episodes J_ref / Σ_episodes J_policy``: the reference
baseline (the ``feedforward`` consensus law, acting through the same environment) scores
exactly 1.0, a policy with lower cost scores above 1, higher is better. The overall score is
the geometric mean over the scenarios.

SB3 model files are pickles: load them only from sources you trust.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from quadform_env.control.leader import Circle
from quadform_env.sim.metrics import settle_time
from quadform_env.sim.team import Termination
from quadform_env.task.config import build_task

from .consensus import ConsensusPolicy
from .simple import RandomPolicy, ZeroPolicy

SETTLE_THRESHOLD_M = 0.05
#: Environment options of a trained policy that the evaluation keeps (what the policy was
#: built for); the scenario, leader, start, horizon, limits and rewards are the suite's.
POLICY_OPTIONS = (
    "num_followers",
    "topology",
    "formation",
    "action_mode",
    "residual_scale",
    "snap_limit",
    "yaw_accel_limit",
    "control_period",
    "substeps",
    "baseline_variant",
)


@dataclass(frozen=True)
class EvalScenario:
    """A named environment configuration and its evaluation seeds."""

    name: str
    options: dict
    seeds: tuple[int, ...]


SUITES: dict[str, tuple[EvalScenario, ...]] = {
    "standard": (
        EvalScenario("train", {}, tuple(range(1000, 1020))),
        EvalScenario("circle", {"leader_reference": Circle(radius=5.0, period=60.0)}, tuple(range(2000, 2010))),
        EvalScenario("paper", {"scenario": "paper"}, (0,)),
    ),
    "quick": (
        EvalScenario("train", {}, tuple(range(1000, 1006))),
        EvalScenario("circle", {"leader_reference": Circle(radius=5.0, period=60.0)}, (2000, 2001)),
    ),
}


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
        }


def episode_metrics(times, slot_distance, yaw_error, effort, rewards, termination: int) -> dict:
    """Metrics of one recorded episode (pure function of the recorded arrays).

    Args:
        times: (T,) time after each step [s].
        slot_distance: (T, N) ‖p_i − p_L − d_iL‖ after each step [m].
        yaw_error: (T, N) |ψ_i − ψ_L| after each step [rad].
        effort: (T, N) ‖r_i/ℓ‖² of each step's command.
        rewards: (T, N) rewards.
        termination: :class:`~quadform_env.team.Termination` bits at the end (0 if none).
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
    }


def policy_options(env_options: dict | None) -> dict:
    """The part of a policy's environment options that evaluation keeps (:data:`POLICY_OPTIONS`)."""
    return {k: v for k, v in (env_options or {}).items() if k in POLICY_OPTIONS}


def rollout_scenario(
    policy, scenario: EvalScenario, env_options: dict | None = None, team_policy: bool = False, progress=None
) -> ScenarioResult:
    """Run ``policy`` on every seed of ``scenario`` at once (one batch of teams).

    Args:
        policy: anything with SB3's ``predict(obs, state, episode_start, deterministic)``.
        scenario: options and seeds.
        env_options: the options the policy was built for (``action_mode``,
            ``num_followers``, …; see :data:`POLICY_OPTIONS`).
        team_policy: the policy takes the whole team's observation (N D,) and returns (4 N,)
            (as trained on ``quadform/Formation-v0``) instead of one follower's.
        progress: optional tqdm bar advanced by the steps done.
    """
    task = build_task(batch_size=len(scenario.seeds), **(policy_options(env_options) | scenario.options))
    b, n = task.batch_size, task.num_followers
    for team, seed in enumerate(scenario.seeds):
        task.reset(np.random.default_rng(seed), teams=[team])
    obs = task.observations()
    steps = task.max_cycles
    slot = np.zeros((steps, b, n))
    yaw = np.zeros((steps, b, n))
    effort = np.zeros((steps, b, n))
    rewards = np.zeros((steps, b, n))
    lengths = np.full(b, steps)
    final_flags = np.zeros(b, dtype=np.int64)
    alive = np.ones(b, dtype=bool)
    state = None
    episode_start = np.ones(b * n if not team_policy else b, dtype=bool)
    for t in range(steps):
        if team_policy:
            actions, state = policy.predict(obs.reshape(b, -1), state, episode_start, deterministic=True)
        else:
            actions, state = policy.predict(obs.reshape(b * n, -1), state, episode_start, deterministic=True)
        episode_start[:] = False
        actions = np.asarray(actions, dtype=np.float64).reshape(b, n, 4)
        result = task.step(actions)
        q = task.team.quantities
        slot[t], yaw[t] = q.slot_distance, np.abs(q.yaw_error)
        effort[t] = np.sum((result.commands / task.command_limits) ** 2, axis=-1)
        rewards[t] = np.where(alive[:, None], result.rewards, 0.0)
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
    out = ScenarioResult(scenario.name)
    for team in range(b):
        k = lengths[team]
        out.episodes.append(
            episode_metrics(
                times[:k],
                slot[:k, team],
                yaw[:k, team],
                effort[:k, team],
                rewards[:k, team],
                int(final_flags[team]),
            )
            | {"seed": scenario.seeds[team]}
        )
    return out


def evaluate(
    policy, suite: str = "standard", env_options: dict | None = None, team_policy: bool = False, progress: bool = False
) -> dict[str, ScenarioResult]:
    """Run a whole suite; returns the results keyed by scenario name."""
    if suite not in SUITES:
        raise ValueError(f"unknown suite {suite!r}; choose one of {sorted(SUITES)}")
    bar = None
    if progress:
        from tqdm.auto import tqdm

        total = sum(build_task(**(policy_options(env_options) | s.options)).max_cycles for s in SUITES[suite])
        bar = tqdm(total=total, desc="evaluation", unit="step", leave=False)
    try:
        return {s.name: rollout_scenario(policy, s, env_options, team_policy, bar) for s in SUITES[suite]}
    finally:
        if bar is not None:
            bar.close()


def score(results: dict[str, ScenarioResult], reference: dict[str, ScenarioResult]) -> dict:
    """Scores normalised to ``reference`` (1.0 = as good as the reference; higher is better)."""
    per_scenario = {}
    for name, result in results.items():
        ref_cost, cost = reference[name].total_cost, result.total_cost
        per_scenario[name] = ref_cost / cost if cost > 0 else math.inf
    values = list(per_scenario.values())
    overall = float(np.exp(np.mean(np.log(values)))) if all(0 < v < math.inf for v in values) else None
    return {"score": overall, "per_scenario": per_scenario}


class ReferenceCache:
    """The reference baseline's results per (suite, policy options), computed once."""

    def __init__(self) -> None:
        self._cache: dict[tuple[str, str], dict[str, ScenarioResult]] = {}

    def get(self, suite: str, env_options: dict | None = None) -> dict[str, ScenarioResult]:
        options = policy_options(env_options)
        key = (suite, repr(sorted(options.items())))
        if key not in self._cache:
            reference = ConsensusPolicy.for_task(build_task(**options), "feedforward")
            self._cache[key] = evaluate(reference, suite, options)
        return self._cache[key]


REFERENCE = ReferenceCache()


def report(
    policy,
    name: str,
    suite: str = "standard",
    env_options: dict | None = None,
    team_policy: bool = False,
    progress: bool = False,
) -> dict:
    """Evaluate ``policy`` and score it against the reference; a JSON-ready report."""
    results = evaluate(policy, suite, env_options, team_policy, progress)
    reference = REFERENCE.get(suite, env_options)
    scores = score(results, reference)
    options = policy_options(env_options)
    return {
        "policy": name,
        "suite": suite,
        "action_mode": options.get("action_mode", "snap"),
        "env_options": {k: v if isinstance(v, (str, int, float, bool)) else repr(v) for k, v in options.items()},
        "score": scores["score"],
        "score_per_scenario": scores["per_scenario"],
        "scenarios": {k: v.summary() for k, v in results.items()},
        "reference_scenarios": {k: v.summary() for k, v in reference.items()},
        "episodes": {k: v.episodes for k, v in results.items()},
    }


# ----------------------------------------------------------------------------- policies
class SB3Policy:
    """A saved SB3 model (``.zip``) with the ``VecNormalize`` statistics saved beside it.

    SB3 model files are pickles: load them only from sources you trust.
    """

    def __init__(self, model, obs_rms=None, clip_obs: float = 10.0, epsilon: float = 1e-8) -> None:
        self.model = model
        self.obs_rms = obs_rms
        self.clip_obs = clip_obs
        self.epsilon = epsilon

    @classmethod
    def load(cls, path: str | Path) -> SB3Policy:
        path = Path(path)
        folder = path if path.is_dir() else path.parent
        model_path = folder / "model.zip" if path.is_dir() else path
        if not model_path.exists():
            raise FileNotFoundError(f"no SB3 model at {model_path}")
        algo = _algorithm_of(folder)
        model = algo.load(model_path, device="cpu")
        stats = folder / ("best_vecnormalize.pkl" if model_path.name.startswith("best_") else "vecnormalize.pkl")
        obs_rms, clip = None, 10.0
        if stats.exists():
            import pickle

            with stats.open("rb") as handle:  # written by training.train: trusted like the model
                vec_normalize = pickle.load(handle)
            obs_rms, clip = vec_normalize.obs_rms, vec_normalize.clip_obs
        return cls(model, obs_rms, clip)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = np.clip(
                (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs
            )
        actions, state = self.model.predict(obs.astype(np.float32), state, episode_start, deterministic=deterministic)
        return actions, state


def _algorithm_of(folder: Path):
    from stable_baselines3 import PPO, SAC

    config = folder / "config.yaml"
    algo = "ppo"
    if config.exists():
        import yaml

        algo = str(yaml.safe_load(config.read_text()).get("algo", "ppo")).lower()
    return {"ppo": PPO, "sac": SAC}[algo]


def resolve_policy(spec: str, action_mode: str = "snap") -> tuple[object, str, dict, bool]:
    """``(policy, name, env_options, team_policy)`` for a ``quadform eval --policy`` value
    (a run folder contributes the options it was trained with)."""
    builtin: dict[str, Callable[[], object]] = {
        "zero": ZeroPolicy,
        "random": lambda: RandomPolicy(seed=0),
    }
    task = build_task(action_mode=action_mode)
    for variant in ("feedforward", "joint", "printed"):
        builtin[variant] = lambda v=variant: ConsensusPolicy.for_task(task, v)
    if spec in builtin:
        return builtin[spec](), spec, {"action_mode": action_mode}, False
    path = Path(spec)
    if not path.exists():
        raise ValueError(f"--policy must be one of {sorted(builtin)} or a path to a trained model, got {spec!r}")
    if (path / "rllib_checkpoint.json").is_file() or (path / "checkpoint" / "rllib_checkpoint.json").is_file():
        from training.rllib.policy import RLlibPolicy  # needs the [rllib] extra

        policy = RLlibPolicy.load(path)
        return policy, str(path), {"action_mode": action_mode} | policy_options(policy.env_options), False
    policy = SB3Policy.load(path)
    folder = path if path.is_dir() else path.parent
    options = {"action_mode": action_mode}
    config = folder / "config.yaml"
    if config.exists():
        import yaml

        options |= policy_options(yaml.safe_load(config.read_text()).get("env_kwargs", {}))
    team = policy.model.observation_space.shape[0] != build_task(**options).layout.size
    return policy, str(path), options, team


def write_report(report_dict: dict, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report_dict, indent=2, default=_json_default) + "\n")
    return path


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def format_report(report_dict: dict) -> str:
    """A plain-text table of a report."""
    rows = [("scenario", "score", "cost", "ref cost", "RMSE [m]", "final [m]", "settled", "terminated")]
    for name, summary in report_dict["scenarios"].items():
        reference = report_dict["reference_scenarios"][name]
        rows.append(
            (
                name,
                f"{report_dict['score_per_scenario'][name]:.3f}",
                f"{summary['cost']:.3f}",
                f"{reference['cost']:.3f}",
                f"{summary['formation_rmse_m']:.4f}",
                f"{summary['final_error_m']:.4f}",
                f"{summary['settled_fraction']:.0%}",
                f"{summary['terminated_fraction']:.0%}",
            )
        )
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    overall = report_dict["score"]
    lines.append(
        f"\npolicy {report_dict['policy']} ({report_dict['action_mode']} actions): "
        f"score {overall:.3f} (reference feedforward law = 1.000)"
        if overall is not None
        else f"\npolicy {report_dict['policy']}: score undefined (zero cost)"
    )
    return "\n".join(lines)
