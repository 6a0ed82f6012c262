r"""Augmented random search of a residual on the strongest analytic law.

Usage::

    python -m training.ars --seed 0 --max-minutes 25 --run-dir training/results/ars_residual_s0

trains a :class:`~baselines.residual.ResidualPolicy` (a learned linear residual W on top of the
base law, default ``tuned-integral:robust``) in the robust world (``--disturbances robust``: the
nominal world or one preset per episode, as ``quadform/FormationRobust-v0``), and
``quadform eval --policy <run folder> --suite robust`` scores it.

**Why random search.** The per-step credit signal of an action is at the noise floor (the
correlation of one step's exploration with the return-to-go is ≤ 0.005, ``python -m
training.signal``), and policy-gradient learners drift away from the law (user guide,
docs/guide/leaderboard.md). Random search in weight space needs no per-step credit: it compares whole episodes.
It is ARS V2-t (Mania, Guy & Recht, "Simple random search provides a competitive approach to
reinforcement learning", NeurIPS 2018) with common random numbers:

1. draw P directions δ_k (4, F) ~ N(0, I) and m·P training seeds (0 … 899), m per direction
   (``--seeds-per-direction``);
2. roll out W + ν δ_k and W − ν δ_k on the *same* m seeds: the two populations run as two
   batches of m P teams reset from the same seeds in the same order, so initial states,
   disturbance draws and per-step noise are identical and the pair differs only by ±ν δ_k;
3. the return r⁺_k (r⁻_k) is the mean over its m episodes of −ln J (J the scorer's episode
   cost), so that a relative improvement counts alike in every world (the ``robust`` score is
   the geometric mean of cost ratios over the worlds, which the mixture draws uniformly);
4. keep the b directions with the largest |r⁺_k − r⁻_k| and step
   W ← W + α / (b σ_d) Σ_k (r⁺_k − r⁻_k) δ_k, σ_d the standard deviation of those b differences.

Step 4 departs from ARS V2-t, which keeps the largest max(r⁺_k, r⁻_k) and divides by the
standard deviation σ_R of the 2b returns themselves. With common random numbers the seed's own
difficulty (here −ln J varies by ±0.4 from seed to seed, the pair's difference by ~0.01) cancels
in r⁺ − r⁻ but not in max(r⁺, r⁻) or σ_R: V2-t would keep the easy seeds and shrink its step by
the seeds' spread (a test on a noisy quadratic shows it stalling where this rule converges).

The feature statistics μ, σ come from the base law's own rollouts on training seeds and stay
frozen. Every ``--validate-every`` iterations the current W is scored like the ``robust``
suite (the nominal world and each preset) on the validation seeds 900 … 999 (training seeds,
never evaluation seeds), against the base law on the same seeds. ``policy.npz`` holds the W of
the best validation score (W = 0, the base law itself, scores 1 by construction, so the selected
policy is never worse there), ``final_policy.npz`` the last W (validated too, also when the
budget stops the run between validations).

**From scratch** (``--base zero --residual-scale 1``): the policy is a = tanh(W x) alone, no law
inside it, started at W = 0 (no action). x are the raw features in their own units (μ = 0, σ = 1:
a law through the origin, as the paper's is linear in the consensus errors), and validation
scores are against the paper's law (``feedforward``), W = 0 scoring far below 1.

At W = 0 each axis is a chain of four integrators, and almost every small W destabilises it
(the poles of s⁴ + ε(…) grow like |ε|^{1/4}: W ~ 10⁻³ gives ~15 m of error over a 30 s episode),
for both signs of a direction, so full-length episodes give random search no usable comparison.
``--horizons c₁ c₂ …`` is a curriculum: training episodes of c₁ control steps for the first
``--horizon-iterations`` iterations, then c₂, …, then the task's own length. On a short
episode the error does not yet grow, and what lowers its cost is to drive the error down.
Validation always flies the task's own length. Where most directions end their episodes at
the divergence bound, −ln J rewards ending sooner (less cost accumulated before the penalty);
``--charge-full-horizon`` charges an episode of t < T steps J T / t instead, so surviving
longer never pays less (episodes that run to T are charged J, unchanged).

The defaults (α = 5.3e-4, ν = 0.045, P = 8, b = 4, m = 1, ρ = 0.1) are the best of the Optuna
search of :mod:`training.search` (user guide, docs/guide/leaderboard.md).

A run folder holds ``config.yaml`` (``algo: ars``, the base law, options, command, versions),
``policy.npz``, ``final_policy.npz``, ``progress.csv`` (per iteration), ``evaluations.json``
(validation scores against the base law) and ``learning_curve.png``.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import yaml

#: Seeds of the training rollouts and of the validation (both training seeds; evaluation
#: suites use 1000 and up).
TRAIN_SEEDS = np.arange(0, 900)
VALIDATION_SEEDS = np.arange(900, 1000)
#: With ``--base zero`` (from scratch) validation scores are against the paper's law.
FROM_SCRATCH_REFERENCE = "feedforward"
#: Columns of ``progress.csv`` (SB3's names where SB3 has one, so the plots read both).
PROGRESS_FIELDS = (
    "iteration",
    "time/total_timesteps",
    "rollout/ep_rew_mean",
    "train/mean_log_cost",
    "train/return_std",
    "train/weight_norm",
    "time/wall_seconds",
)


def ars_step(weights: np.ndarray, deltas: np.ndarray, plus: np.ndarray, minus: np.ndarray, step_size: float, top: int):
    """One update of random search with common random numbers (step 4 of the module docstring).

    Args:
        weights: W, any shape S.
        deltas: the P directions, (P,) + S.
        plus, minus: returns r⁺, r⁻ (P,) of W ± ν δ_k (higher is better).
        step_size: α.
        top: b ≤ P, the directions kept.

    Returns the new W; a zero σ_d (all kept differences equal) leaves W unchanged.
    """
    difference = np.asarray(plus, dtype=np.float64) - np.asarray(minus, dtype=np.float64)
    keep = np.argsort(-np.abs(difference), kind="stable")[:top]
    spread = float(np.std(difference[keep]))
    if spread == 0.0:
        return weights.copy()
    return weights + step_size / (top * spread) * np.tensordot(difference[keep], deltas[keep], axes=1)


def episode_returns(result, horizon: int | None = None) -> np.ndarray:
    """r = −ln J per episode of a :class:`~baselines.rollout.ScenarioResult` (J > 0). With
    ``horizon`` T, an episode that ended after t < T steps is charged J T / t, its mean cost
    per step over the whole horizon (``--charge-full-horizon``)."""
    costs = np.array([e["cost"] for e in result.episodes])
    if horizon is not None:
        costs = costs * horizon / np.array([e["steps"] for e in result.episodes])
    return -np.log(np.maximum(costs, 1e-12))


def validation_scenarios(count: int):
    """The ``robust`` suite's worlds on the first ``count`` validation seeds."""
    from baselines.suites import SUITES, EvalScenario

    seeds = tuple(int(s) for s in VALIDATION_SEEDS[:count])
    return [EvalScenario(s.name, s.options, seeds) for s in SUITES["robust"]]


