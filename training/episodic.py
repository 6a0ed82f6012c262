r"""Learning law-shaped actions one decision per episode, with SB3 (PPO or SAC).

Usage::

    python -m training.episodic --seed 0 --max-minutes 10 --run-dir training/results/ppo_episodic_gains_s0

trains a ``gains``-mode policy (:class:`~baselines.held.HeldActionPolicy`: one gain vector
a ∈ [−1, 1]⁶, common to the team's followers and held for the episode), and ``quadform eval
--policy <run folder> --suite standard`` scores it.

**Why one decision per episode.** Per-step, per-follower Gaussian exploration of a parameter
the team shares does not move its mean: one step's gain change is at the noise floor of the
return (``python -m training.signal``), and N followers' independent noise averages out over
the team. Here one sample of the policy is one episode of the whole team: every follower flies
the same a for all T control steps, so the team's episode cost J measures that a alone. An SB3
sub-environment is one team, each of its steps is one whole episode (``done`` after every step),
and the learner solves a bandit whose arm is the gain vector:

1. the observation is a constant (one 0): the decision uses nothing a follower would not have, and
   every follower deploys the same action;
2. the reward of an episode with action a on seed s is r = ln(J_ref(s) / J(a, s)), J the
   scorer's episode cost (:func:`baselines.rollout.episode_metrics`) and J_ref(s) that of the
   paper's law (the zero action) on the *same* seed: the seed's own difficulty (ln J varies by
   about ±0.4 from seed to seed) cancels, and the mean reward over the scorer's episodes is the
   log of the score that :func:`baselines.scoring.score` reports when the episodes' ratios are
   alike. ``--reward ratio`` gives r = 1 − J(a, s) / J_ref(s) instead: the scorer's per-scenario
   score is a ratio of summed costs, Σ J_ref / Σ J, so an episode that ends early and costs
   several times the others weighs on it by its whole cost; the log reward counts it by the log
   of its cost only (see the robust-world entry in the user guide, docs/guide/leaderboard.md);
3. B teams fly B actions drawn from the policy on B distinct training seeds (0 … 899) in one
   batched rollout; J_ref of each seed is computed once and cached.

With ``--segments t₁ t₂ …`` the action is a schedule: S = 1 + len(segments) gain vectors (or θ
of ``linear-integral``), the k-th held from t_k on (t₀ = 0), still one decision per episode.

With ``--policy linear-snap`` a decision is θ ∈ [−1, 1]⁸ of the snap-mode
:class:`~baselines.linear.LinearSnapPolicy` (the consensus law's structure, none of its
numbers; θ = 0 commands nothing), learned from scratch on the same task in the snap mode,
J_ref the paper's law there. ``--policy linear-integral`` adds the integral level
(:class:`~baselines.linear.LinearIntegralPolicy`, θ ∈ [−1, 1]⁹).

``--world`` picks the episodes: ``free`` (the training task), ``obstacles`` (one obstacle layout
per episode, through the CBF filter) or ``robust`` (one world of the ``robust`` suite per
episode, :data:`ROBUST_TASK`, validated on ``robust-validation``).

Every ``--validate-every`` learner updates the deterministic action (the policy's mean) is
scored on the ``validation`` suite (training seeds 900 … 915, never evaluation seeds) against
the paper's law; ``best_model.zip`` keeps the best. ``model.zip`` is the final model, which
``quadform eval`` and the leaderboard score.

A run folder holds ``config.yaml`` (``algo``, ``decision: episode``, the env options and
segments, the hyperparameters, the command, versions), ``model.zip``, ``best_model.zip``,
``progress.csv`` (SB3's log, plus ``time/follower_transitions``), ``evaluations.json`` and
``learning_curve.png``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import itertools
import json
import math
import shlex
import sys
import time
from pathlib import Path

import gymnasium
import numpy as np
import yaml
from stable_baselines3.common.vec_env import VecEnv

from baselines.held import (
    EPISODIC_POLICIES,
    LINEAR_POLICIES,
    deterministic_schedule,
    episodic_policy,
    paper_action,
)
from baselines.rollout import rollout_scenario
from baselines.suites import EvalScenario, policy_options, validation_suite

#: Seeds the training episodes are drawn from (validation uses 900 … 999, evaluation 1000 and up).
TRAIN_SEEDS = np.arange(0, 900)
#: The environment of ``quadform/FormationGains-v0``: the training task with a random leader
#: reference, gains actions in the certified ``learning`` box.
GAINS_TASK = {"action_mode": "gains", "leader_reference": "random", "gain_box": "learning"}
#: The task of each ``--policy`` (:data:`~baselines.held.EPISODIC_POLICIES`): the linear laws
#: fly the same training task in the snap mode.
TASKS = {
    "gains": GAINS_TASK,
    "linear-snap": {"action_mode": "snap", "leader_reference": "random"},
    "linear-integral": {"action_mode": "snap", "leader_reference": "random"},
}
#: ``--world obstacles``: the task of ``quadform/FormationObstacles-v0`` (one obstacle layout per
#: episode), flown through the CBF safety filter (:mod:`baselines.safety`), the reference too.
OBSTACLE_TASK = {"action_mode": "snap", "obstacles": "mixed"}
#: ``--world robust``: the training task of the linear laws in the ``robust`` mixture (one world
#: of the ``robust`` suite per episode, drawn from the team's stream: nominal or a preset of
#: :mod:`quadform_env.disturbances`); the reference law flies the same world on the same seed.
ROBUST_TASK = {"action_mode": "snap", "leader_reference": "random", "disturbances": "robust"}
WORLDS = ("free", "obstacles", "robust")
#: The bandit's rewards (module docstring): ln(J_ref / J) or 1 − J / J_ref.
REWARDS = ("log", "ratio")
#: ``--init tuned``: the shipped tuned gains each linear law starts from, per world
#: (``baselines/tuned/<name>.json``; the integral law's are tuned on ``robust`` only).
TUNED_STARTS = {
    ("linear-snap", "free"): ("standard", "feedforward"),
    ("linear-snap", "obstacles"): ("standard", "feedforward"),
    ("linear-snap", "robust"): ("robust", "feedforward"),
    ("linear-integral", "free"): ("robust", "integral"),
    ("linear-integral", "obstacles"): ("robust", "integral"),
    ("linear-integral", "robust"): ("robust", "integral"),
}
#: Default hyperparameters of each learner (the observation is constant, so the policy and the
#: value function are their output layers' biases: ``net_arch`` empty).
DEFAULT_HYPERPARAMS = {
    "ppo": {
        "learning_rate": 3e-3,
        "n_steps": 1,
        "n_epochs": 10,
        "gamma": 0.0,
        "gae_lambda": 1.0,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "max_grad_norm": 0.5,
        "policy_kwargs": {"net_arch": {"pi": [], "vf": []}, "log_std_init": -0.5},
    },
    # The learning rate, gradient steps and log std of trial 2 of the gains policy's Optuna search
    # (python -m training.search --algo episodic-sac --recipe-trial,
    # training/results/sac_episodic_gains_search: validation score 2.242 after 4 minutes with 32
    # teams per update, where the settings before it scored 1.188).
    "sac": {
        "learning_rate": 0.0212968087722177,
        "buffer_size": 20000,
        "learning_starts": 128,
        "batch_size": 128,
        "gamma": 0.0,
        "train_freq": 1,
        "gradient_steps": 4,
        "policy_kwargs": {"net_arch": {"pi": [], "qf": [64, 64]}, "log_std_init": -1.5},
    },
}
#: What a policy changes in a learner's defaults: the best trial of the episodic SAC's search on
#: each linear law (python -m training.search --algo episodic-sac --episodic-options "…" --recipe-trial,
#: training/results/sac_episodic_{linear,integral}_search: 1.635 and 3.077 on validation after 4
#: minutes, where the gains policy's defaults scored 0.118 and 0.311).
POLICY_HYPERPARAMS = {
    ("sac", "linear-snap"): {"learning_rate": 0.028274381464145525, "batch_size": 64, "gradient_steps": 2},
    ("sac", "linear-integral"): {
        "learning_rate": 0.0003190749849991656,
        "gradient_steps": 1,
        "policy_kwargs": {"net_arch": {"pi": [], "qf": [64, 64]}, "log_std_init": -3.0},
    },
}
#: Teams (episodes) per learner step when ``--num-teams`` is not given: per learner, and where a
#: policy's search chose another count, per (learner, policy).
DEFAULT_TEAMS = {"ppo": 64, "sac": 32, ("sac", "linear-integral"): 128}


def default_hyperparams(algo: str, policy: str) -> dict:
    """The hyperparameters ``--algo algo --policy policy`` trains with before ``--set``:
    :data:`DEFAULT_HYPERPARAMS` with the policy's :data:`POLICY_HYPERPARAMS`."""
    return DEFAULT_HYPERPARAMS[algo] | POLICY_HYPERPARAMS.get((algo, policy), {})


