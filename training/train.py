"""Train PPO or SAC on a formation env id with one policy shared by all followers.

Usage::

    quadform train --algo ppo --env quadform/Formation-v0 --timesteps 2e6 --seed 0
    python -m training.train --algo ppo --env quadform/FormationResidual-v0 --max-minutes 25

Hyperparameters come from ``training/hyperparams/<algo>.yml`` keyed by env id (override
with ``--hyperparams FILE`` and ``--set key=value``). Every run writes a folder (default
``runs/<algo>_<env>_s<seed>_<time>``) with the resolved ``config.yaml``, ``model.zip``,
``vecnormalize.pkl``, ``best_model.zip``, ``checkpoints/``, ``progress.csv``, TensorBoard
events (if tensorboard is installed), ``evaluations.json`` (the score against the
consensus law during training) and ``learning_curve.png``.

SB3 model files are pickles: load them only from sources you trust.

``--backend rllib`` trains on Ray RLlib instead, on one machine or a cluster (see
:mod:`training.rllib.train`; needs the ``[rllib]`` extra).
"""

from __future__ import annotations

import argparse
import ast
import datetime as _dt
import importlib.util
import json
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from quadform_env.arguments import TRAIN_ALGORITHMS

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ALGORITHMS = TRAIN_ALGORITHMS
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "gelu": "GELU"}
RUN_KEYS = ("num_teams", "normalize", "n_timesteps", "policy", "zero_init_actions", "team_reward", "critic_warmup")


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict:
    """The YAML entry of ``env_id`` in ``path`` (default: the packaged file of ``algo``); a
    file that is missing, not YAML or not a mapping of mappings raises ``ValueError`` naming it."""
    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yml"
    if not path.is_file():
        raise ValueError(f"no hyperparameter file at {path}")
    try:
        table = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} is not valid YAML: {' '.join(str(error).split())}") from None
    if not isinstance(table, dict):
        raise ValueError(f"{path} must map env ids to hyperparameters, got a {type(table).__name__}")
    if env_id not in table:
        raise ValueError(f"{path} has no entry for {env_id!r}; it has {sorted(table)}")
    if not isinstance(table[env_id], dict):
        raise ValueError(f"{path}: the entry of {env_id!r} must be a mapping, got {table[env_id]!r}")
    return dict(table[env_id])


#: Hyperparameters checked before a model is built: reals, counts (ints >= 1), flags.
REAL_HYPERPARAMS = (
    "learning_rate",
    "gamma",
    "gae_lambda",
    "clip_range",
    "vf_coef",
    "max_grad_norm",
    "tau",
    "target_kl",
)
COUNT_HYPERPARAMS = ("n_steps", "batch_size", "n_epochs", "buffer_size", "gradient_steps", "num_teams")
FLAG_HYPERPARAMS = ("normalize", "zero_init_actions", "use_sde", "team_reward")


def check_hyperparams(algo: str, hyperparams: dict) -> None:
    """Raise ``ValueError`` naming the hyperparameter whose value has the wrong type (e.g.
    ``learning_rate: "abc"``) or that the algorithm does not take."""
    import inspect

    from stable_baselines3 import PPO, SAC

    from quadform_env._validation import check_count, check_real

    accepted = set(inspect.signature({"ppo": PPO, "sac": SAC}[algo].__init__).parameters) - {"self", "env"}
    unknown = sorted(set(hyperparams) - accepted - set(RUN_KEYS))
    if unknown:
        raise ValueError(f"unknown {algo} hyperparameter(s) {unknown}")
    for key, value in hyperparams.items():
        try:
            if key in REAL_HYPERPARAMS and value is not None:
                check_real(value, key)
            elif key in COUNT_HYPERPARAMS:
                check_count(value, key)
            elif key == "critic_warmup":
                check_count(value, key, minimum=0)
            elif key in FLAG_HYPERPARAMS and not isinstance(value, bool):
                raise ValueError(f"{key} must be true or false, got {value!r}")
            elif key == "ent_coef" and not (isinstance(value, str) and value.startswith("auto")):
                check_real(value, key)
            elif key == "policy_kwargs" and value is not None and not isinstance(value, dict):
                raise ValueError(f"policy_kwargs must be a mapping, got {value!r}")
        except TypeError as error:
            raise ValueError(f"hyperparameter {error}") from None


