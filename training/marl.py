r"""Standard multi-agent algorithms on the formation tasks: BenchMARL's MAPPO and IPPO.

Usage::

    python -m training.marl --algo mappo --seed 0 --max-minutes 12 --run-dir training/results/mappo_residual_s0

trains on the task of a Gymnasium id (default ``quadform/FormationRobustResidual-v0``; a residual
id with ``residual_scale=0.1`` unless ``--env-kwargs`` says otherwise, the task of the SB3
``ppo-residual`` and ``sac-residual`` entries) through
:class:`~quadform_env.envs.benchmarl.QuadformTask`, and ``quadform eval --policy <run folder>``
scores it in this or any other environment (no BenchMARL needed to score).

- **MAPPO**: PPO with one actor shared by the followers, each acting from its own observation,
  and a centralised critic on all of them.
- **IPPO**: the same with a critic per follower on its own observation (shared parameters).

Both come from BenchMARL (Bettini et al., "BenchMARL: Benchmarking multi-agent reinforcement
learning", JMLR 2024) with its published configurations (``benchmarl/conf``) except what
``training/hyperparams/benchmarl.yml`` sets (the recipe, the same for both algorithms but for an
algorithm's own overrides, with the reasons in that file); ``--set section.key=value`` overrides
one entry (``experiment.lr=1e-4``).

The run stops at ``--max-minutes`` of wall-clock time (checked after every iteration) or at
the configuration's ``max_n_frames``. BenchMARL counts a frame as one team-step; the run
folder counts follower transitions (N per frame), as every other trainer does. It holds:

- ``config.yaml``: algorithm, env id and options, the recipe, the command, versions and, at the
  end, ``finished`` (wall seconds, follower transitions, iterations);
- ``progress.csv``: per iteration the follower transitions, the wall clock and BenchMARL's mean
  episode return per follower;
- ``evaluations.json``: every ``--validate-every`` iterations the deterministic actor scored
  on the validation suite of its world (training seeds, never evaluation seeds);
- ``policy_export.npz``: the final actor as plain arrays (:mod:`baselines.exported`: its MLP,
  and tanh of the loc of its TanhNormal, BenchMARL's deterministic action), which
  ``quadform eval`` and the leaderboard score;
- ``learning_curve.png``.

Needs the ``[benchmarl]`` extra (its own virtual environment: BenchMARL pins torchrl).
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import functools
import json
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from .train import HYPERPARAMS_DIR, parse_assignments

#: The algorithms and their BenchMARL config classes.
ALGORITHMS = {"mappo": "MappoConfig", "ippo": "IppoConfig"}
DEFAULT_ENV = "quadform/FormationRobustResidual-v0"
#: The recipe file: per env id, ``experiment``, ``algorithm`` and ``model`` sections.
RECIPE_FILE = HYPERPARAMS_DIR / "benchmarl.yml"
RECIPE_SECTIONS = ("experiment", "algorithm", "model")
#: The env options of a residual id when ``--env-kwargs`` is not given: the residual entries' span.
RESIDUAL_ENV_KWARGS = ("residual_scale=0.1",)
PROGRESS_COLUMNS = ("time/iterations", "time/total_timesteps", "time/wall_seconds", "rollout/ep_rew_mean")


try:  # the callback's base (BenchMARL pickles its callbacks: the class lives at module level)
    from benchmarl.experiment.callback import Callback as _Callback
except ModuleNotFoundError:  # without the extra, train_marl says what is missing
    _Callback = object


class _BudgetReached(Exception):
    """Raised by the budget callback to end BenchMARL's loop between two iterations."""


