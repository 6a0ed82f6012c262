r"""Hyperparameter searches with Optuna: the random-search residual (:mod:`training.ars`) and
SB3's PPO and SAC (:mod:`training.train`).

Usage::

    python -m training.search --trials 10 --jobs 2 --minutes 5 --out training/results/ars_search
    python -m training.search --algo sac --env quadform/FormationRobustResidual-v0 --trials 6 \
        --minutes 6 --startup-trials 3 --out training/results/sac_search

Each trial is a short run (``--minutes`` of wall clock, its own training seed 500 + trial
number, never a seed of the final runs) scored on validation seeds (900 … 999, training seeds
that no run trains on; never evaluation seeds). Optuna's TPE sampler (seeded) proposes the
trials, ``--jobs`` at a time through its ask-and-tell interface, each in its own process with
one thread for numba and one for torch (the trials share the machine's cores). TPE draws its
first ``--startup-trials`` at random (Optuna's default: 10) and models the results after them.

**ARS** (``--algo ars``, the default). The value is the validation score of the run's *last* W
against the base law (the robust suite's worlds, ``--validation-seeds`` seeds each). The last W
rather than the best one: the best of a run's noisy validations is biased upwards, and most by
the runs that wander most. Searched: α (``step_size``, log-uniform 3e-4 … 1e-2), ν (``noise``,
log-uniform 0.01 … 0.1), P (``directions``: 8 or 16, with b = P/2 kept), m
(``seeds_per_direction``: 1, 2 or 4) and ρ (``residual_scale``: 0.05, 0.1, 0.2). At most 64
teams per batch (7 quadrotors each): below the engine's threading threshold, so each trial runs
on one core and ``--jobs`` trials share the machine without oversubscribing it (a first search
with up to 256 teams per batch spent most of its 5-minute trials in threaded steps competing
for the two cores: 1–6 iterations each).

**PPO and SAC** (``--algo ppo|sac`` with ``--env``). Each trial is ``python -m training.train``
with the env id's recipe in ``training/hyperparams/<algo>.yml`` and the searched values set over
it; its value is the score of the run's final model against the paper's law on the validation
suite of its env (:func:`baselines.suites.validation_suite`: ``robust-validation`` for the
robust ids). Searched, for SAC: the learning rate (log-uniform 1e-5 … 1e-3), ``batch_size``
(256, 512, 1024), ``gradient_steps`` per 4 env steps (2, 4, 8), γ (0.98, 0.99, 0.995), τ
(0.005, 0.02), ``learning_starts`` (5 000, 20 000 transitions), the entropy target
(``target_entropy``: SB3's −dim A = −4, −8, −12: a residual that should stay small may want
less exploration), the initial log std (−4, −3, −2), the network (64-64 or 256-256) and
``critic_warmup`` (0 or 50 000 transitions, :class:`training.callbacks.CriticWarmup`). For
PPO: the learning rate (log-uniform 3e-6 … 3e-4), ``n_steps`` (512, 2048), minibatches per
epoch (4, 8), ``n_epochs`` (3, 5, 10), γ (0.99, 0.995, 0.999), λ (0.9, 0.95, 0.99, 1.0),
``clip_range`` (0.02, 0.05, 0.1, 0.2), the initial log std (−4, −3, −2), the network (64-64 or
128-128), ``team_reward`` (each follower's own reward or its team's mean) and
``critic_warmup`` (0 or 200 000 transitions). In the residual mode both also search the
residual's span ρ (the env option ``residual_scale``: 0.05, 0.1, 0.25; the env's default is
0.25), which sets how far a residual can move the law.

Writes ``<out>/search.json`` (every trial: parameters, value, transitions; the best trial; the
command) and ``<out>/search.png`` (each trial's value against its step size), and prints the
trials as a table. The trials' run folders go to ``<out>/trials/``.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

#: The training seed of trial k is SEED_OFFSET + k (the final runs use 0, 1, 2).
SEED_OFFSET = 500
DIRECTIONS = (8, 16)
SEEDS_PER_DIRECTION = (1, 2, 4)
RESIDUAL_SCALES = (0.05, 0.1, 0.2)


ALGORITHMS = ("ars", "ppo", "sac")
#: Trial options that only the ARS trials take, with their defaults.
ARS_OPTIONS = {"disturbances": "robust", "validate_every": 1000, "validation_seeds": 8}
NETWORKS = {"small": [64, 64], "medium": [128, 128], "large": [256, 256]}


def suggest(trial) -> dict:
    """The hyperparameters of one ARS trial (module docstring)."""
    directions = trial.suggest_categorical("directions", DIRECTIONS)
    return {
        "seeds_per_direction": trial.suggest_categorical("seeds_per_direction", SEEDS_PER_DIRECTION),
        "step_size": trial.suggest_float("step_size", 3e-4, 1e-2, log=True),
        "noise": trial.suggest_float("noise", 0.01, 0.1, log=True),
        "directions": directions,
        "top": directions // 2,
        "residual_scale": trial.suggest_categorical("residual_scale", RESIDUAL_SCALES),
    }


def suggest_sac(trial) -> dict:
    """The hyperparameters of one SAC trial (module docstring), as ``--set`` takes them."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "batch_size": trial.suggest_categorical("batch_size", (256, 512, 1024)),
        "train_freq": 4,
        "gradient_steps": trial.suggest_categorical("gradient_steps", (2, 4, 8)),
        "gamma": trial.suggest_categorical("gamma", (0.98, 0.99, 0.995)),
        "tau": trial.suggest_categorical("tau", (0.005, 0.02)),
        "learning_starts": trial.suggest_categorical("learning_starts", (5000, 20000)),
        "target_entropy": trial.suggest_categorical("target_entropy", ("auto", -8.0, -12.0)),
        "log_std_init": trial.suggest_categorical("log_std_init", (-4.0, -3.0, -2.0)),
        "network": trial.suggest_categorical("network", ("small", "large")),
        "critic_warmup": trial.suggest_categorical("critic_warmup", (0, 50000)),
    }