def default_teams(algo: str, policy: str) -> int:
    """The teams per learner step of ``--algo algo --policy policy`` (:data:`DEFAULT_TEAMS`)."""
    return DEFAULT_TEAMS.get((algo, policy), DEFAULT_TEAMS[algo])


class ReferenceCosts:
    """J_ref(s): the episode cost of the paper's law per seed, computed once.

    Args:
        scenario_options: the task's options (as for :class:`~baselines.suites.EvalScenario`).
        env_options: the policy's options (``action_mode`` …).
        reference: the paper's law as a policy in that action mode.
    """

    def __init__(self, scenario_options: dict, env_options: dict, reference) -> None:
        self.policy = reference
        self.scenario_options = dict(scenario_options)
        self.env_options = dict(env_options)
        self.costs: dict[int, float] = {}

    def __call__(self, seeds) -> np.ndarray:
        seeds = [int(s) for s in seeds]
        missing = [s for s in dict.fromkeys(seeds) if s not in self.costs]
        if missing:
            result = rollout_scenario(
                self.policy,
                EvalScenario("reference", self.scenario_options, tuple(missing)),
                self.env_options,
            )
            self.costs.update({s: e["cost"] for s, e in zip(missing, result.episodes, strict=True)})
        return np.array([self.costs[s] for s in seeds])