class RunLog(_Callback):
    """After every iteration: a ``progress.csv`` row; every ``validate_every`` iterations (and
    at the budget) the deterministic actor scored on ``suite``; at the budget,
    :class:`_BudgetReached`."""

    def __init__(self, run_dir, budget_s, followers, action_size, env_options, suite, validate_every, quiet):
        super().__init__()
        self.run_dir, self.budget_s, self.followers, self.action_size = Path(run_dir), budget_s, followers, action_size
        self.env_options, self.suite, self.validate_every, self.quiet = env_options, suite, validate_every, quiet
        self.rows: list = []
        self.history: list = []
        self.start = time.monotonic()

    def on_train_end(self, training_td, group: str) -> None:
        e = self.experiment
        iterations = e.n_iters_performed + 1
        transitions = int(e.total_frames) * self.followers
        elapsed = time.monotonic() - self.start
        self.rows.append(
            {
                "time/iterations": iterations,
                "time/total_timesteps": transitions,
                "time/wall_seconds": round(elapsed, 2),
                # BenchMARL's mean episode return per follower: NaN until an episode has ended
                "rollout/ep_rew_mean": float(e.mean_return) if np.isfinite(e.mean_return) else "",
            }
        )
        with (self.run_dir / "progress.csv").open("w", newline="") as handle:
            writer = csv.DictWriter(handle, PROGRESS_COLUMNS)
            writer.writeheader()
            writer.writerows(self.rows)
        over = self.budget_s is not None and elapsed >= self.budget_s
        if iterations % self.validate_every == 0 or over:
            self.validate(transitions, elapsed)
        if not self.quiet:
            print(f"iteration {iterations}: {transitions} transitions, {elapsed / 60:.1f} min", file=sys.stderr)
        if over:
            raise _BudgetReached

    def validate(self, transitions: int, elapsed: float) -> None:
        from baselines.reports import history_entry
        from baselines.scoring import report

        e = self.experiment
        policy = exported_actor(e.group_policies[next(iter(e.group_policies))], self.action_size, self.env_options)
        result = report(policy, "current", self.suite, self.env_options)
        self.history.append(history_entry(result, transitions) | {"wall_seconds": round(elapsed, 1)})
        (self.run_dir / "evaluations.json").write_text(json.dumps(self.history, indent=2) + "\n")


def load_recipe(env_id: str, path=None, algo: str | None = None) -> dict:
    """The recipe of ``env_id`` in ``path`` (default :data:`RECIPE_FILE`): ``{section: {key: value}}``
    for the sections of :data:`RECIPE_SECTIONS`, with ``algo``'s own overrides merged over them
    (an entry's ``mappo`` or ``ippo`` key holds sections too: what that algorithm's search changed).
    A missing id or an unknown section raises ``ValueError`` naming it."""
    path = Path(path) if path is not None else RECIPE_FILE
    table = yaml.safe_load(path.read_text())
    if env_id not in table:
        raise ValueError(f"{path} has no recipe for {env_id!r}; it has {sorted(table)}")
    entry = dict(table[env_id])
    overrides = {name: entry.pop(name) or {} for name in ALGORITHMS if name in entry}
    recipe = {section: dict(values or {}) for section, values in entry.items()}
    for values in (recipe, *overrides.values()):
        unknown = sorted(set(values) - set(RECIPE_SECTIONS))
        if unknown:
            raise ValueError(f"{path}: {env_id!r} has unknown sections {unknown}; use {list(RECIPE_SECTIONS)}")
    recipe = {section: recipe.get(section, {}) for section in RECIPE_SECTIONS}
    for section, values in overrides.get(algo, {}).items():
        recipe[section] = recipe[section] | dict(values or {})
    return recipe


def apply_overrides(recipe: dict, pairs: list[str]) -> dict:
    """``--set section.key=value`` pairs applied to a copy of ``recipe``."""
    out = {section: dict(values) for section, values in recipe.items()}
    for key, value in parse_assignments(pairs).items():
        section, _, name = key.partition(".")
        if section not in RECIPE_SECTIONS or not name:
            raise ValueError(f"--set {key}: write section.key with a section of {list(RECIPE_SECTIONS)}")
        out[section][name] = value
    return out


def _configure(config, values: dict, what: str):
    """Set ``values`` on a BenchMARL dataclass config, refusing a key it does not have."""
    for key, value in values.items():
        if not hasattr(config, key):
            raise ValueError(f"the {what} config has no option {key!r}")
        setattr(config, key, value)
    return config


def actor_mlp(policy):
    """The one ``MultiAgentMLP`` inside a BenchMARL actor; ``ValueError`` if it has none or several."""
    from torchrl.modules import MultiAgentMLP

    mlps = [m for m in policy.modules() if isinstance(m, MultiAgentMLP)]
    if len(mlps) != 1:
        raise ValueError(f"expected one MultiAgentMLP in the actor, found {len(mlps)}")
    return mlps[0]


def actor_layers(policy) -> tuple[list, list, list[str]]:
    """Weights, biases and activations of the shared MLP inside a BenchMARL actor (its
    ``MultiAgentMLP``, parameters shared by the agents)."""
    import torch

    from baselines.exported import TORCH_ACTIVATIONS

    mlp = actor_mlp(policy)
    if not mlp.share_params:
        raise ValueError("the actor's parameters are not shared by the agents (share_policy_params: false)")
    weights, biases, activations = [], [], []
    for index, module in enumerate(mlp._empty_net):
        if isinstance(module, torch.nn.Linear):
            params = mlp.params[str(index)]
            weights.append(params["weight"].detach().double().numpy().reshape(module.out_features, -1).copy())
            biases.append(params["bias"].detach().double().numpy().reshape(-1).copy())
            activations.append("identity")
        elif type(module).__name__ in TORCH_ACTIVATIONS and weights:
            activations[-1] = TORCH_ACTIVATIONS[type(module).__name__]
        else:
            raise ValueError(f"cannot export a {type(module).__name__} layer of the actor")
    return weights, biases, activations


