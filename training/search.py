r"""Hyperparameter search for the random-search residual (:mod:`training.ars`) with Optuna.

Usage::

    python -m training.search --trials 12 --jobs 2 --minutes 5 --out training/results/ars_search

Each trial is a short ARS run (``--minutes`` of wall clock, its own training seed 500 + trial
number, never a seed of the final runs) and its value is the validation score of the run's
*last* W against the base law (the validation seeds 900 … 999 of :mod:`training.ars`, never
evaluation seeds). The last W rather than the best one: the best of a run's noisy validations is
biased upwards, and most by the runs that wander most. Optuna's TPE sampler (seeded) proposes
the trials, ``--jobs`` at a time through its ask-and-tell interface, each in its own process.

Searched: α (``step_size``, log-uniform 3e-4 … 1e-2), ν (``noise``, log-uniform 0.01 … 0.1),
P (``directions``: 8 or 16, with b = P/2 kept), m (``seeds_per_direction``: 1, 2 or 4) and
ρ (``residual_scale``: 0.05, 0.1, 0.2). At most 64 teams per batch (7 quadrotors each): below the
engine's threading threshold, so each trial runs on one core and ``--jobs`` trials share the
machine without oversubscribing it (a first search with up to 256 teams per batch spent most
of its 5-minute trials in threaded steps competing for the two cores: 1–6 iterations each).

Writes ``<out>/search.json`` (every trial: parameters, value, iterations, transitions; the
best trial; the command) and ``<out>/search.png`` (each trial's value against α and ν), and
prints the trials as a table. The trials' run folders go to ``<out>/trials/``.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

#: The training seed of trial k is SEED_OFFSET + k (the final runs use 0, 1, 2).
SEED_OFFSET = 500
DIRECTIONS = (8, 16)
SEEDS_PER_DIRECTION = (1, 2, 4)
RESIDUAL_SCALES = (0.05, 0.1, 0.2)


def suggest(trial) -> dict:
    """The hyperparameters of one trial (module docstring)."""
    directions = trial.suggest_categorical("directions", DIRECTIONS)
    return {
        "seeds_per_direction": trial.suggest_categorical("seeds_per_direction", SEEDS_PER_DIRECTION),
        "step_size": trial.suggest_float("step_size", 3e-4, 1e-2, log=True),
        "noise": trial.suggest_float("noise", 0.01, 0.1, log=True),
        "directions": directions,
        "top": directions // 2,
        "residual_scale": trial.suggest_categorical("residual_scale", RESIDUAL_SCALES),
    }


def run_trial(number: int, params: dict, options: dict) -> dict:
    """One short ARS run; returns its record (value: the last W's validation score)."""
    import numba
    import yaml

    numba.set_num_threads(1)  # the trials share the cores

    from .ars import build_parser, train_ars

    argv = ["--seed", str(SEED_OFFSET + number), "--run-dir", str(Path(options["out"]) / "trials" / f"t{number:03d}")]
    argv += ["--max-minutes", str(options["minutes"]), "--no-progress", "--disturbances", options["disturbances"]]
    argv += ["--validate-every", str(options["validate_every"]), "--validation-seeds", str(options["validation_seeds"])]
    if options.get("max_cycles"):
        argv += ["--max-cycles", str(options["max_cycles"])]
    for key, value in params.items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.ars " + shlex.join(argv)
    run_dir = train_ars(args)
    finished = yaml.safe_load((run_dir / "config.yaml").read_text())["finished"]
    return {
        "number": number,
        "params": params,
        "value": finished["final_validation_score"],
        "best_validation_score": finished["selected_validation_score"],
        "iterations": finished["iterations"],
        "transitions": finished["timesteps_done"],
        "run": str(run_dir),
    }


def search(trials: int, jobs: int, options: dict, seed: int = 0) -> dict:
    """Run the study (module docstring); returns the summary written to ``search.json``."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    records = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        while len(records) < trials:
            batch = [study.ask() for _ in range(min(jobs, trials - len(records)))]
            futures = [pool.submit(run_trial, t.number, suggest(t), options) for t in batch]
            for trial, future in zip(batch, futures, strict=True):
                record = future.result()
                study.tell(trial, record["value"])
                records.append(record)
                print(f"trial {record['number']}: {record['value']:.4f} {record['params']}", file=sys.stderr)
    best = max(records, key=lambda r: r["value"])
    return {"optuna": optuna.__version__, "sampler": f"TPE (seed {seed})", "options": options, "trials": records,
            "best": best}  # fmt: skip


def plot(summary: dict, path: Path) -> Path:
    """Each trial's value against α and ν (marker size: P)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    trials = summary["trials"]
    fig = Figure(figsize=(9.0, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    for axis, key, label in ((axes[0], "step_size", "step size α"), (axes[1], "noise", "exploration ν")):
        x = [t["params"][key] for t in trials]
        y = [t["value"] for t in trials]
        sizes = [10 + 2 * t["params"]["directions"] for t in trials]
        points = axis.scatter(x, y, s=sizes, c=[t["params"]["residual_scale"] for t in trials], cmap="viridis",
                              vmin=min(RESIDUAL_SCALES), vmax=max(RESIDUAL_SCALES))  # fmt: skip
        axis.axhline(1.0, color="black", ls="--", lw=1.0)
        axis.set_xscale("log")
        axis.xaxis.set_minor_formatter(NullFormatter())  # the minor labels overlap
        axis.set_xlabel(label)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("validation score of the last W\n(base law = 1)")
    fig.colorbar(points, ax=axes, label="residual scale ρ")
    fig.suptitle(f"ARS search: {len(trials)} trials of {summary['options']['minutes']} min (colour: ρ, size: P)")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.search", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--jobs", type=int, default=2, help="trials at once, each in its own process")
    parser.add_argument("--minutes", type=float, default=5.0, help="wall-clock budget of each trial")
    parser.add_argument("--disturbances", default="robust")
    parser.add_argument("--validate-every", type=int, default=1000, help="validations within a trial")
    parser.add_argument("--validation-seeds", type=int, default=8)
    parser.add_argument("--max-cycles", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    parser.add_argument("--out", default="training/results/ars_search")
    return parser


def main(argv: list[str] | None = None) -> int:
    from quadform_env._validation import check_count

    args = build_parser().parse_args(argv)
    try:
        check_count(args.trials, "--trials")
        check_count(args.jobs, "--jobs")
        if not (math.isfinite(args.minutes) and args.minutes > 0):
            raise ValueError(f"--minutes must be a finite number > 0, got {args.minutes!r}")
        from .ars import build_parser as ars_parser
        from .ars import check_arguments

        probe = ars_parser().parse_args(["--disturbances", args.disturbances])
        probe.validate_every, probe.validation_seeds, probe.max_cycles = (
            args.validate_every, args.validation_seeds, args.max_cycles,
        )  # fmt: skip
        check_arguments(probe)
    except (TypeError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    options = {"out": str(out), "minutes": args.minutes, "disturbances": args.disturbances,
               "validate_every": args.validate_every, "validation_seeds": args.validation_seeds,
               "max_cycles": args.max_cycles}  # fmt: skip
    summary = search(args.trials, args.jobs, options, args.seed)
    summary["command"] = "python -m training.search " + shlex.join(sys.argv[1:] if argv is None else argv)
    (out / "search.json").write_text(json.dumps(summary, indent=1) + "\n")
    plot(summary, out / "search.png")
    from baselines.reports import text_table

    rows = [("trial", "alpha", "nu", "P", "m", "rho", "iterations", "last W", "best W")]
    for t in sorted(summary["trials"], key=lambda r: -r["value"]):
        p = t["params"]
        rows.append((str(t["number"]), f"{p['step_size']:.2e}", f"{p['noise']:.3f}", str(p["directions"]),
                     str(p["seeds_per_direction"]), str(p["residual_scale"]), str(t["iterations"]), f"{t['value']:.4f}",
                     f"{t['best_validation_score']:.4f}"))  # fmt: skip
    print(text_table(rows))
    print(f"wrote {out / 'search.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