class EpisodeDecisionVecEnv(VecEnv):
    """B teams as B SB3 sub-environments; each step is one whole episode (module docstring).

    Observations are (B, 1) zeros; actions (B, S A) (S segments of A numbers: 6 gains factors,
    or the 8 of ``linear-snap``); rewards ln(J_ref / J) (or 1 − J / J_ref); every step ends every sub-environment's
    episode. The training seeds of a step are B distinct seeds of :data:`TRAIN_SEEDS`, drawn by
    the env's generator.

    Args:
        num_teams: B.
        seed: seed of the generator that draws the training seeds.
        segment_starts_s: start times [s] of the action's segments (first 0).
        task_options: the task (default: the policy's, :data:`TASKS`).
        policy: what a decision sets, one of :data:`~baselines.held.EPISODIC_POLICIES`.
        safety_filter: a filter of :data:`~baselines.safety.FILTERS` that the decided policy and the
            reference law fly through (``cbf`` in a world with obstacles), or None.
        reward: ``log`` (ln(J_ref / J)) or ``ratio`` (1 − J / J_ref), :data:`REWARDS`.
    """

    def __init__(
        self,
        num_teams: int = 64,
        seed: int = 0,
        segment_starts_s=(0.0,),
        task_options: dict | None = None,
        policy: str = "gains",
        safety_filter: str | None = None,
        reward: str = "log",
    ) -> None:
        from quadform_env._validation import check_count, check_seed
        from quadform_env.task.config import build_task

        self.num_teams = check_count(num_teams, "num_teams")
        if reward not in REWARDS:
            raise ValueError(f"reward must be one of {list(REWARDS)}, got {reward!r}")
        self.reward = reward
        if self.num_teams > TRAIN_SEEDS.size:
            raise ValueError(f"num_teams must be at most {TRAIN_SEEDS.size} (the training seeds), got {num_teams}")
        if policy not in EPISODIC_POLICIES:
            raise ValueError(f"policy must be one of {list(EPISODIC_POLICIES)}, got {policy!r}")
        self.policy = policy
        self.task_options = dict(TASKS[policy] if task_options is None else task_options)
        self.env_options = policy_options(self.task_options)
        self.scenario_options = {k: v for k, v in self.task_options.items() if k not in self.env_options}
        task = build_task(**self.task_options)
        self.num_followers = task.num_followers
        self.steps_per_episode = task.max_cycles
        self.segment_starts_s = tuple(float(t) for t in segment_starts_s)
        self.action_size = EPISODIC_POLICIES[policy]
        self.safety_filter = safety_filter
        segments = len(self.segment_starts_s)
        paper = self.deployed(np.tile(paper_action(policy), segments))
        self.rng = np.random.default_rng(check_seed(seed))
        self.reference = ReferenceCosts(self.scenario_options, self.env_options, paper)
        self.follower_transitions = 0
        self._actions: np.ndarray | None = None
        self.render_mode = None
        observation_space = gymnasium.spaces.Box(-1.0, 1.0, (1,), np.float32)
        action_space = gymnasium.spaces.Box(-1.0, 1.0, (len(self.segment_starts_s) * self.action_size,), np.float32)
        super().__init__(self.num_teams, observation_space, action_space)

    def _zeros(self) -> np.ndarray:
        return np.zeros((self.num_envs, 1), np.float32)

    def reset(self):
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._zeros()

    def step_async(self, actions: np.ndarray) -> None:
        from quadform_env.task.task import check_actions

        expected = (self.num_envs, self.action_space.shape[0])
        self._actions = np.clip(check_actions(actions, expected, "actions"), -1.0, 1.0)

    def deployed(self, actions: np.ndarray, repeat: int | None = None):
        """The policy that flies ``actions`` (:func:`~baselines.held.episodic_policy`), through the
        safety filter when there is one."""
        policy = episodic_policy(self.policy, actions, self.segment_starts_s, repeat)
        if self.safety_filter is None:
            return policy
        from baselines.safety import FILTERS

        return FILTERS[self.safety_filter](policy)

    def episode_rewards(self, actions: np.ndarray, seeds) -> tuple[np.ndarray, list[dict]]:
        """ln(J_ref / J) of each team's action (B, S A) on its seed, and the episodes' metrics."""
        policy = self.deployed(actions, self.num_followers)
        scenario = EvalScenario("train", self.scenario_options, tuple(int(s) for s in seeds))
        result = rollout_scenario(policy, scenario, self.env_options)
        costs = np.array([e["cost"] for e in result.episodes])
        self.follower_transitions += sum(e["steps"] for e in result.episodes) * self.num_followers
        reference = self.reference(seeds)
        if self.reward == "ratio":
            return 1.0 - costs / reference, result.episodes
        return np.log(reference) - np.log(np.maximum(costs, 1e-12)), result.episodes

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        seeds = self.rng.choice(TRAIN_SEEDS, self.num_envs, replace=False)
        rewards, _ = self.episode_rewards(actions, seeds)
        infos = [
            {"terminal_observation": np.zeros(1, np.float32), "TimeLimit.truncated": False, "seed": int(s)}
            for s in seeds
        ]
        return self._zeros(), rewards.astype(np.float32), np.ones(self.num_envs, dtype=bool), infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [getattr(self, method_name)(*method_args, **method_kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)


def _validation_callback(run_dir: Path, every: int, env: EpisodeDecisionVecEnv, history: list, wall_start: list):
    from stable_baselines3.common.callbacks import BaseCallback

    from baselines.reports import history_entry
    from baselines.scoring import report

    class Validation(BaseCallback):
        """Score the deterministic schedule on the ``validation`` suite every ``every`` updates."""

        def __init__(self) -> None:
            super().__init__()
            self.rollouts = 0  # SB3 updates once after each rollout
            self.validated_after: int | None = None
            self.best = -math.inf

        def _on_training_start(self) -> None:
            self._validate(0)

        def _on_step(self) -> bool:
            return True

        def _on_rollout_start(self) -> None:
            updates = self.rollouts
            if updates and updates % every == 0:
                self._validate(updates)

        def _on_rollout_end(self) -> None:
            self.logger.record("time/follower_transitions", env.follower_transitions)
            self.rollouts += 1

        def _on_training_end(self) -> None:
            if self.validated_after != self.rollouts:
                self._validate(self.rollouts)

        def _validate(self, updates: int) -> None:
            self.validated_after = updates
            schedule = deterministic_schedule(self.model, len(env.segment_starts_s), env.action_size)
            policy = env.deployed(schedule.reshape(-1))
            result = report(policy, "current", validation_suite(env.task_options), env.env_options)
            entry = history_entry(result, env.follower_transitions)
            entry |= {"wall_seconds": round(time.monotonic() - wall_start[0], 1), "action": schedule.tolist()}
            history.append(entry)
            (run_dir / "evaluations.json").write_text(json.dumps(history, indent=2) + "\n")
            if result["score"] is not None:
                self.logger.record("eval/score", result["score"])
                if result["score"] > self.best:
                    self.best = result["score"]
                    self.model.save(run_dir / "best_model.zip")

    return Validation()


def _random_stable_start(seed: int, task_options: dict) -> np.ndarray:
    """A random stable θ action for ``linear-snap`` (:func:`~baselines.linear.random_stable_action`),
    drawn from ``seed`` on the graph of the task of ``task_options``."""
    from baselines.linear import random_stable_action
    from quadform_env.control.certificate import consensus_spectrum
    from quadform_env.task.config import build_task

    spectrum = consensus_spectrum(build_task(**task_options).scenario.topology).real
    return random_stable_action(np.random.default_rng(seed), spectrum)


def _start_at(model, action: np.ndarray) -> None:
    """Set the deterministic action of a model whose policy network is its output bias (net_arch
    empty) to ``action``. PPO's mean is the action; SAC's mean μ is squashed, action = low +
    (tanh μ + 1)(high − low)/2, so μ = atanh of the action scaled to [−1, 1] (an action on the
    box's edge is moved 1e-6 inside it)."""
    import torch

    if hasattr(model.policy, "action_net"):  # PPO
        net, bias = model.policy.action_net, np.asarray(action, dtype=np.float64)
    else:  # SAC
        net = model.policy.actor.mu
        bias = np.arctanh(np.clip(model.policy.scale_action(np.asarray(action, dtype=np.float64)), -1 + 1e-6, 1 - 1e-6))
    with torch.no_grad():
        net.weight.zero_()
        net.bias.copy_(torch.as_tensor(bias, dtype=net.bias.dtype))


def check_arguments(args: argparse.Namespace) -> None:
    """Raise ``ValueError`` naming the option whose value cannot work; a ``--num-teams`` not given
    becomes the learner's and policy's default (:func:`default_teams`)."""
    from quadform_env._validation import check_count

    if args.policy not in EPISODIC_POLICIES:
        raise ValueError(f"--policy must be one of {list(EPISODIC_POLICIES)}, got {args.policy!r}")
    if args.init not in ("zero", "random-stable", "tuned"):
        raise ValueError(f"--init must be zero, random-stable or tuned, got {args.init!r}")
    if args.init == "random-stable" and args.policy != "linear-snap":
        raise ValueError("--init random-stable applies to --policy linear-snap only")
    if args.init == "tuned" and args.policy not in LINEAR_POLICIES:
        raise ValueError(f"--init tuned applies to --policy {' or '.join(LINEAR_POLICIES)} only")
    if args.world not in WORLDS:
        raise ValueError(f"--world must be one of {list(WORLDS)}, got {args.world!r}")
    if args.world != "free" and args.policy not in LINEAR_POLICIES:
        raise ValueError(
            f"--world {args.world} trains the snap-mode linear laws: --policy {' or '.join(LINEAR_POLICIES)}"
        )
    if args.policy == "linear-snap" and args.segments:
        raise ValueError("--segments apply to the gains and linear-integral policies, not 'linear-snap'")
    if args.reward not in REWARDS:
        raise ValueError(f"--reward must be one of {list(REWARDS)}, got {args.reward!r}")
    if args.algo not in DEFAULT_HYPERPARAMS:
        raise ValueError(f"--algo must be one of {list(DEFAULT_HYPERPARAMS)}, got {args.algo!r}")
    if args.num_teams is None:  # the learner's default
        args.num_teams = default_teams(args.algo, args.policy)
    for name in ("num_teams", "validate_every", "threads"):
        check_count(getattr(args, name), f"--{name.replace('_', '-')}")
    if args.max_minutes is not None and not (math.isfinite(args.max_minutes) and args.max_minutes > 0):
        raise ValueError(f"--max-minutes must be a finite number > 0, got {args.max_minutes!r}")
    check_count(args.episodes, "--episodes")
    starts = [0.0, *args.segments]
    if any(not math.isfinite(t) for t in starts) or any(b <= a for a, b in itertools.pairwise(starts)):
        raise ValueError(f"--segments must be increasing times > 0 [s], got {args.segments}")


def train_episodic(args: argparse.Namespace) -> Path:
    """Run one training (module docstring); returns the run folder."""
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import CallbackList
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecMonitor

    from .callbacks import ProgressBar, WallClockBudget
    from .plots import learning_curve
    from .train import make_sb3_model, parse_assignments, versions

    check_arguments(args)
    torch.set_num_threads(args.threads)
    hyperparams = default_hyperparams(args.algo, args.policy) | parse_assignments(args.set or [])
    if args.algo == "ppo":
        hyperparams = {"batch_size": args.num_teams} | hyperparams  # one minibatch: the step's episodes
    obstacles = args.world == "obstacles"
    env = EpisodeDecisionVecEnv(
        args.num_teams,
        args.seed,
        (0.0, *args.segments),
        task_options={"free": None, "obstacles": OBSTACLE_TASK, "robust": ROBUST_TASK}[args.world],
        policy=args.policy,
        safety_filter="cbf" if obstacles else None,
        reward=args.reward,
    )
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir or f"runs/{args.algo}_episodic_{args.policy}_s{args.seed}_{stamp}")
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"--run-dir {run_dir} is a file, not a folder")
    run_dir.mkdir(parents=True, exist_ok=True)
    config = {
        "algo": args.algo,
        "decision": "episode",
        "policy": args.policy,
        "init": args.init,
        "env_id": {"obstacles": "quadform/FormationObstacles-v0", "robust": "quadform/FormationRobust-v0"}.get(
            args.world, "quadform/FormationGains-v0" if args.policy == "gains" else "quadform/Formation-v0"
        ),
        "world": args.world,
        "safety_filter": env.safety_filter,
        "reward": env.reward,
        "env_kwargs": env.env_options,
        "task_options": {k: str(v) for k, v in env.scenario_options.items()},
        "segment_starts_s": list(env.segment_starts_s),
        "num_teams": args.num_teams,
        "num_followers": env.num_followers,
        "episodes": args.episodes,
        "max_minutes": args.max_minutes,
        "seed": args.seed,
        "hyperparams": hyperparams,
        "command": getattr(args, "command_line", None) or "python -m training.episodic " + shlex.join(sys.argv[1:]),
        "versions": versions(),
        "started": stamp,
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    learner = {"ppo": PPO, "sac": SAC}[args.algo]
    model = make_sb3_model(learner, "MlpPolicy", VecMonitor(env), seed=args.seed, device="cpu", verbose=0,
                           **hyperparams)  # fmt: skip
    if args.init == "random-stable":
        _start_at(model, _random_stable_start(args.seed, env.task_options))
    elif args.init == "tuned":  # the shipped tuned law of TUNED_STARTS
        from baselines.analytic import load_tuned_gains, tuned_gains_path
        from baselines.linear import law_action

        tuned = law_action(load_tuned_gains(tuned_gains_path(*TUNED_STARTS[args.policy, args.world])))
        _start_at(model, np.tile(tuned, len(env.segment_starts_s)))  # every segment at the tuned law
    model.set_logger(configure(str(run_dir), ["csv"]))
    history: list = []
    wall_start = [time.monotonic()]
    callbacks = [_validation_callback(run_dir, args.validate_every, env, history, wall_start)]
    budget = None
    if args.max_minutes:
        budget = WallClockBudget(60.0 * args.max_minutes)
        callbacks.append(budget)
    if not args.no_progress:
        callbacks.append(ProgressBar(args.episodes, None if budget is None else budget.seconds))
    try:
        model.learn(total_timesteps=args.episodes, callback=CallbackList(callbacks))
    finally:
        model.logger.close()  # its CSV file, not left to the garbage collector
    elapsed = time.monotonic() - wall_start[0]
    model.save(run_dir / "model.zip")
    final = deterministic_schedule(model, len(env.segment_starts_s), env.action_size)
    config["finished"] = {
        "wall_seconds": round(elapsed, 1),
        "timesteps_done": int(env.follower_transitions),
        "episodes_done": int(model.num_timesteps),
        "stopped_by_budget": bool(budget and budget.stopped_early),
        "final_action": final.tolist(),
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    learning_curve(run_dir)
    print(f"trained on {model.num_timesteps} episodes in {elapsed / 60:.1f} min; run folder: {run_dir}")
    scored = [e for e in history if e["score"] is not None]
    if scored:
        print(f"last validation score against the paper's law: {scored[-1]['score']:.3f}")
    return run_dir


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.episodic", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--algo", default="ppo", help="ppo (default) or sac")
    parser.add_argument(
        "--policy",
        default="gains",
        help="what a decision sets: gains (default), linear-snap or linear-integral (linear laws, from scratch)",
    )
    parser.add_argument(
        "--init",
        default="zero",
        help="the linear laws' start: zero (default), random-stable (a random stable θ, linear-snap) or tuned "
        "(the shipped tuned law: standard's, robust's for --world robust, the robust integral law's for "
        "linear-integral; each θ within its bound)",
    )
    parser.add_argument(
        "--world",
        default="free",
        help="free (default); obstacles: one obstacle layout per episode, the policy and the reference law "
        "flown through the CBF safety filter; robust: one world of the robust suite per episode (the linear "
        "laws only)",
    )
    parser.add_argument(
        "--reward", default="log", help="log (default): ln(J_ref / J); ratio: 1 - J / J_ref (module docstring)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the learner and of the training seeds' draw")
    parser.add_argument(
        "--num-teams",
        type=int,
        default=None,
        help="teams (episodes) per learner step (PPO 64, SAC 32; SAC on linear-integral 128)",
    )
    parser.add_argument("--episodes", type=int, default=200_000, help="team episodes at most (200 000)")
    parser.add_argument("--max-minutes", type=float, default=None, help="wall-clock budget [min]")
    parser.add_argument("--segments", type=float, nargs="*", default=[], help="start times [s] of later segments")
    parser.add_argument("--validate-every", type=int, default=10, help="learner updates between validations (10)")
    parser.add_argument("--set", nargs="*", metavar="KEY=VALUE", help="override a hyperparameter (a Python literal)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1)")
    parser.add_argument(
        "--run-dir", default=None, help="run folder (default runs/<algo>_episodic_<policy>_s<seed>_<time>)"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    from .train import run_reporting_errors

    return run_reporting_errors(train_episodic, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