def yaml_count(value):
    """A count as YAML files write it: ``3.0e7`` is a string to YAML 1.1 and ``3.0e+7`` a
    float; whole numbers become ints, anything else is returned as is (for the check)."""
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            raise ValueError(f"n_timesteps must be a whole number, got {value!r}") from None
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def check_device(device: str) -> None:
    """Raise ``ValueError`` unless ``device`` is a torch device that exists here."""
    import torch

    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise ValueError(f"--device {device!r} is not a torch device (e.g. cpu, cuda, cuda:0, mps)") from None
    if parsed.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"--device {device!r}: torch sees no CUDA device here")
    if parsed.type == "cuda" and parsed.index is not None and parsed.index >= torch.cuda.device_count():
        raise ValueError(f"--device {device!r}: torch sees only {torch.cuda.device_count()} CUDA device(s)")
    if parsed.type == "mps" and not torch.backends.mps.is_available():
        raise ValueError(f"--device {device!r}: MPS is not available here")


def command_line(args: argparse.Namespace) -> str:
    """The command that re-runs this training as written: ``args.command_line`` when the
    caller set it (``quadform train …``), else this module's own command line."""
    recorded = getattr(args, "command_line", None)
    if recorded:
        return recorded
    return "python -m training.train " + shlex.join(sys.argv[1:])


def run_reporting_errors(run, args) -> int:
    """``run(args)`` for a command line: 0 when it returns, 2 with its ``ValueError`` as one
    line on standard error (a user's bad option, never a traceback)."""
    try:
        run(args)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return 0


