"""``python -m quadform_env.benchmarks.fuzz``: a long fuzz of the environments (not a test).

Draws random configurations (team size, topology and its seed, formation, leader reference,
control period, substeps, command limits up to 1e300, safety limits from the shipped ones to
wide open, reward weights, disturbance presets, batch size), builds them through one of the
adapters (the batched task, the SB3 VecEnv, the PettingZoo parallel env), and steps them
with random actions: ordinary ones, saturating ones and huge ones (±1e300, clipped by the
env). Every number returned (observations, rewards, the infos' numbers, the global state,
SB3's float32 rewards and terminal observations) is checked; the count of non-finite values,
and of finite values beyond float32's range, must stay 0. A configuration refused at
construction must be refused with ``TypeError`` or ``ValueError``; any other exception is
counted as unexpected.

Usage::

    python -m quadform_env.benchmarks.fuzz --minutes 8 --seed 0 --out fuzz.json

``--out`` writes the summary (:meth:`Counts.summary`) as JSON, with the command, the machine
and the date (UTC).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
import time
import traceback
from pathlib import Path

import numpy as np

ADAPTERS = ("task", "sb3", "parallel")
TOPOLOGIES = ("ring", "path", "star", "complete", "directed_path", "random", "geometric")
FORMATIONS = ("line", "grid", "circle", "wedge")
PRESETS = ("wind", "mismatch", "rotors", "noise", "links", "combined")


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    return float(math.exp(rng.uniform(math.log(low), math.log(high))))


def draw_configuration(rng: np.random.Generator) -> tuple[str, int, dict]:
    """``(adapter, batch_size, options)`` of one random configuration."""
    from quadform_env.control.leader import Circle, Waypoints
    from quadform_env.sim.scenario import SafetyLimits

    n = int(rng.integers(1, 13))
    options: dict = {"num_followers": n}
    options["topology"] = str(rng.choice(TOPOLOGIES + (("paper",) if n == 6 else ())))
    if options["topology"] in ("random", "geometric"):
        options["topology_seed"] = int(rng.integers(0, 10**6))
    options["formation"] = str(rng.choice(FORMATIONS))
    options["action_mode"] = str(rng.choice(("snap", "residual")))
    options["control_period"] = _log_uniform(rng, 0.002, 0.2)
    options["substeps"] = int(rng.integers(1, 5))
    options["max_cycles"] = int(rng.integers(1, 400))
    wide = rng.random() < 0.5  # half the configurations with the limits opened wide
    if wide:
        options["snap_limit"] = _log_uniform(rng, 1e-2, 1e300)
        options["yaw_accel_limit"] = _log_uniform(rng, 1e-2, 1e300)
        options["limits"] = SafetyLimits(
            max_tilt=float(rng.uniform(0.01, math.pi)),
            max_rate=_log_uniform(rng, 1.0, 1e308),
            thrust_range=(_log_uniform(rng, 1e-300, 0.9), _log_uniform(rng, 1.1, 1e308)),
            max_formation_error=_log_uniform(rng, 1.0, 1e308),
        )
        options["reward_weights"] = {
            "position": _log_uniform(rng, 1e-3, 1e300),
            "effort": _log_uniform(rng, 1e-3, 1e300),
        }
    else:
        options["snap_limit"] = _log_uniform(rng, 0.1, 50.0)
        options["yaw_accel_limit"] = _log_uniform(rng, 0.1, 50.0)
    reference = rng.integers(0, 4)
    if reference == 1:
        options["leader_reference"] = "constant_snap"
    elif reference == 2:
        options["leader_reference"] = Circle(radius=_log_uniform(rng, 0.1, 50.0), period=_log_uniform(rng, 2.0, 200.0))
    elif reference == 3:
        points = rng.uniform(-20.0, 20.0, (int(rng.integers(2, 6)), 2))
        options["leader_reference"] = Waypoints(points, segment_time=_log_uniform(rng, 2.0, 60.0))
    if rng.random() < 0.2:
        options["disturbances"] = str(rng.choice(PRESETS))
    adapter = str(rng.choice(ADAPTERS))
    batch = 1 if adapter == "parallel" else int(rng.integers(1, 33))
    return adapter, batch, options


def draw_actions(rng: np.random.Generator, shape: tuple[int, ...], huge: float = 1e300) -> np.ndarray:
    """Random actions: uniform in the box, beyond it (clipped by the env) or ±``huge``."""
    kind = rng.integers(0, 4)
    if kind == 0:
        return rng.uniform(-1.0, 1.0, shape)
    if kind == 1:
        return rng.choice([-1.0, 1.0], shape)
    if kind == 2:
        return rng.uniform(-50.0, 50.0, shape)
    return rng.choice([-huge, huge, 0.0], shape)


class Counts:
    """What the fuzz saw."""

    def __init__(self) -> None:
        self.configurations = 0
        self.rejected = collections.Counter()  # error type -> configurations refused at construction
        self.unexpected: list[str] = []
        self.agent_steps = 0
        self.values_checked = 0
        self.nonfinite = 0
        self.beyond_float32 = 0  # finite values that a float32 cast would turn into inf
        self.terminations = collections.Counter()
        self.elapsed_s = 0.0  # wall-clock seconds fuzzed

    def summary(self) -> dict:
        """The counts as JSON-ready numbers (the first five unexpected errors in full)."""
        return {
            "minutes": self.elapsed_s / 60.0,
            "configurations": self.configurations,
            "refused_at_construction": dict(self.rejected),
            "agent_steps": self.agent_steps,
            "values_checked": self.values_checked,
            "nonfinite": self.nonfinite,
            "beyond_float32": self.beyond_float32,
            "unexpected_errors": len(self.unexpected),
            "unexpected_first": self.unexpected[:5],
            "terminations": dict(self.terminations.most_common()),
        }

    def check(self, *arrays) -> None:
        for array in arrays:
            array = np.asarray(array, dtype=np.float64)
            self.values_checked += array.size
            finite = np.isfinite(array)
            self.nonfinite += int(array.size - np.count_nonzero(finite))
            self.beyond_float32 += int(np.count_nonzero(np.abs(array[finite]) > np.finfo(np.float32).max))

    def line(self, elapsed: float) -> str:
        rejected = sum(self.rejected.values())
        return (
            f"{elapsed / 60:.1f} min: {self.agent_steps:,} agent-steps in {self.configurations:,} configurations "
            f"({rejected} refused at construction with a clear error, {len(self.unexpected)} unexpected errors); "
            f"{self.values_checked:,} returned values checked, non-finite: {self.nonfinite}, "
            f"beyond float32: {self.beyond_float32}"
        )


def _infos_numbers(infos) -> list:
    if isinstance(infos, dict):
        infos = [infos]
    out = []
    for info in infos:
        for value in info.values():
            if isinstance(value, dict):
                out.extend(_infos_numbers(value))
            elif isinstance(value, (float, int, np.ndarray, np.floating, np.integer)) and not isinstance(value, bool):
                out.append(value)
    return out


def _reason(termination) -> str:
    """A termination as its reason: the infos carry the code (the bits of
    :class:`~quadform_env.sim.team.Termination`), the task describes it already."""
    from quadform_env.task.task import termination_reason

    return termination if isinstance(termination, str) else termination_reason(int(termination))


def fuzz_task(task, rng, counts: Counts, steps: int) -> None:
    b, n = task.batch_size, task.num_followers
    counts.check(task.reset(int(rng.integers(2**32))), task.global_state())
    for _ in range(steps):
        result = task.step(draw_actions(rng, (b, n, 4)))
        counts.agent_steps += b * n
        counts.check(result.observations, result.rewards, result.commands, task.global_state())
        counts.check(*_infos_numbers(task.step_infos()))
        done = result.terminated | result.truncated
        for team in np.flatnonzero(result.terminated):
            counts.terminations[task.describe_termination(int(team))] += 1
        if done.any():
            counts.check(task.reset(teams=done))


def fuzz_sb3(env, rng, counts: Counts, steps: int) -> None:
    counts.check(env.reset())
    for _ in range(steps):
        actions = draw_actions(rng, (env.num_envs, 4), huge=3e38).astype(np.float32)  # float32 as SB3 sends
        obs, rewards, dones, infos = env.step(actions)
        counts.agent_steps += env.num_envs
        assert rewards.dtype == np.float32
        counts.check(obs, rewards)
        for info in infos:
            if "terminal_observation" in info:
                counts.check(info["terminal_observation"])
        for k in np.flatnonzero(dones)[:: env.num_followers]:
            if not infos[k]["TimeLimit.truncated"]:
                counts.terminations[_reason(infos[k]["termination"])] += 1


def fuzz_parallel(env, rng, counts: Counts, steps: int, seed: int) -> None:
    obs, infos = env.reset(seed=seed)
    counts.check(*obs.values(), *_infos_numbers(infos), env.state())
    for _ in range(steps):
        if not env.agents:
            obs, infos = env.reset()
            counts.check(*obs.values(), *_infos_numbers(infos))
        actions = draw_actions(rng, (len(env.agents), 4))
        obs, rewards, terminations, _, infos = env.step(dict(zip(env.agents, actions, strict=True)))
        counts.agent_steps += len(obs)
        counts.check(*obs.values(), list(rewards.values()), *_infos_numbers(infos), env.state())
        if any(terminations.values()):
            counts.terminations[_reason(next(iter(infos.values()))["termination"])] += 1


def run(minutes: float, seed: int, echo=print) -> Counts:
    """Fuzz for ``minutes``; returns the counts."""
    import warnings

    from quadform_env.envs import FormationParallelEnv
    from quadform_env.envs.sb3 import FormationVecEnv
    from quadform_env.task.config import build_task

    warnings.simplefilter("ignore")  # residual baselines unstable at long periods warn; expected here
    rng = np.random.default_rng(seed)
    counts = Counts()
    start = last_report = time.monotonic()
    while time.monotonic() - start < 60.0 * minutes:
        adapter, batch, options = draw_configuration(rng)
        steps = int(rng.integers(1, 300))
        counts.configurations += 1
        try:
            if adapter == "task":
                env = build_task(batch_size=batch, **options)
            elif adapter == "sb3":
                env = FormationVecEnv(num_teams=batch, seed=int(rng.integers(0, 10**6)), **options)
            else:
                env = FormationParallelEnv(**options)
        except (TypeError, ValueError) as error:
            counts.rejected[type(error).__name__] += 1
            continue
        try:
            if adapter == "task":
                fuzz_task(env, rng, counts, steps)
            elif adapter == "sb3":
                fuzz_sb3(env, rng, counts, steps)
            else:
                fuzz_parallel(env, rng, counts, steps, int(rng.integers(0, 10**6)))
        except Exception:  # anything here is a finding: record it with the configuration
            counts.unexpected.append(f"{adapter} B={batch} {options!r}\n{traceback.format_exc()}")
        if time.monotonic() - last_report > 60.0:
            last_report = time.monotonic()
            echo(counts.line(last_report - start))
    counts.elapsed_s = time.monotonic() - start
    echo(counts.line(counts.elapsed_s))
    if counts.rejected:
        echo(f"refused at construction: {dict(counts.rejected)}")
    echo("terminations: " + ", ".join(f"{reason} {count}" for reason, count in counts.terminations.most_common()))
    for finding in counts.unexpected[:5]:
        echo(f"UNEXPECTED: {finding}")
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m quadform_env.benchmarks.fuzz",
        description=__doc__,
        formatter_class=argparse.RawTextHelpFormatter,
    )
    parser.add_argument("--minutes", type=float, default=8.0, help="how long to fuzz (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the configurations and actions (default: 0)")
    parser.add_argument("--out", default=None, help="write the summary to this .json file (default: none)")
    args = parser.parse_args(argv)
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        parser.error(f"--minutes must be a positive number, got {args.minutes}")
    out = None if args.out is None else Path(args.out)
    if out is not None and (out.suffix.lower() != ".json" or out.is_dir()):
        parser.error(f"--out must name a .json file, got {out}")
    counts = run(args.minutes, args.seed, echo=lambda line: print(line, flush=True))
    if out is not None:
        from quadform_env.provenance import provenance

        command = f"python -m quadform_env.benchmarks.fuzz --minutes {args.minutes:g} --seed {args.seed} --out {out}"
        out.parent.mkdir(parents=True, exist_ok=True)
        record = provenance(command) | {"seed": args.seed} | counts.summary()
        out.write_text(json.dumps(record, indent=2) + "\n")
        print(f"wrote {out}", flush=True)
    return 0 if counts.nonfinite == 0 and counts.beyond_float32 == 0 and not counts.unexpected else 1


if __name__ == "__main__":
    sys.exit(main())
