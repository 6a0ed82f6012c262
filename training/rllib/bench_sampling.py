"""Env steps per second of RLlib's sampling routes for the formation task, side by side.

Usage::

    python -m training.rllib.bench_sampling                 # about three minutes on two cores
    python -m training.rllib.bench_sampling --quick --out bench_out/rllib_sampling.json

Part 1, **per env runner** (one runner in this process, one torch thread, the same RLModule on
every route, exploration on, ``sample()`` timed after a warm-up):

- ``plain``: RLlib's stock ``MultiAgentEnvRunner`` on
  ``ParallelPettingZooEnv(formation_v0.parallel_env())``, as a new user would run it
  (one team per runner, no observation normaliser);
- ``stock vector``: the same runner with B PettingZoo sub-envs (``num_envs_per_env_runner=B``);
- ``batched``: :class:`~training.rllib.env_runner.FormationEnvRunner`, B teams in one array
  (with the shared observation normaliser, as in training).

An env step is one step of one team (six followers on the default task: six agent steps).

Part 2, **scaling across env runners** (Ray actors, the batched runner): agent steps sampled
per second by 1 and 2 runners sampling in parallel, and the agent steps per second of whole
PPO iterations (sampling, the learner's update in the driver, weight sync).
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import sys
import time
from pathlib import Path

MODEL = {"fcnet_hiddens": [128, 128], "fcnet_activation": "tanh", "vf_share_layers": False, "free_log_std": True}


def _config(sampler: str, envs: int, normalize: bool, runners: int = 1, batch: int = 12288):
    from .config import build_config

    hyperparams = {
        "sampler": sampler,
        "normalize": normalize,
        "train_batch_size": batch,
        "minibatch_size": 1536,
        "num_epochs": 5,
        "model": MODEL,
    }
    return build_config({}, hyperparams, num_env_runners=runners, envs_per_runner=envs, num_learners=0, seed=0)


def make_runner(sampler: str, envs: int, normalize: bool):
    """One env runner built in this process, warmed up (kernels compiled, buffers allocated)."""
    from ray.rllib.env.multi_agent_env_runner import MultiAgentEnvRunner

    from .env_runner import FormationEnvRunner

    config = _config(sampler, envs, normalize)
    config.env_runners(num_env_runners=0)  # the runner lives here and samples itself
    cls = FormationEnvRunner if sampler == "batched" else MultiAgentEnvRunner
    runner = cls(config=config)
    runner.sample(num_timesteps=_chunk(envs))
    return runner


#: Team steps per ``sample()`` call on every route (the default training config takes 64: a
#: batch of 12 288 agent steps from 32 teams of six).
STEPS_PER_CALL = 64


def _chunk(envs: int) -> int:
    """Agent steps per ``sample()`` call: :data:`STEPS_PER_CALL` steps of all teams."""
    return 6 * envs * STEPS_PER_CALL


def sample_round(runner, envs: int, seconds: float) -> tuple[int, float, float]:
    """``(env steps, wall seconds, CPU seconds of this process)`` of ``sample()`` calls for ``seconds``."""
    steps, start, cpu = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        steps += sum(len(e) for e in runner.sample(num_timesteps=_chunk(envs)))
    return steps, time.perf_counter() - start, time.process_time() - cpu


def runner_rates(routes: list[tuple[str, int, bool]], seconds: float, rounds: int) -> list[dict]:
    """Env steps per second of each route, measured in interleaved rounds (the machine is
    shared: each route's best round is its figure; CPU-time rates are given beside)."""
    runners = [make_runner(*route) for route in routes]
    best = [0.0] * len(routes)
    cpu_rate = [0.0] * len(routes)
    for _ in range(rounds):
        for i, ((_, envs, _), runner) in enumerate(zip(routes, runners, strict=True)):
            steps, wall, cpu = sample_round(runner, envs, seconds / rounds)
            best[i] = max(best[i], steps / wall)
            cpu_rate[i] = max(cpu_rate[i], steps / max(cpu, 1e-9))
    for runner in runners:
        runner.stop()
    return [
        {"sampler": s, "envs": b, "normalize": nrm, "env_steps_per_s": best[i], "env_steps_per_cpu_s": cpu_rate[i]}
        for i, (s, b, nrm) in enumerate(routes)
    ]


def cluster_rates(runners: int, envs: int, seconds: float) -> dict:
    """Agent steps per second: parallel sampling of ``runners`` Ray actors, and whole PPO iterations."""
    config = _config("batched", envs, True, runners=runners)
    algo = config.build_algo()
    group = algo.env_runner_group
    group.foreach_env_runner(lambda r: len(r.sample()), local_env_runner=False)  # warm-up
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        counts = group.foreach_env_runner(lambda r: sum(e.agent_steps() for e in r.sample()), local_env_runner=False)
        steps += sum(counts)
    sampled = steps / (time.perf_counter() - start)
    algo.train()  # warm-up of the learner
    iterations, start = 0, time.perf_counter()
    before = algo.metrics.peek(("env_runners", "num_env_steps_sampled_lifetime"), default=0)
    while time.perf_counter() - start < seconds or iterations < 2:
        result = algo.train()
        iterations += 1
    after = result["env_runners"]["num_env_steps_sampled_lifetime"]
    trained = 6 * (after - before) / (time.perf_counter() - start)
    algo.stop()
    return {
        "runners": runners,
        "envs": envs,
        "sampling_agent_steps_per_s": sampled,
        "training_agent_steps_per_s": trained,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m training.rllib.bench_sampling", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter rounds, fewer batch sizes")
    parser.add_argument("--seconds", type=float, default=None, help="timed seconds per measurement")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds per route (default 5)")
    parser.add_argument("--out", default=None, help="write the figures as JSON here")
    args = parser.parse_args(argv)
    import ray
    import torch

    torch.set_num_threads(1)
    seconds = args.seconds or (3.0 if args.quick else 8.0)
    command = "python -m training.rllib.bench_sampling " + " ".join(shlex.quote(a) for a in (argv or sys.argv[1:]))
    print(f"command: {command}")
    print(f"machine: {platform.machine()}, {platform.processor() or '?'}, python {platform.python_version()}, "
          f"ray {ray.__version__}, torch {torch.__version__}")  # fmt: skip
    sizes = (16, 64) if args.quick else (1, 16, 64, 256)
    routes = [("pettingzoo", 1, False), ("pettingzoo", 16, False)] + [("batched", b, True) for b in sizes]
    rows = runner_rates(routes, seconds, rounds=args.rounds)
    plain, plain_cpu = rows[0]["env_steps_per_s"], rows[0]["env_steps_per_cpu_s"]
    print(f"\nper env runner (this process, 1 torch thread; best of {args.rounds} interleaved rounds):")
    print("env steps/s of wall time and per CPU second of this process; one team step = 6 agent steps")
    print(f"  {'route':<14} {'teams':>6} {'env steps/s':>12} {'vs plain':>9} {'per CPU s':>10} {'vs plain':>9}")
    names = {"pettingzoo": "stock vector", "batched": "batched"}
    for i, row in enumerate(rows):
        name = "plain" if i == 0 else names[row["sampler"]]
        rate, cpu = row["env_steps_per_s"], row["env_steps_per_cpu_s"]
        print(
            f"  {name:<14} {row['envs']:>6} {rate:>12.4g} {rate / plain:>8.1f}x {cpu:>10.4g} {cpu / plain_cpu:>8.1f}x"
        )
    from .train import init_ray

    init_ray(None, num_cpus=3)
    scaling = [cluster_rates(r, 64, seconds) for r in (1, 2)]
    ray.shutdown()
    print("\nenv runners as Ray actors (batched, 64 teams each): agent steps/s")
    print(f"  {'runners':>7} {'sampling':>10} {'PPO iterations':>15}")
    for row in scaling:
        sampled, trained = row["sampling_agent_steps_per_s"], row["training_agent_steps_per_s"]
        print(f"  {row['runners']:>7} {sampled:>10.4g} {trained:>15.4g}")
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"command": command, "per_runner": rows, "scaling": scaling}, indent=2) + "\n")
        print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
