"""TorchRL throughput: the native batched env beside TorchRL's PettingZoo wrapper, in one run.

Routes, all on the default training task (six followers) with zero actions, stepped by
``step_and_maybe_reset`` as collectors and ``rollout`` do (auto-reset included):

- ``task``: ``FormationTask.step`` of B teams alone (numpy in and out), the engine's floor;
- ``native``: :class:`~quadform_env.envs.torchrl.FormationTorchRLEnv`, B teams in one
  ``EnvBase`` (one engine call per step for all teams);
- ``wrapper``: ``torchrl.envs.PettingZooWrapper(formation_v0.parallel_env())`` as it is
  (float32 observations, numbers-only infos), one team per env, B of them in a ``SerialEnv``;
- ``wrapper+float64``: the same on ``observation_dtype="float64"`` with TorchRL's
  ``DoubleToFloat``, the route of a user who keeps float64 observations.

An env-step is one team stepped once; agent-steps count the followers (6 per env-step).

Run: ``python -m quadform_env.benchmarks.torchrl_route [--teams 1 16 256 1024] [--wrapper-teams 1 16]
[--out PATH.json]``; ``--out`` also writes the rows as JSON, with the command, the machine and the
date (the user guide's table is generated from that file).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import warnings
from pathlib import Path

from .timing import calls_per_second, machine_summary


def _stepper(env, group: str):
    """A zero-argument call that steps ``env`` once with zero actions (auto-resetting)."""
    import torch

    state = {"td": env.reset()}
    action_key = (group, "action")
    zeros = torch.zeros(env.full_action_spec[action_key].shape)

    def step():
        td = state["td"]
        td.set(action_key, zeros.clone())
        _, state["td"] = env.step_and_maybe_reset(td)

    return step


def bare_task(teams: int):
    import numpy as np

    from quadform_env.task.config import build_task

    task = build_task(batch_size=teams)
    task.reset(0)
    zeros = np.zeros((teams, task.num_followers, 4), np.float32)

    def step():
        result = task.step(zeros)
        done = result.terminated | result.truncated
        if done.any():
            task.reset(teams=done)

    return step


def native(teams: int):
    from quadform_env.envs.torchrl import GROUP, FormationTorchRLEnv

    env = FormationTorchRLEnv(num_teams=teams, seed=0)
    return _stepper(env, GROUP), env


def wrapper(teams: int, float64: bool):
    from torchrl.envs import DoubleToFloat, PettingZooWrapper, SerialEnv, TransformedEnv

    from quadform_env import formation_v0

    def make():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "PettingZoo in TorchRL is tested using version == …"
            dtype = "float64" if float64 else "float32"
            env = PettingZooWrapper(formation_v0.parallel_env(observation_dtype=dtype), group_map=None)
        return TransformedEnv(env, DoubleToFloat()) if float64 else env

    env = make() if teams == 1 else SerialEnv(teams, make)
    group = env.action_keys[0][0]  # the wrapper names the group after the agents' prefix
    return _stepper(env, group), env


def run(native_teams: list[int], wrapper_teams: list[int], min_time: float) -> list[dict]:
    import torch

    torch.set_num_threads(1)
    rows = []
    for teams in native_teams:
        rate = calls_per_second(bare_task(teams), min_time)
        rows.append({"route": "task", "teams": teams, "env_steps_per_s": teams * rate})
        step, _ = native(teams)
        rows.append({"route": "native", "teams": teams, "env_steps_per_s": teams * calls_per_second(step, min_time)})
    for teams in wrapper_teams:
        for float64 in (False, True):
            step, _ = wrapper(teams, float64)
            name = "wrapper+float64" if float64 else "wrapper"
            rows.append({"route": name, "teams": teams, "env_steps_per_s": teams * calls_per_second(step, min_time)})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m quadform_env.benchmarks.torchrl_route", description=__doc__)
    parser.add_argument("--teams", type=int, nargs="+", default=[1, 16, 256, 1024], help="native batch sizes B")
    parser.add_argument("--wrapper-teams", type=int, nargs="+", default=[1, 16], help="teams in the wrapper route")
    parser.add_argument("--min-time", type=float, default=0.5, help="seconds per timing round (3 rounds, median)")
    parser.add_argument("--out", default=None, help="also write the rows to this .json file")
    args = parser.parse_args(argv)
    for name in ("teams", "wrapper_teams"):
        if any(b < 1 for b in getattr(args, name)):
            parser.error(f"--{name.replace('_', '-')} must be positive integers")
    if args.out is not None and not args.out.lower().endswith(".json"):
        parser.error(f"--out must name a .json file, got {args.out!r}")
    rows = run(args.teams, args.wrapper_teams, args.min_time)
    followers = 6
    command = f"python -m quadform_env.benchmarks.torchrl_route {shlex.join(argv or sys.argv[1:])}".rstrip()
    print(f"command: {command}")
    print(f"machine: {machine_summary()}, torch threads 1")
    print(f"{'route':<16}{'teams':>7}{'env-steps/s':>14}{'agent-steps/s':>15}{'µs per call':>13}")
    for row in rows:
        rate = row["env_steps_per_s"]
        micros = 1e6 * row["teams"] / rate
        print(f"{row['route']:<16}{row['teams']:>7}{rate:>14.4g}{followers * rate:>15.4g}{micros:>13.1f}")
    native_rate = {r["teams"]: r["env_steps_per_s"] for r in rows if r["route"] == "native"}
    for row in rows:
        if row["route"] not in ("native", "task") and row["teams"] in native_rate:
            ratio = native_rate[row["teams"]] / row["env_steps_per_s"]
            print(f"native / {row['route']} at {row['teams']} team(s): {ratio:.1f}x")
    for row in rows:
        if row["route"] == "task":
            share = row["env_steps_per_s"] / native_rate[row["teams"]]
            print(f"native env at {row['teams']} team(s): {share:.2f}x the time of the task step alone")
    wrappers = [r["env_steps_per_s"] for r in rows if r["route"].startswith("wrapper")]
    if native_rate and wrappers:
        slowest = min(wrappers)
        fastest = max(native_rate, key=native_rate.get)
        print(f"native at {fastest} teams / slowest wrapper route: {native_rate[fastest] / slowest:.0f}x")
    if args.out is not None:
        import torch
        import torchrl

        from quadform_env.provenance import provenance

        versions = {"torch": torch.__version__, "torchrl": torchrl.__version__, "torch_threads": 1}
        data = provenance(command) | {"followers": followers, "versions": versions, "rows": rows}
        path = Path(args.out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