class _FeatureRecorder:
    """The base law acting, recording the raw features x = (o, Z) of every step."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.rows: list[np.ndarray] = []

    def bind(self, task) -> None:
        self.probe.bind(task)

    def predict(self, obs, state=None, episode_start=None, deterministic: bool = True):
        actions, state = self.probe.predict(obs, state, episode_start)
        self.rows.append(self.probe.raw_features(np.asarray(obs, dtype=np.float64)))
        return actions, state


def feature_statistics(base, kind: str, features: int, scenario, env_options: dict) -> tuple[np.ndarray, np.ndarray]:
    """μ and σ (F,) of the raw features of ``kind`` under the base law on ``scenario``."""
    from baselines.residual import STD_FLOOR, ResidualPolicy
    from baselines.rollout import rollout_scenario

    probe = ResidualPolicy(base, np.zeros((4, features)), np.zeros(features), np.ones(features), features=kind)
    recorder = _FeatureRecorder(probe)
    rollout_scenario(recorder, scenario, env_options)
    rows = np.concatenate(recorder.rows)
    rows = rows[np.all(np.isfinite(rows), axis=1)]
    return rows.mean(axis=0), np.maximum(rows.std(axis=0), STD_FLOOR)


def check_arguments(args: argparse.Namespace) -> None:
    """Raise ``ValueError`` naming the option whose value cannot work."""
    from baselines.loading import BUILTIN_POLICIES
    from quadform_env._validation import check_count
    from quadform_env.disturbances import PRESETS

    if args.base not in BUILTIN_POLICIES or args.base in ("random", "joint", "mpc"):
        raise ValueError(
            f"--base must be zero or an analytic law of {sorted(set(BUILTIN_POLICIES) - {'random', 'joint', 'mpc'})}"
        )
    from baselines.residual import FEATURE_KINDS

    if args.features not in FEATURE_KINDS:
        raise ValueError(f"--features must be one of {list(FEATURE_KINDS)}, got {args.features!r}")
    worlds = ["robust", "none", *PRESETS]
    if args.disturbances not in worlds:
        raise ValueError(f"--disturbances must be one of {worlds}, got {args.disturbances!r}")
    for name in ("directions", "seeds_per_direction", "top", "iterations", "validate_every", "validation_seeds"):
        check_count(getattr(args, name), f"--{name.replace('_', '-')}")
    if args.top > args.directions:
        raise ValueError(f"--top ({args.top}) must be at most --directions ({args.directions})")
    if args.directions * args.seeds_per_direction > TRAIN_SEEDS.size:
        raise ValueError(
            f"--directions x --seeds-per-direction must be at most {TRAIN_SEEDS.size} (the training seeds)"
        )
    if args.validation_seeds > VALIDATION_SEEDS.size:
        raise ValueError(f"--validation-seeds must be at most {VALIDATION_SEEDS.size}")
    for name in ("step_size", "noise", "residual_scale"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"--{name.replace('_', '-')} must be a finite number > 0, got {value!r}")
    if args.max_minutes is not None and not (math.isfinite(args.max_minutes) and args.max_minutes > 0):
        raise ValueError(f"--max-minutes must be a finite number > 0, got {args.max_minutes!r}")
    if args.max_cycles is not None:
        check_count(args.max_cycles, "--max-cycles")
    for cycles in args.horizons:
        check_count(cycles, "--horizons")
    check_count(args.horizon_iterations, "--horizon-iterations")


def train_ars(args: argparse.Namespace) -> Path:
    """Run one ARS training (module docstring); returns the run folder."""
    from baselines.loading import resolve_policy
    from baselines.residual import ResidualPolicy
    from baselines.rollout import rollout_scenario
    from baselines.scoring import score
    from baselines.suites import EvalScenario, policy_options
    from quadform_env.task.config import build_task, explicit_layout

    from .train import versions

    check_arguments(args)
    base, _, base_options, _ = resolve_policy(args.base)
    world = {} if args.disturbances == "none" else {"disturbances": args.disturbances}
    horizon = {} if args.max_cycles is None else {"max_cycles": args.max_cycles}
    env_options = policy_options(explicit_layout(base_options | world))
    task = build_task(**(env_options | world | horizon))
    followers = task.num_followers
    features = ResidualPolicy.feature_count(args.features, task.layout.size, base)
    rng = np.random.default_rng(args.seed)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir or f"runs/ars_{args.disturbances}_s{args.seed}_{stamp}")
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"--run-dir {run_dir} is a file, not a folder")
    run_dir.mkdir(parents=True, exist_ok=True)

    def training_horizon(iteration: int) -> int:
        stage = iteration // args.horizon_iterations
        return args.horizons[stage] if stage < len(args.horizons) else task.max_cycles

    def scenario(seeds, iteration: int = 0):
        cycles = {"max_cycles": training_horizon(iteration)} if args.horizons or horizon else {}
        return EvalScenario("train", world | cycles, tuple(int(s) for s in seeds))

    if args.base == "zero":  # from scratch: a law through the origin, in the features' own units
        mean, std = np.zeros(features), np.ones(features)
    else:
        mean, std = feature_statistics(
            base,
            args.features,
            features,
            scenario(rng.choice(TRAIN_SEEDS, args.directions, replace=False)),
            env_options,
        )

    def population(weights):
        return ResidualPolicy(base, weights, mean, std, args.residual_scale, args.base, followers, args.features)

    validation = [
        EvalScenario(s.name, s.options | horizon, s.seeds) for s in validation_scenarios(args.validation_seeds)
    ]
    if args.disturbances != "robust":
        validation = [EvalScenario("train", world | horizon, validation[0].seeds)]

    def validate(weights):
        policy = ResidualPolicy(base, weights, mean, std, args.residual_scale, args.base, features=args.features)
        return {s.name: rollout_scenario(policy, s, env_options) for s in validation}

    reference_name = FROM_SCRATCH_REFERENCE if args.base == "zero" else args.base
    if args.base == "zero":
        paper = resolve_policy(reference_name)[0]
        reference = {s.name: rollout_scenario(paper, s, env_options) for s in validation}
    else:
        reference = validate(np.zeros((4, features)))
    config = {
        "algo": "ars",
        "env_id": "quadform/FormationRobust-v0" if args.disturbances == "robust" else None,
        "base": args.base,
        "validation_reference": reference_name,
        "disturbances": args.disturbances,
        "env_kwargs": env_options,
        "num_followers": followers,
        "seed": args.seed,
        "hyperparams": {
            "directions": args.directions,
            "seeds_per_direction": args.seeds_per_direction,
            "top": args.top,
            "step_size": args.step_size,
            "noise": args.noise,
            "residual_scale": args.residual_scale,
            "features": args.features,
            "feature_count": features,
            "max_cycles": args.max_cycles,
            "horizons": list(args.horizons),
            "horizon_iterations": args.horizon_iterations,
            "charge_full_horizon": args.charge_full_horizon,
        },
        "validation": {"seeds": [int(s) for s in validation[0].seeds], "every": args.validate_every},
        "max_minutes": args.max_minutes,
        "iterations": args.iterations,
        "command": getattr(args, "command_line", None) or "python -m training.ars " + shlex.join(sys.argv[1:]),
        "versions": versions(),
        "started": stamp,
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))

    weights = np.zeros((4, features))
    start_score = score(validate(weights), reference) if args.base == "zero" else None
    initial = (start_score or {}).get("score", 1.0)
    per_scenario = (start_score or {}).get("per_scenario", {s.name: 1.0 for s in validation})
    best = {"score": initial, "iteration": 0, "weights": weights.copy()}
    history = [{"timesteps": 0, "iteration": 0, "score": initial, "score_per_scenario": per_scenario}]
    transitions = 0

    def record(weights, iteration):
        """Validate W, log it, and keep it if it is the best so far."""
        nonlocal best
        result = score(validate(weights), reference)
        history.append(
            {"timesteps": transitions, "iteration": iteration}
            | {"score": result["score"], "score_per_scenario": result["per_scenario"]}
        )
        (run_dir / "evaluations.json").write_text(json.dumps(history, indent=1) + "\n")
        if result["score"] is not None and result["score"] > best["score"]:
            best = {"score": result["score"], "iteration": iteration, "weights": weights.copy()}

    start = time.monotonic()
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=args.iterations, desc="ars", unit="it")
    with (run_dir / "progress.csv").open("w", newline="") as handle:
        log = csv.DictWriter(handle, PROGRESS_FIELDS)
        log.writeheader()
        iteration = 0
        while iteration < args.iterations:
            if args.max_minutes is not None and time.monotonic() - start > 60.0 * args.max_minutes:
                break
            iteration += 1
            seeds = rng.choice(TRAIN_SEEDS, args.directions * args.seeds_per_direction, replace=False)
            deltas = rng.standard_normal((args.directions, 4, features))
            spread = np.repeat(args.noise * deltas, args.seeds_per_direction, axis=0)  # team k m + j: direction k
            plus = rollout_scenario(population(weights + spread), scenario(seeds, iteration - 1), env_options)
            minus = rollout_scenario(population(weights - spread), scenario(seeds, iteration - 1), env_options)
            r_plus, r_minus = (
                episode_returns(r, training_horizon(iteration - 1) if args.charge_full_horizon else None)
                .reshape(args.directions, args.seeds_per_direction)
                .mean(axis=1)
                for r in (plus, minus)
            )
            weights = ars_step(weights, deltas, r_plus, r_minus, args.step_size, args.top)
            transitions += followers * sum(e["steps"] for e in plus.episodes + minus.episodes)
            costs = np.array([e["cost"] for e in plus.episodes + minus.episodes])
            log.writerow(
                {
                    "iteration": iteration,
                    "time/total_timesteps": transitions,
                    "rollout/ep_rew_mean": float(-costs.mean()),
                    "train/mean_log_cost": float(np.log(costs).mean()),
                    "train/return_std": float(np.std(np.concatenate([r_plus, r_minus]))),
                    "train/weight_norm": float(np.linalg.norm(weights)),
                    "time/wall_seconds": round(time.monotonic() - start, 2),
                }
            )
            handle.flush()
            if iteration % args.validate_every == 0 or iteration == args.iterations:
                record(weights, iteration)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(validation=f"{history[-1]['score']:.4f}", best=f"{best['score']:.4f}")
    if bar is not None:
        bar.close()
    elapsed = time.monotonic() - start
    if history[-1]["iteration"] != iteration:  # stopped by the budget between validations
        record(weights, iteration)
    for name, final in (("policy.npz", best["weights"]), ("final_policy.npz", weights)):
        ResidualPolicy(base, final, mean, std, args.residual_scale, args.base, features=args.features).save(
            run_dir / name
        )
    config["finished"] = {
        "wall_seconds": round(elapsed, 1),
        "timesteps_done": int(transitions),
        "iterations": iteration,
        "stopped_by_budget": iteration < args.iterations,
        "selected_iteration": best["iteration"],
        "selected_validation_score": best["score"],
        "final_validation_score": history[-1]["score"],
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    from .plots import learning_curve

    learning_curve(run_dir, reference=f"{reference_name} = 1, validation seeds")
    print(
        f"ARS: {iteration} iterations, {transitions} transitions in {elapsed / 60:.1f} min; best validation score "
        f"against {reference_name}: {best['score']:.4f} (iteration {best['iteration']}); run folder: {run_dir}"
    )
    return run_dir


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.ars", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--base", default="tuned-integral:robust", help="the analytic law under the residual")
    parser.add_argument("--disturbances", default="robust", help="robust (default), none, or one preset")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--directions", type=int, default=8, help="P, directions per iteration")
    parser.add_argument("--seeds-per-direction", type=int, default=1, help="m, episodes per direction and sign")
    parser.add_argument("--top", type=int, default=4, help="b, directions kept per update")
    parser.add_argument("--step-size", type=float, default=0.00053, help="alpha")
    parser.add_argument("--noise", type=float, default=0.045, help="nu, the exploration in weight space")
    parser.add_argument("--residual-scale", type=float, default=0.1, help="rho, the residual's share of the limits")
    parser.add_argument("--features", default="errors", help="errors (default) or observation")
    parser.add_argument("--iterations", type=int, default=100000)
    parser.add_argument("--max-minutes", type=float, default=None, help="wall-clock budget")
    parser.add_argument("--validate-every", type=int, default=10)
    parser.add_argument("--validation-seeds", type=int, default=8, help="seeds per world of the validation")
    parser.add_argument("--max-cycles", type=int, default=None, help="episode length (default: the task's)")
    parser.add_argument(
        "--horizons", type=int, nargs="*", default=[], help="training episode lengths [control steps] of a curriculum"
    )
    parser.add_argument("--horizon-iterations", type=int, default=200, help="iterations at each of --horizons (200)")
    parser.add_argument(
        "--charge-full-horizon", action="store_true",
        help="charge an episode that ended early its mean cost per step over the whole training horizon",
    )  # fmt: skip
    parser.add_argument("--run-dir", default=None)
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: list[str] | None = None) -> int:
    from .train import run_reporting_errors

    return run_reporting_errors(train_ars, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