def suggest_ppo(trial) -> dict:
    """The hyperparameters of one PPO trial (module docstring), as ``--set`` takes them (with
    ``minibatches``, which :func:`sb3_settings` turns into ``batch_size``)."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 3e-6, 3e-4, log=True),
        "n_steps": trial.suggest_categorical("n_steps", (512, 2048)),
        "minibatches": trial.suggest_categorical("minibatches", (4, 8)),
        "n_epochs": trial.suggest_categorical("n_epochs", (3, 5, 10)),
        "gamma": trial.suggest_categorical("gamma", (0.99, 0.995, 0.999)),
        "gae_lambda": trial.suggest_categorical("gae_lambda", (0.9, 0.95, 0.99, 1.0)),
        "clip_range": trial.suggest_categorical("clip_range", (0.02, 0.05, 0.1, 0.2)),
        "log_std_init": trial.suggest_categorical("log_std_init", (-4.0, -3.0, -2.0)),
        "network": trial.suggest_categorical("network", ("small", "medium")),
        "team_reward": trial.suggest_categorical("team_reward", (False, True)),
        "critic_warmup": trial.suggest_categorical("critic_warmup", (0, 200000)),
    }


SUGGEST = {"ars": suggest, "ppo": suggest_ppo, "sac": suggest_sac}
#: ρ of the PPO and SAC trials in the residual mode (an env option: the span of a residual).
SB3_RESIDUAL_SCALES = (0.05, 0.1, 0.25)


def suggest_trial(trial, options: dict) -> dict:
    """The values of one trial: the learner's (:data:`SUGGEST`) and, for a PPO or SAC trial in
    the residual mode, the residual scale ρ."""
    params = SUGGEST[options.get("algo", "ars")](trial)
    if options.get("action_mode") == "residual":
        params["residual_scale"] = trial.suggest_categorical("residual_scale", SB3_RESIDUAL_SCALES)
    return params


def sb3_settings(algo: str, env_id: str, params: dict) -> dict:
    """The ``--set`` values of a PPO or SAC trial: ``params`` over the env id's recipe, with the
    network and the initial log std merged into the recipe's ``policy_kwargs`` and PPO's
    ``minibatches`` as ``batch_size`` (transitions of a rollout / minibatches)."""
    from .train import load_hyperparams

    recipe = load_hyperparams(algo, env_id)
    settings = {
        k: v for k, v in params.items() if k not in ("network", "log_std_init", "minibatches", "residual_scale")
    }
    settings["policy_kwargs"] = dict(recipe.get("policy_kwargs") or {}) | {
        "net_arch": NETWORKS[params["network"]], "log_std_init": params["log_std_init"],
    }  # fmt: skip
    if "minibatches" in params:
        followers = _followers(env_id)
        settings["batch_size"] = params["n_steps"] * recipe.get("num_teams", 8) * followers // params["minibatches"]
    return settings


def _followers(env_id: str) -> int:
    import gymnasium

    import quadform_env  # noqa: F401  (registers the ids)
    from quadform_env.task.config import build_task, explicit_layout

    return build_task(**explicit_layout(dict(gymnasium.spec(env_id).kwargs))).num_followers


def run_sb3_trial(number: int, params: dict, options: dict) -> dict:
    """One short PPO or SAC run; returns its record (value: the final model's validation score)."""
    import numba

    numba.set_num_threads(1)  # the trials share the cores

    from .train import build_parser, train

    algo, env_id = options["algo"], options["env"]
    settings = sb3_settings(algo, env_id, params)
    argv = ["--algo", algo, "--env", env_id, "--seed", str(SEED_OFFSET + number), "--threads", "1"]
    argv += ["--run-dir", trial_folder(options, number), "--no-progress"]
    argv += ["--max-minutes", str(options["minutes"]), "--eval-freq", str(10**12), "--checkpoint-freq", str(10**12)]
    env_kwargs = [f"max_cycles={options['max_cycles']}"] if options.get("max_cycles") else []
    if "residual_scale" in params:
        env_kwargs.append(f"residual_scale={params['residual_scale']}")
    if env_kwargs:
        argv += ["--env-kwargs", *env_kwargs]
    argv += ["--set", *(f"{key}={value!r}" for key, value in settings.items())]
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.train " + shlex.join(argv)
    run_dir = train(args)
    finished = yaml_load(run_dir / "config.yaml")["finished"]
    history = json.loads((run_dir / "evaluations.json").read_text())
    return {
        "number": number,
        "params": params,
        "value": history[-1]["score"] if history[-1]["score"] is not None else -math.inf,
        "transitions": finished["timesteps_done"],
        "wall_seconds": finished["wall_seconds"],
        "run": str(run_dir),
    }


def trial_folder(options: dict, number: int) -> str:
    """The run folder of trial ``number``: ``<out>/trials/t000`` …"""
    return str(Path(options["out"]) / "trials" / f"t{number:03d}")


def yaml_load(path: Path) -> dict:
    import yaml

    return yaml.safe_load(path.read_text())


def run_trial(number: int, params: dict, options: dict) -> dict:
    """One short ARS run; returns its record (value: the last W's validation score)."""
    import numba

    numba.set_num_threads(1)  # the trials share the cores

    from .ars import build_parser, train_ars

    argv = ["--seed", str(SEED_OFFSET + number), "--run-dir", trial_folder(options, number)]
    argv += ["--max-minutes", str(options["minutes"]), "--no-progress", "--disturbances", options["disturbances"]]
    argv += ["--validate-every", str(options["validate_every"]), "--validation-seeds", str(options["validation_seeds"])]
    if options.get("max_cycles"):
        argv += ["--max-cycles", str(options["max_cycles"])]
    for key, value in params.items():
        argv += [f"--{key.replace('_', '-')}", str(value)]
    args = build_parser().parse_args(argv)
    args.command_line = "python -m training.ars " + shlex.join(argv)
    run_dir = train_ars(args)
    finished = yaml_load(run_dir / "config.yaml")["finished"]
    return {
        "number": number,
        "params": params,
        "value": finished["final_validation_score"],
        "best_validation_score": finished["selected_validation_score"],
        "iterations": finished["iterations"],
        "transitions": finished["timesteps_done"],
        "run": str(run_dir),
    }


def search(trials: int, jobs: int, options: dict, seed: int = 0, startup_trials: int = 10) -> dict:
    """Run the study (module docstring); returns the summary written to ``search.json``."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup_trials)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    algo = options.get("algo", "ars")
    runner = run_trial if algo == "ars" else run_sb3_trial
    records = []
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        while len(records) < trials:
            batch = [study.ask() for _ in range(min(jobs, trials - len(records)))]
            futures = [pool.submit(runner, t.number, suggest_trial(t, options), options) for t in batch]
            for trial, future in zip(batch, futures, strict=True):
                record = future.result()
                study.tell(trial, record["value"])
                records.append(record)
                print(f"trial {record['number']}: {record['value']:.4f} {record['params']}", file=sys.stderr)
    best = max(records, key=lambda r: r["value"])
    sampler_text = f"TPE (seed {seed}, {startup_trials} random startup trials)"
    return {"optuna": optuna.__version__, "sampler": sampler_text, "options": options, "trials": records,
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


def plot_sb3(summary: dict, path: Path) -> Path:
    """Each PPO or SAC trial's value against its learning rate and in the order of the trials."""
    from matplotlib.figure import Figure

    trials = summary["trials"]
    values = [t["value"] for t in trials]
    fig = Figure(figsize=(9.0, 3.8))
    axes = fig.subplots(1, 2, sharey=True)
    axes[0].scatter([t["params"]["learning_rate"] for t in trials], values, color="tab:blue")
    axes[0].set_xscale("log")
    axes[0].set_xlabel("learning rate")
    axes[1].plot([t["number"] for t in trials], values, "o", color="tab:blue")
    best = np.maximum.accumulate(values)
    axes[1].plot([t["number"] for t in trials], best, "-", color="tab:orange", label="best so far")
    axes[1].set_xlabel("trial")
    axes[1].legend(loc="lower right")
    for axis in axes:
        axis.axhline(1.0, color="black", ls="--", lw=1.0)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("validation score of the final model\n(paper's law = 1)")
    options = summary["options"]
    title = f"{options['algo'].upper()} search on {options['env']}"
    fig.suptitle(f"{title}: {len(trials)} trials of {options['minutes']} min")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.search", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--algo", default="ars", choices=ALGORITHMS, help="learner (default: ars)")
    parser.add_argument(
        "--env", default=None, help="PPO or SAC: the env id (default: quadform/FormationRobustResidual-v0)"
    )
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--jobs", type=int, default=2, help="trials at once, each in its own process")
    parser.add_argument("--minutes", type=float, default=5.0, help="wall-clock budget of each trial")
    parser.add_argument("--startup-trials", type=int, default=10, help="TPE's random trials before it models")
    parser.add_argument("--disturbances", default=None, help="ARS: the training worlds (default: robust)")
    parser.add_argument("--validate-every", type=int, default=None, help="ARS: validations within a trial (1000)")
    parser.add_argument("--validation-seeds", type=int, default=None, help="ARS: seeds per validation world (8)")
    parser.add_argument("--max-cycles", type=int, default=None, help="episode length of the training teams")
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed")
    parser.add_argument("--out", default=None, help="output folder (default: training/results/<algo>_search)")
    return parser