def parse_assignments(pairs: list[str]) -> dict:
    """``["a=1", "b=[2, 3]"]`` → ``{"a": 1, "b": [2, 3]}`` (values as Python literals)."""
    out = {}
    for pair in pairs:
        if "=" not in pair:
            raise ValueError(f"expected key=value, got {pair!r}")
        key, value = pair.split("=", 1)
        try:
            out[key.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            out[key.strip()] = value.strip()
    return out


def policy_kwargs_from(spec: dict | None) -> dict:
    import torch

    kwargs = dict(spec or {})
    if "activation_fn" in kwargs and isinstance(kwargs["activation_fn"], str):
        name = kwargs["activation_fn"].lower()
        if name not in ACTIVATIONS:
            raise ValueError(f"unknown activation_fn {name!r}; choose one of {sorted(ACTIVATIONS)}")
        kwargs["activation_fn"] = getattr(torch.nn, ACTIVATIONS[name])
    return kwargs


def make_vec_env(
    env_id: str, num_teams: int, seed: int, normalize: bool, env_kwargs: dict, gamma: float, team_reward: bool = False
):
    """The shared-policy VecEnv for ``env_id`` (its registered kwargs plus ``env_kwargs``);
    ``team_reward``: every follower learns from its team's mean reward."""
    import gymnasium
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    import quadform_env
    from quadform_env.envs.sb3 import FormationVecEnv
    from quadform_env.task.config import explicit_layout

    if env_id not in gymnasium.registry or not env_id.startswith("quadform/"):
        raise ValueError(f"unknown env id {env_id!r}; registered: {sorted(quadform_env.registration.GYMNASIUM_IDS)}")
    options = explicit_layout(dict(gymnasium.spec(env_id).kwargs) | env_kwargs)
    env = VecMonitor(FormationVecEnv(num_teams=num_teams, seed=seed, team_reward=team_reward, **options))
    if normalize:
        env = VecNormalize(env, norm_obs=True, norm_reward=True, gamma=gamma)
    return env, options


def build_model(algo: str, env, hyperparams: dict, seed: int, device: str):
    from stable_baselines3 import PPO, SAC

    params = {k: v for k, v in hyperparams.items() if k not in RUN_KEYS}
    params["policy_kwargs"] = policy_kwargs_from(params.get("policy_kwargs"))
    cls = {"ppo": PPO, "sac": SAC}[algo]
    model = make_sb3_model(cls, hyperparams.get("policy", "MlpPolicy"), env, seed=seed, device=device, verbose=0,
                           **params)  # fmt: skip
    if hyperparams.get("zero_init_actions"):
        zero_init_actions(model)
    return model


def make_sb3_model(cls, policy, env, **kwargs):
    """``cls(policy, env, **kwargs)`` (SB3's PPO or SAC), where SAC honours ``policy_kwargs``'s
    ``log_std_init`` without gSDE too.

    SB3's SAC reads ``log_std_init`` only with ``use_sde``; otherwise its log std is a linear
    layer of the actor's last hidden features, initialised at random (log σ ≈ 0, σ ≈ 1 before
    the tanh squashing), and the value is silently unused. Here that layer starts at
    log σ(s) = ``log_std_init`` for every s: weight zero, bias the value.
    """
    import torch

    kwargs = dict(kwargs)
    policy_kwargs = dict(kwargs.pop("policy_kwargs", None) or {})
    log_std = None
    if cls.__name__ == "SAC" and not kwargs.get("use_sde") and "log_std_init" in policy_kwargs:
        log_std = float(policy_kwargs.pop("log_std_init"))
    model = cls(policy, env, policy_kwargs=policy_kwargs, **kwargs)
    if log_std is not None:
        layer = model.policy.actor.log_std
        with torch.no_grad():
            layer.weight.zero_()
            layer.bias.fill_(log_std)
    return model


def zero_init_actions(model) -> None:
    """Make the initial deterministic action exactly zero (residual learning starts at the
    baseline): zero the last layer of the policy's action mean."""
    import torch

    layer = getattr(model.policy, "action_net", None)  # PPO
    if layer is None:
        layer = model.policy.actor.mu  # SAC
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()


def versions() -> dict:
    import gymnasium
    import pettingzoo
    import stable_baselines3
    import torch

    import quadform_env

    found = {
        "quadform_env": quadform_env.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "gymnasium": gymnasium.__version__,
        "pettingzoo": pettingzoo.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    return {name: str(version) for name, version in found.items()}


RLLIB_OPTIONS = ("num_env_runners", "envs_per_runner", "num_learners", "address", "resume", "sampler")


def train(args: argparse.Namespace) -> Path:
    """Run one training; returns the run folder."""
    if getattr(args, "backend", "sb3") == "rllib":
        if importlib.util.find_spec("ray") is None:
            raise ValueError("--backend rllib needs Ray RLlib: pip install -e '.[rllib]' (in its own environment)")
        from .rllib.train import train_rllib

        return train_rllib(args)
    given = [f"--{name.replace('_', '-')}" for name in RLLIB_OPTIONS if getattr(args, name, None) is not None]
    if given:
        raise ValueError(f"{', '.join(given)} only apply with --backend rllib")
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    from .callbacks import BaselineScore, CriticWarmup, ProgressBar, WallClockBudget
    from .plots import learning_curve

    if args.algo not in ALGORITHMS:
        raise ValueError(f"unknown algo {args.algo!r}; choose one of {list(ALGORITHMS)}")
    from quadform_env._validation import check_count

    check_count(args.threads, "--threads")
    check_device(args.device)
    torch.set_num_threads(args.threads)
    hyperparams = load_hyperparams(args.algo, args.env, args.hyperparams) | parse_assignments(args.set or [])
    check_hyperparams(args.algo, hyperparams)
    env_kwargs = parse_assignments(args.env_kwargs or [])
    num_teams = args.num_teams if args.num_teams is not None else hyperparams.get("num_teams", 8)
    num_teams = check_count(num_teams, "--num-teams")
    timesteps = args.timesteps if args.timesteps is not None else yaml_count(hyperparams.get("n_timesteps", 1e6))
    timesteps = check_count(timesteps, "--timesteps")
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = Path(args.run_dir or f"runs/{args.algo}_{args.env.split('/')[-1]}_s{args.seed}_{stamp}")
    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"--run-dir {run_dir} is a file, not a folder")
    run_dir.mkdir(parents=True, exist_ok=True)
    env, options = make_vec_env(
        args.env,
        num_teams,
        args.seed,
        bool(hyperparams.get("normalize", True)),
        env_kwargs,
        float(hyperparams.get("gamma", 0.99)),
        bool(hyperparams.get("team_reward", False)),
    )
    from baselines.suites import validation_suite

    args.eval_suite = args.eval_suite or validation_suite(options)
    config = {
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": {k: _plain(v) for k, v in options.items()},
        "policy_sharing": "follower",
        "num_teams": num_teams,
        "num_followers": env.unwrapped.num_followers,
        "timesteps": timesteps,
        "max_minutes": args.max_minutes,
        "seed": args.seed,
        "hyperparams": hyperparams,
        "eval": {"suite": args.eval_suite, "freq": args.eval_freq},
        "command": command_line(args),
        "versions": versions(),
        "started": stamp,
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    model = build_model(args.algo, env, hyperparams, args.seed, args.device)
    formats = ["csv"] + (["tensorboard"] if importlib.util.find_spec("tensorboard") else [])
    model.set_logger(configure(str(run_dir), formats))
    callbacks = [
        CheckpointCallback(
            save_freq=max(1, args.checkpoint_freq // env.num_envs),
            save_path=str(run_dir / "checkpoints"),
            save_vecnormalize=True,
        ),
        BaselineScore(args.eval_freq, run_dir, args.eval_suite, options),
    ]
    if hyperparams.get("critic_warmup"):
        callbacks.append(CriticWarmup(hyperparams["critic_warmup"]))
    budget = None
    if args.max_minutes:
        budget = WallClockBudget(60.0 * args.max_minutes)
        callbacks.append(budget)
    if not args.no_progress:
        callbacks.append(ProgressBar(timesteps, None if budget is None else budget.seconds))
    start = time.monotonic()
    try:
        model.learn(total_timesteps=timesteps, callback=CallbackList(callbacks))
    finally:
        model.logger.close()  # its CSV (and TensorBoard) files, not left to the garbage collector
    elapsed = time.monotonic() - start
    model.save(run_dir / "model.zip")
    if model.get_vec_normalize_env() is not None:
        model.get_vec_normalize_env().save(str(run_dir / "vecnormalize.pkl"))
    config["finished"] = {
        "wall_seconds": round(elapsed, 1),
        "timesteps_done": int(model.num_timesteps),
        "stopped_by_budget": bool(budget and budget.stopped_early),
        "timesteps_per_second": round(model.num_timesteps / elapsed, 1),
    }
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    learning_curve(run_dir)
    print(f"trained {model.num_timesteps} timesteps in {elapsed / 60:.1f} min; run folder: {run_dir}")
    history = json.loads((run_dir / "evaluations.json").read_text())
    if history and history[-1]["score"] is not None:
        print(f"last score against the consensus law: {history[-1]['score']:.3f} (baseline = 1.000)")
    return run_dir


def _plain(value):
    """A YAML-safe form of an env option (objects as their repr)."""
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The options of ``quadform train``, defined in :func:`quadform_env.arguments.add_train_arguments`
    (so that the command line builds its parser without importing this package)."""
    from quadform_env.arguments import add_train_arguments

    parser = parser or argparse.ArgumentParser(
        prog="quadform train", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    return add_train_arguments(parser)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    train(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
