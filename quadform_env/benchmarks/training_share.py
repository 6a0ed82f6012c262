"""The environment's share of a PPO training run's wall time, measured with cProfile.

Runs ``quadform train`` (PPO on ``quadform/Formation-v0`` with the packaged hyperparameters)
under the profiler and reports the time spent inside the VecEnv's ``step_wait`` and ``reset``
(the whole environment: actions, physics, observations, rewards, auto-reset) against the
time of ``model.learn``, plus the largest other consumers; then runs it again without the
profiler, with a clock around those two methods (cProfile's per-call cost inflates code made
of many small Python calls, on both sides).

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


def _args(folder: str, timesteps: int, env_id: str):
    from training.train import build_parser

    return build_parser().parse_args([
        "--algo", "ppo", "--env", env_id, "--timesteps", str(timesteps), "--run-dir", str(Path(folder) / "run"),
        "--no-progress", "--eval-freq", str(10**12), "--checkpoint-freq", str(10**12),
    ])  # fmt: skip


def measure_wall_clock(timesteps: int, env_id: str) -> dict:
    """Without the profiler: time ``step_wait`` and ``reset`` with a clock around them."""
    import time

    from quadform_env.envs.sb3 import FormationVecEnv
    from training.train import train

    spent = {"env": 0.0}
    originals = {name: getattr(FormationVecEnv, name) for name in ("step_wait", "reset")}

    def timed(name):
        def wrapper(self, *args, **kwargs):
            start = time.perf_counter()
            try:
                return originals[name](self, *args, **kwargs)
            finally:
                spent["env"] += time.perf_counter() - start

        return wrapper

    for name in originals:
        setattr(FormationVecEnv, name, timed(name))
    try:
        with tempfile.TemporaryDirectory() as folder:
            start = time.perf_counter()
            train(_args(folder, timesteps, env_id))
            total = time.perf_counter() - start
    finally:
        for name, method in originals.items():
            setattr(FormationVecEnv, name, method)
    return {"total_s": total, "env_s": spent["env"], "env_share": spent["env"] / total}


def measure(timesteps: int = 300_000, env_id: str = "quadform/Formation-v0") -> dict:
    from training.train import train

    with tempfile.TemporaryDirectory() as folder:
        args = _args(folder, timesteps, env_id)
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
        "wall_clock": measure_wall_clock(timesteps, env_id),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--out", default=None, help="write the result as JSON here")
    args = parser.parse_args(argv)
    result = measure(args.timesteps)
    print(f"# {result['command']}")
    clock = result["wall_clock"]
    print(
        f"cProfile: model.learn {result['learn_s']:.1f} s; environment (step_wait + reset): {result['env_s']:.2f} s "
        f"= {100 * result['env_share']:.1f} % of training; PPO updates: {result['ppo_update_s']:.1f} s; "
        f"the rest (policy inference during rollouts, buffers, logging): {result['other_s']:.1f} s"
    )
    print(f"clock (no profiler): training {clock['total_s']:.1f} s, environment {clock['env_s']:.2f} s "
          f"= {100 * clock['env_share']:.1f} %")  # fmt: skip
    if args.out:
        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
