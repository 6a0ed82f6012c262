"""The environment's share of a PPO training run's wall time, measured with cProfile.

Runs ``quadform train`` (PPO on ``quadform/Formation-v0`` with the packaged hyperparameters)
under the profiler and reports the time spent inside the VecEnv's ``step_wait`` and ``reset``
(the whole environment: actions, physics, observations, rewards, auto-reset) against the
time of ``model.learn``, plus the largest other consumers.

Run: ``python -m quadform_env.benchmarks.training_share [--timesteps 300000]``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import tempfile
from pathlib import Path


def measure(timesteps: int = 300_000, env_id: str = "quadform/Formation-v0") -> dict:
    from training.train import build_parser, train

    with tempfile.TemporaryDirectory() as folder:
        args = build_parser().parse_args([
            "--algo", "ppo", "--env", env_id, "--timesteps", str(timesteps), "--run-dir", str(Path(folder) / "run"),
            "--no-progress", "--eval-freq", str(10**12), "--checkpoint-freq", str(10**12),
        ])  # fmt: skip
        profiler = cProfile.Profile()
        profiler.enable()
        train(args)
        profiler.disable()
    stats = pstats.Stats(profiler)
    entries = stats.stats  # (file, line, name) -> (cc, nc, tt, ct, callers)

    def cumulative(predicate) -> float:
        return sum(v[3] for k, v in entries.items() if predicate(k))

    learn = cumulative(lambda k: k[2] == "learn" and "on_policy_algorithm" in k[0])
    env_step = cumulative(lambda k: k[2] == "step_wait" and k[0].endswith("envs/sb3.py"))
    env_reset = cumulative(lambda k: k[2] == "reset" and k[0].endswith("envs/sb3.py"))
    train_update = cumulative(lambda k: k[2] == "train" and k[0].endswith("ppo.py"))
    return {
        "command": f"python -m quadform_env.benchmarks.training_share --timesteps {timesteps}",
        "env_id": env_id,
        "timesteps": timesteps,
        "learn_s": learn,
        "env_s": env_step + env_reset,
        "env_share": (env_step + env_reset) / learn if learn else None,
        "ppo_update_s": train_update,
        "other_s": learn - train_update - env_step - env_reset,  # policy inference in rollouts, buffers, logging
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--out", default=None, help="write the result as JSON here")
    args = parser.parse_args(argv)
    result = measure(args.timesteps)
    print(f"# {result['command']}")
    print(f"model.learn: {result['learn_s']:.1f} s; environment (step_wait + reset): {result['env_s']:.2f} s "
          f"= {100 * result['env_share']:.1f} % of training; PPO updates: {result['ppo_update_s']:.1f} s; "
          f"the rest (policy inference during rollouts, buffers, logging): {result['other_s']:.1f} s")  # fmt: skip
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