def zero_actor_output(policy) -> None:
    """Start a BenchMARL actor at zero action: the last linear layer of its shared MLP at zero, so
    that for every observation the TanhNormal's loc is 0 (its deterministic action tanh 0 = 0:
    the law itself in the residual, gains and setpoint modes) and its scale is the scale
    mapping's value at 0 (``biased_softplus_<scale>``: ``scale``). The recipe's
    ``model.zero_init_actions`` (ours, not a BenchMARL option) asks for it."""
    import torch

    mlp = actor_mlp(policy)
    last = max(i for i, m in enumerate(mlp._empty_net) if isinstance(m, torch.nn.Linear))
    with torch.no_grad():
        for name in ("weight", "bias"):
            mlp.params[str(last)][name].zero_()


def exported_actor(policy, action_size: int, env_kwargs: dict):
    """The actor as an :class:`~baselines.exported.ExportedPolicy` (output ``tanh``: the
    TanhNormal's deterministic action on [−1, 1])."""
    from baselines.exported import ExportedPolicy

    weights, biases, activations = actor_layers(policy)
    return ExportedPolicy(weights, biases, activations, action_size, "tanh", env_kwargs=env_kwargs)


def _plain(options: dict) -> dict:
    """Env options as YAML and JSON values: anything but a str, int, float or bool as its str."""
    return {k: v if isinstance(v, (str, int, float, bool)) else str(v) for k, v in options.items()}


def _versions() -> dict:
    import benchmarl
    import torchrl

    from .train import versions

    return versions() | {"benchmarl": benchmarl.__version__, "torchrl": torchrl.__version__}


def env_options(env_id: str, env_kwargs: list[str] | None) -> dict:
    """The env options of a run on ``env_id``: its registered options with ``env_kwargs``
    (``KEY=VALUE`` strings) over them; ``None`` gives a residual id :data:`RESIDUAL_ENV_KWARGS`
    and any other id none."""
    import gymnasium

    import quadform_env  # noqa: F401  (registers the ids)
    from quadform_env.task.config import explicit_layout

    spec_kwargs = dict(gymnasium.spec(env_id).kwargs)
    if env_kwargs is None:
        env_kwargs = list(RESIDUAL_ENV_KWARGS) if spec_kwargs.get("action_mode") == "residual" else []
    return explicit_layout(spec_kwargs | parse_assignments(env_kwargs))


