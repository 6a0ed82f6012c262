"""Where the robust world's step time goes: the compiled call of the training task's step under
the ``robust`` mixture with its parts switched on one after another, against the nominal
world's call, timed in turn.

For each batch size B the training task (residual actions) is built twice, in the nominal
world and under ``robust`` (one world drawn per team and episode), reset with seed 0 and
stepped once. Then its compiled step (the engine's entry point, with the arguments the engine
passes: the observations included) is called in rounds, each variant ``calls`` times per round,
the variants' order reversed every other round, every variant starting from the same states:

- ``nominal``: the nominal world's step (its lean form: nine arguments, no world);
- ``form``: the robust team's step with every team on the nominal model and observing the true
  flat vectors, no effect active: the cost of the form every world of effects runs (its
  arguments, the world and the effects' data, and the parts that are always there);
- ``plant``: + the plant's RK4 for the teams whose world has a force, plant or actuator effect;
- ``links``: + the sensor and link path for the teams whose world has a sensor or link effect
  (broadcast, delivery, observations from what arrives), their effects still inactive;
- ``full``: + the effects' own stages (the wind's gusts and forces, the sensor noise's draws,
  packet loss, link switching): the step as the environment runs it.

Each variant's time is the median over the rounds [µs per call]; ``share`` is its median
ratio to ``nominal`` in the same rounds. The rows are the cumulative costs, so the difference
of two rows is what the part between them adds.

Run: ``python -m quadform_env.benchmarks.robust_breakdown [--out F.json] [--rounds 31]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .timing import machine_summary, median

VARIANTS = ("nominal", "form", "plant", "links", "full")
#: Batch sizes of the breakdown (those of the bench's ``disturbances`` section).
TEAMS = (16, 256)


def _compiled_call(team, observations) -> tuple:
    """The engine's compiled entry point of ``team`` and the arguments of one step."""
    from quadform_env.sim import engine

    entries = team.__dict__[engine.COMPILED_ENTRIES]
    entry = entries[engine._array_kind(observations)]
    args = engine.fused_step_arguments(team, team.no_actions, engine.CONFIGURED_MODE, True, observations, True)
    return entry, args


def _task(batch: int, disturbances: str | None):
    from quadform_env.task.config import build_task

    options = {} if disturbances is None else {"disturbances": disturbances}
    task = build_task(batch_size=batch, action_mode="residual", **options)
    task.reset(0)
    task.step(np.zeros((batch, task.num_followers, task.action_size)))
    observations = np.zeros((batch, task.num_followers, task.team.layout.size), task.observation_dtype)
    return task.team, observations


def _arrays_of(team) -> list[np.ndarray]:
    """Every array the step writes (to restore the same states before each timing)."""
    arrays = list(team.arrays)
    if team.effects is not None:
        arrays += list(team.bound.world) + [a for data in team.bound.builtin for a in data]
    return arrays


def breakdown(batch: int, rounds: int = 31, calls: int | None = None) -> dict:
    """The rows of the module docstring for ``batch`` teams (see the module docstring)."""
    calls = calls or max(20, 4000 // batch)
    nominal, nominal_obs = _task(batch, None)
    robust, robust_obs = _task(batch, "robust")
    world, builtin = robust.bound.world, robust.bound.builtin
    drawn = {
        "plant_on": world.plant_on.copy(),
        "links_on": world.links_on.copy(),
        "active": [data.active.copy() for data in builtin],
    }

    def configure(variant: str) -> None:
        world.plant_on[:] = drawn["plant_on"] if variant in ("plant", "links", "full") else False
        world.links_on[:] = drawn["links_on"] if variant in ("links", "full") else False
        for data, active in zip(builtin, drawn["active"], strict=True):
            data.active[:] = active if variant == "full" else False

    calls_of = {"nominal": _compiled_call(nominal, nominal_obs), **{v: None for v in VARIANTS[1:]}}
    robust_call = _compiled_call(robust, robust_obs)
    snapshots = {
        id(team): [a.copy() for a in _arrays_of(team)] for team in (nominal, robust)
    }  # the states every timing starts from

    def restore(team) -> None:
        for array, saved in zip(_arrays_of(team), snapshots[id(team)], strict=True):
            array[...] = saved

    times: dict[str, list[float]] = {v: [] for v in VARIANTS}
    for k in range(rounds + 1):  # the first round warms up and is dropped
        for variant in VARIANTS if k % 2 == 0 else VARIANTS[::-1]:
            team = nominal if variant == "nominal" else robust
            restore(team)
            if variant != "nominal":
                configure(variant)
            entry, args = calls_of["nominal"] if variant == "nominal" else robust_call
            start = time.perf_counter()
            for _ in range(calls):
                entry(*args)
            if k:
                times[variant].append((time.perf_counter() - start) / calls * 1e6)
    configure("full")
    restore(robust)
    return {
        variant: {
            "us_per_call": median(times[variant]),
            "share": median([t / n for t, n in zip(times[variant], times["nominal"], strict=True)]),
        }
        for variant in VARIANTS
    } | {"calls_per_round": calls, "rounds": rounds, "drawn_plant": float(drawn["plant_on"].mean()),
         "drawn_links": float(drawn["links_on"].mean())}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m quadform_env.benchmarks.robust_breakdown",
        description="Where the robust world's step time goes (the compiled call, parts on in turn).",
    )
    parser.add_argument("--out", type=Path, default=None, help="write the rows to this JSON file")
    parser.add_argument("--rounds", type=int, default=31, help="timed rounds per batch size (default 31)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds must be at least 1, got {args.rounds}")
    command = "python -m quadform_env.benchmarks.robust_breakdown" + " ".join(
        [""] + [a for a in (argv if argv is not None else sys.argv[1:])]
    )
    result = {
        "command": command,
        "machine": machine_summary(),
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    print(f"# {command}\n# {result['machine']}")
    for batch in TEAMS:
        rows = breakdown(batch, args.rounds)
        result[str(batch)] = rows
        cells = "  ".join(f"{v} {rows[v]['us_per_call']:.1f} µs ({rows[v]['share']:.2f}×)" for v in VARIANTS)
        print(f"B = {batch:>4}: {cells}")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