def check_options(args: argparse.Namespace) -> dict:
    """The trials' options from the command line; raises ``ValueError`` naming a bad one."""
    from quadform_env._validation import check_count

    check_count(args.trials, "--trials")
    check_count(args.jobs, "--jobs")
    check_count(args.startup_trials, "--startup-trials", minimum=0)
    if not (math.isfinite(args.minutes) and args.minutes > 0):
        raise ValueError(f"--minutes must be a finite number > 0, got {args.minutes!r}")
    if args.max_cycles is not None:
        check_count(args.max_cycles, "--max-cycles")
    options = {"algo": args.algo, "out": args.out or f"training/results/{args.algo}_search", "minutes": args.minutes,
               "max_cycles": args.max_cycles}  # fmt: skip
    if args.algo == "ars":
        if args.env is not None:
            raise ValueError("--env applies to --algo ppo or sac (ARS trains in the robust task)")
        for key, default in ARS_OPTIONS.items():
            options[key] = default if getattr(args, key) is None else getattr(args, key)
        from .ars import build_parser as ars_parser
        from .ars import check_arguments

        probe = ars_parser().parse_args(["--disturbances", options["disturbances"]])
        probe.validate_every, probe.validation_seeds, probe.max_cycles = (
            options["validate_every"], options["validation_seeds"], args.max_cycles,
        )  # fmt: skip
        check_arguments(probe)
        return options
    given = [f"--{key.replace('_', '-')}" for key in ARS_OPTIONS if getattr(args, key) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} only apply with --algo ars")
    from quadform_env.registration import GYMNASIUM_IDS

    from .train import load_hyperparams

    options["env"] = args.env or "quadform/FormationRobustResidual-v0"
    if options["env"] not in GYMNASIUM_IDS:
        raise ValueError(f"--env: unknown env id {options['env']!r}; registered: {sorted(GYMNASIUM_IDS)}")
    load_hyperparams(args.algo, options["env"])  # the recipe the trials start from must exist
    options["action_mode"] = GYMNASIUM_IDS[options["env"]].get("action_mode", "snap")
    return options


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        options = check_options(args)
    except (TypeError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = Path(options["out"])
    out.mkdir(parents=True, exist_ok=True)
    summary = search(args.trials, args.jobs, options, args.seed, args.startup_trials)
    from quadform_env.provenance import provenance

    summary |= provenance("python -m training.search " + shlex.join(sys.argv[1:] if argv is None else argv))
    (out / "search.json").write_text(json.dumps(summary, indent=1) + "\n")
    (plot if args.algo == "ars" else plot_sb3)(summary, out / "search.png")
    from baselines.reports import text_table

    trials = sorted(summary["trials"], key=lambda r: -r["value"])
    if args.algo == "ars":
        rows = [("trial", "alpha", "nu", "P", "m", "rho", "iterations", "last W", "best W")]
        for t in trials:
            p = t["params"]
            rows.append((str(t["number"]), f"{p['step_size']:.2e}", f"{p['noise']:.3f}", str(p["directions"]),
                         str(p["seeds_per_direction"]), str(p["residual_scale"]), str(t["iterations"]),
                         f"{t['value']:.4f}", f"{t['best_validation_score']:.4f}"))  # fmt: skip
    else:
        keys = list(trials[0]["params"])
        rows = [("trial", *keys, "transitions", "score")]
        for t in trials:
            cells = [f"{t['params'][k]:.2e}" if isinstance(t["params"][k], float) and k == "learning_rate"
                     else str(t["params"][k]) for k in keys]  # fmt: skip
            rows.append((str(t["number"]), *cells, str(t["transitions"]), f"{t['value']:.4f}"))
    print(text_table(rows))
    print(f"wrote {out / 'search.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
