"""The deterministic actions a trained policy takes on a suite's rollouts: per action component,
the mean and the standard deviation over every follower and decision of every scenario.

Usage::

    python -m training.actions training/results/ppo_gains_s0 --suite validation

It says whether training moved a policy's mean action away from where it started. In the
``gains``, ``setpoint`` and ``residual`` modes the zero action is the law, and a policy whose
mean never left zero flies the law: the gains-mode PPO entry's mean stays within 0.04 of zero,
in a box where the tuned gains sit at (0.92, 0.73, −0.51, −0.88, 0.92, 0.85). The policy is
loaded as ``quadform eval --policy`` loads it, with the options it was trained with, and flown
on the suite's scenarios exactly as the scorer flies it (:func:`baselines.rollout.evaluate`).
Actions are in the action space's units ([−1, 1] per component). Prints one row per component;
``--out`` also writes them as JSON with the command, the machine and the date.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

import numpy as np


class RecordingPolicy:
    """``policy`` that keeps every batch of actions its ``predict`` returns (``actions``: a list
    of arrays (k, A) for a per-follower policy, (k, N A) for a team policy)."""

    def __init__(self, policy) -> None:
        self.policy = policy
        self.actions: list[np.ndarray] = []
        if callable(getattr(policy, "bind", None)):
            self.bind = policy.bind

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        actions, state = self.policy.predict(observation, state, episode_start, deterministic=deterministic)
        self.actions.append(np.array(actions, dtype=np.float64, copy=True))
        return actions, state


def action_statistics(policy, options: dict, team_policy: bool = False, suite: str = "validation") -> dict:
    """``{"mean", "std", "decisions"}`` of ``policy``'s deterministic actions on ``suite`` (env
    ``options`` as :func:`baselines.rollout.evaluate` takes them): mean and std per action
    component (lists of A floats) over every follower and decision, and the number of follower
    decisions they average."""
    from baselines.rollout import evaluate
    from quadform_env.task.config import build_task

    recorder = RecordingPolicy(policy)
    evaluate(recorder, suite, options, team_policy)
    size = build_task(**options).action_size
    actions = np.concatenate([a.reshape(-1, size) for a in recorder.actions])
    return {"mean": actions.mean(axis=0).tolist(), "std": actions.std(axis=0).tolist(), "decisions": len(actions)}


def run_action_statistics(run: str, suite: str = "validation") -> dict:
    """:func:`action_statistics` of the policy at ``run`` (a run folder, a model or a built-in
    policy name), loaded as ``quadform eval --policy`` loads it."""
    from baselines.loading import resolve_policy

    policy, _, options, team = resolve_policy(run)
    return action_statistics(policy, options, team, suite)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.actions", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", help="a run folder, a trained model or a built-in policy name")
    parser.add_argument("--suite", default="validation", help="the suite whose rollouts it flies (validation)")
    parser.add_argument("--out", default=None, help="also write the statistics to this JSON file")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from baselines.loading import BUILTIN_POLICIES

    if not Path(args.run).exists() and args.run not in BUILTIN_POLICIES:
        print(f"error: {args.run}: no such run folder, model or built-in policy", file=sys.stderr)
        return 2
    try:
        stats = run_action_statistics(args.run, args.suite)
    except (TypeError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    from baselines.reports import text_table
    from quadform_env.provenance import provenance

    rows = [("component", "mean", "std")]
    pairs = enumerate(zip(stats["mean"], stats["std"], strict=True))
    rows += [(str(k), f"{m:+.3f}", f"{s:.3f}") for k, (m, s) in pairs]
    print(text_table(rows))
    print(f"{stats['decisions']} follower decisions on the {args.suite} suite")
    if args.out:
        command = "python -m training.actions " + shlex.join(sys.argv[1:] if argv is None else argv)
        record = {"run": args.run, "suite": args.suite} | stats | provenance(command)
        Path(args.out).write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