def train_marl(args: argparse.Namespace) -> Path:
    """Run one training (module docstring); returns the run folder."""
    import gymnasium

    import quadform_env  # noqa: F401  (registers the ids)
    from quadform_env._validation import check_count, check_seed
    from quadform_env.task.config import build_task

    if args.algo not in ALGORITHMS:
        raise ValueError(f"--algo must be one of {list(ALGORITHMS)}, got {args.algo!r}")
    if args.env not in gymnasium.registry or not args.env.startswith("quadform/"):
        raise ValueError(f"--env must be a quadform id, got {args.env!r}")
    if not (args.max_minutes is None or (np.isfinite(args.max_minutes) and args.max_minutes > 0)):
        raise ValueError(f"--max-minutes must be a finite number > 0, got {args.max_minutes!r}")
    check_count(args.validate_every, "--validate-every")
    check_seed(args.seed)
    recipe = apply_overrides(load_recipe(args.env, args.hyperparams, args.algo), args.set or [])
    zero = recipe["model"].get("zero_init_actions", False)
    if not isinstance(zero, bool):
        raise ValueError(f"model.zero_init_actions must be True or False, got {zero!r}")
    options = env_options(args.env, args.env_kwargs)
    task = build_task(**options)
    num_followers, action_size = task.num_followers, task.action_size

    import benchmarl.algorithms
    import torch
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from benchmarl.utils import seed_everything

    from baselines.suites import policy_options, validation_suite
    from quadform_env.envs.benchmarl import QuadformTask

    from .plots import learning_curve

    torch.set_num_threads(args.threads)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir or f"runs/{args.algo}_{args.env.split('/')[-1]}_s{args.seed}_{stamp}")
    run_dir.mkdir(parents=True, exist_ok=True)
    experiment_config = _configure(ExperimentConfig.get_from_yaml(), recipe["experiment"], "experiment")
    experiment_config.loggers, experiment_config.create_json, experiment_config.render = [], False, False
    experiment_config.evaluation = False  # validation on our suites instead (evaluations.json)
    experiment_config.save_folder = str(run_dir.resolve())
    experiment_config.checkpoint_at_end = False
    algorithm_config = _configure(
        getattr(benchmarl.algorithms, ALGORITHMS[args.algo]).get_from_yaml(), recipe["algorithm"], "algorithm"
    )
    model_options = dict(recipe["model"])
    zero_actions = model_options.pop("zero_init_actions", False)
    model_config = _configure(MlpConfig.get_from_yaml(), model_options, "model")
    critic_config = _configure(MlpConfig.get_from_yaml(), model_options, "model")
    policy_env = _plain(policy_options(options))
    suite = validation_suite(options)
    config = {
        "algo": args.algo,
        "backend": "benchmarl",
        "env_id": args.env,
        "env_kwargs": _plain(options),
        "policy_sharing": "follower",
        "num_teams": experiment_config.on_policy_n_envs_per_worker,
        "num_followers": num_followers,
        "max_minutes": args.max_minutes,
        "seed": args.seed,
        "hyperparams": recipe,
        "eval": {"suite": suite, "every_iterations": args.validate_every},
        "command": "python -m training.marl " + shlex.join(sys.argv[1:] if args.argv is None else args.argv),
        "versions": _versions(),
        "started": stamp,
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    budget = None if args.max_minutes is None else 60.0 * args.max_minutes

    log = RunLog(run_dir, budget, num_followers, action_size, policy_env, suite, args.validate_every, args.no_progress)
    experiment = Experiment(
        task=QuadformTask.FORMATION.get_task(options),
        algorithm_config=algorithm_config,
        model_config=model_config,
        critic_model_config=critic_config,
        seed=args.seed,
        config=experiment_config,
        callbacks=[log],
    )
    if zero_actions:
        zero_actor_output(experiment.group_policies[next(iter(experiment.group_policies))])
    import benchmarl.experiment.experiment as bm_experiment

    bar = bm_experiment.tqdm  # its bar counts to max_n_frames; our lines count the wall clock
    bm_experiment.tqdm = functools.partial(bar, disable=True)
    stopped_by_budget = False
    log.start = time.monotonic()
    seed_everything(args.seed)
    try:  # Experiment.run() without its message for an exception (the budget's is no failure)
        experiment._collection_loop()  # closes the experiment when it runs to max_n_frames
    except _BudgetReached:
        stopped_by_budget = True
        experiment.close()
    except BaseException:
        experiment.close()
        raise
    finally:
        bm_experiment.tqdm = bar
    elapsed = time.monotonic() - log.start
    actor = experiment.group_policies[next(iter(experiment.group_policies))]
    exported_actor(actor, action_size, policy_env).save(run_dir)
    config["finished"] = {
        "wall_seconds": round(elapsed, 1),
        "timesteps_done": int(experiment.total_frames) * num_followers,
        "iterations": len(log.rows),
        "stopped_by_budget": stopped_by_budget,
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    if len(log.rows) >= 2:
        learning_curve(run_dir)
    print(
        f"trained {config['finished']['timesteps_done']} transitions in {elapsed / 60:.1f} min; run folder: {run_dir}"
    )
    if log.history and log.history[-1]["score"] is not None:
        print(f"last validation score against the paper's law: {log.history[-1]['score']:.3f}")
    return run_dir


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m training.marl", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--algo", default="mappo", help="mappo (default) or ippo")
    parser.add_argument("--env", default=DEFAULT_ENV, help=f"a quadform Gymnasium id (default {DEFAULT_ENV})")
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        default=None,
        metavar="KEY=VALUE",
        help=f"env options (default: {' '.join(RESIDUAL_ENV_KWARGS)} for a residual id, none for the others)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-minutes", type=float, default=None, help="wall-clock budget [min]")
    parser.add_argument("--validate-every", type=int, default=10, help="iterations between validations (10)")
    parser.add_argument("--hyperparams", default=None, help=f"recipe file (default {RECIPE_FILE.name})")
    parser.add_argument("--set", nargs="*", metavar="SECTION.KEY=VALUE", help="override one recipe entry")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (1)")
    parser.add_argument("--run-dir", default=None)
    parser.add_argument("--no-progress", action="store_true", help="no line per iteration")
    return parser


def main(argv: list[str] | None = None) -> int:
    from .train import run_reporting_errors

    args = build_parser().parse_args(argv)
    args.argv = argv
    return run_reporting_errors(train_marl, args)


if __name__ == "__main__":
    sys.exit(main())
